"""The next foothold's (x, h) as controls (issue 24): where the foot lands, and the map at that height.

The foothold fixes the foot placement by geometry (:func:`foot_placement_for`); the deadbeat law then
solves the push-off (eq. 13) on the step-to-step map sliced at the foothold's height
(:class:`AtHeight`), with the valid-region classifier sliced the same way (:class:`ViabilityAtHeight`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from ..config import ControlConfig
from ..model.kinematics import Biped, point_jacobian, points
from .reference import phase_a_target

#: the landing geometry is solved to this tolerance (m)
LANDING_TOL = 1e-12


def _landing_pose(ctrl: ControlConfig, stance: float, foot_placement: float) -> np.ndarray:
    """``q = [x, y, th0..th4]`` with the stance foot at the origin, the actuated joints at phase A's
    target for ``foot_placement`` and the stance thigh at ``stance`` (th1, rad)."""
    tc = phase_a_target(ctrl, foot_placement)
    return np.array([0.0, 0.0, tc[0], stance, tc[1], tc[2], tc[3]])


def landing_point(bp: Biped, ctrl: ControlConfig, stance: float, foot_placement: float) -> np.ndarray:
    """The swing foot (x, y) from the stance foot, with the actuated joints at phase A's target for
    ``foot_placement`` and the stance thigh at ``stance`` (th1, rad)."""
    return points(bp, _landing_pose(ctrl, stance, foot_placement))["swing_foot"]


def foot_placement_for(bp: Biped, ctrl: ControlConfig, dx: float, dh: float,
                       max_iter: int = 50) -> float:
    """The foot placement (phase A's swing-thigh target, rad) that lands the swing foot on the
    foothold ``dx`` m ahead of the stance foot and ``dh`` m above it.

    Foot-strike comes after phase A's reference has ended (on the paper's gait at 0.278 s of a
    0.2 s reference), so at the strike the actuated joints sit at the target and only the stance
    thigh th1 is free: the landing point is the one configuration with the swing foot at (dx, dh),
    two equations in (th1, alpha), solved by Newton's method from the straight-legged guess. With
    straight legs and an upright torso (the paper's targets) it is closed-form: the legs span the
    chord ``c = sqrt(dx^2 + dh^2)`` symmetrically about its normal, ``alpha = asin(c / 2L) +
    atan(dh / dx)`` (flat ground: ``asin(dx / 2L)``).
    """
    L = bp.params.leg_length
    chord = math.hypot(dx, dh)
    if not (dx > 0 and chord < 2 * L):
        raise ValueError(f"a foothold {dx:g} m ahead and {dh:g} m up is out of reach; allowed: "
                         f"0 < x and sqrt(x^2 + h^2) < 2 L = {2 * L:g} m")
    half = math.asin(chord / (2 * L))
    lean = math.atan2(dh, dx)  # the chord's slope
    torso = ctrl.phase_a.torso
    # the straight-legged guess: absolute leg angles lean -+ half, made relative to the torso
    u = np.array([lean - half - torso, lean + half - torso])  # th1, alpha
    target = np.array([dx, dh])
    for _ in range(max_iter):
        err = landing_point(bp, ctrl, u[0], u[1]) - target
        if np.max(np.abs(err)) < LANDING_TOL:
            return float(u[1])
        J = point_jacobian(bp, _landing_pose(ctrl, u[0], u[1]), "swing_foot")[:, [3, 4]]  # d/d(th1, th2)
        u = u - np.linalg.solve(J, err)
    raise ValueError(f"no foot placement lands on the foothold ({dx:g}, {dh:g}) m")


class HeightMap(Protocol):
    """A fitted map with the foothold height as a fourth input (``learn.gp.StepMapModel``)."""

    def f(self, s: float) -> float: ...
    def g1(self, s: float) -> float: ...
    def g2(self, s: float) -> float: ...
    def height_drift(self, s: float) -> float: ...
    def mean(self, s: float, a: float, p: float, h: float = 0.0) -> float: ...


@dataclass(frozen=True)
class AtHeight:
    """The map at one foothold height ``h``: a 3-input ``control.deadbeat.StepMap`` whose drift
    carries the height's term, ``f(s) + h (b0 + b1 s)``, so eqs. 12-13 solve on it unchanged."""

    model: HeightMap
    height: float

    def f(self, s: float) -> float:
        return self.model.f(s) + self.height * self.model.height_drift(s)

    def g1(self, s: float) -> float:
        return self.model.g1(s)

    def g2(self, s: float) -> float:
        return self.model.g2(s)

    def mean(self, s: float, a: float, p: float) -> float:
        return self.model.mean(s, a, p, self.height)


@dataclass(frozen=True)
class ViabilityAtHeight:
    """A 4-input valid-region classifier (or margin model) seen at one foothold height."""

    inner: Any
    height: float

    def probability(self, X: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(np.asarray(X, dtype=float))
        return self.inner.probability(np.column_stack([X[:, :3], np.full(len(X), self.height)]))


def at_height(model: Any, viability: Any, height: float) -> tuple[Any, Any]:
    """(map, classifier) for a step onto a foothold ``height`` m above the stance foot; unchanged on
    flat ground. A map fitted on flat ground refuses a height (it never saw one)."""
    if height == 0.0:
        return model, viability
    if not getattr(model, "heights", False):
        raise ValueError("this map has no foothold-height input: a foothold height other than 0 "
                         "needs a fit with sample.height_range")
    return AtHeight(model, height), None if viability is None else ViabilityAtHeight(viability, height)


def ask(controller: Any, speed: float, ref: float, fixed: float | None = None, height: float = 0.0):
    """``controller(speed, ref, fixed[, height])``: the height is passed only off flat ground, so a
    controller of three arguments (speed, reference, fixed foot placement) still walks flat ground."""
    if height == 0.0:
        return controller(speed, ref, fixed)
    return controller(speed, ref, fixed, height)


def step_length_for(bp: Biped, ctrl: ControlConfig, foot_placement: float, dh: float = 0.0,
                    max_iter: int = 50) -> float:
    """How far ahead (m) the swing foot lands at foot placement ``foot_placement`` on a foothold
    ``dh`` m up: the inverse of :func:`foot_placement_for` (the landing with the actuated joints
    at phase A's target; the stance thigh solved so that the swing foot is at height ``dh``)."""
    tc = phase_a_target(ctrl, foot_placement)
    u = -(tc[1] + 2 * tc[0])  # the flat, straight-legged mirror image: a1 = -a2
    for _ in range(max_iter):
        foot = landing_point(bp, ctrl, u, foot_placement)
        err = foot[1] - dh
        if abs(err) < LANDING_TOL:
            return float(foot[0])
        u -= err / point_jacobian(bp, _landing_pose(ctrl, u, foot_placement), "swing_foot")[1, 3]
    raise ValueError(f"the swing foot at foot placement {foot_placement:g} rad never reaches the "
                     f"foothold height {dh:g} m")
