"""Periodic gait (eq. 16), the Jacobian of the 10-D Poincare map and its eigenvalues (paper 4.1).

Every step is taken by the plant of ``st.simulator`` (``sim.plant``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ..errors import NoFixedPointError
from ..model.kinematics import Biped
from .plant import Plant, make_plant
from .step import StepResult, StepSettings


@dataclass(frozen=True)
class GaitResult:
    """A periodic gait at (foot placement, push-off) and its step-to-step stability."""

    mid_stance_speed: float  # rad/s, th1dot at mid-stance
    foot_placement: float  # rad
    push_off: float  # fraction of M sqrt(g L)
    th: np.ndarray  # fixed-point mid-stance angles (5,)
    thd: np.ndarray  # fixed-point mid-stance rates (5,)
    next_speed: float  # F(mid_stance_speed): equals it to the root tolerance
    step_time: float
    step_length: float
    swing_time: float
    speed: float  # m/s, step length / step time
    jacobian: np.ndarray  # (10, 10) d Theta^{i+1} / d Theta^i, state [th, thd]
    eigenvalues: np.ndarray  # complex, sorted by magnitude, descending
    solved_for: str  # "mid_stance_speed" or "push_off"
    step: StepResult


def _map(plant: Plant, speed: float, foot_placement: float, push_off: float) -> float:
    """The 1-D map (eq. 10); NaN where the step fails."""
    return plant.step(*plant.mid_stance(speed), foot_placement, push_off).next_speed


def periodic_residual(plant: Plant, alpha: float, push_off: float):
    """``s -> F(s, alpha, I) - s`` on ``plant``'s 1-D map (eq. 16's residual; NaN where it fails)."""
    def f(s: float) -> float:
        return _map(plant, s, alpha, push_off) - s
    return f


def bracketed_root(f, lo: float, hi: float, n: int, xtol: float) -> float | None:
    """Scan [lo, hi] on n points for a sign change of f (NaN where the step fails), then brentq."""
    xs = np.linspace(lo, hi, n)
    vals = [f(x) for x in xs]
    for i in range(n - 1):
        a, b = vals[i], vals[i + 1]
        if np.isfinite(a) and np.isfinite(b) and a * b <= 0:
            if a == 0:
                return float(xs[i])
            return float(brentq(f, xs[i], xs[i + 1], xtol=xtol, rtol=4 * np.finfo(float).eps))
    return None


def periodic_speed(bp: Biped, st: StepSettings, foot_placement: float, push_off: float,
                   bracket: tuple[float, float], xtol: float = 1e-12, scan: int = 9) -> float:
    """Mid-stance speed s with F(s, alpha, I) = s (eq. 16 on the 1-D map)."""
    root = bracketed_root(periodic_residual(make_plant(bp, st), foot_placement, push_off), bracket[0],
                          bracket[1], scan, xtol)
    if root is None:
        raise NoFixedPointError(
            f"no periodic gait at foot_placement={foot_placement:g}, push_off={push_off:g} "
            f"(tracking: {st.tracking}): F(s) - s has no sign change for mid-stance speed in "
            f"[{bracket[0]:g}, {bracket[1]:g}] rad/s; try `deadbeat gait --speed S` to find the "
            f"push-off that makes a speed periodic")
    return root


def periodic_push_off(bp: Biped, st: StepSettings, speed: float, foot_placement: float,
                      bracket: tuple[float, float], xtol: float = 1e-12, scan: int = 11) -> float:
    """Push-off (fraction) that makes mid-stance speed ``speed`` periodic at ``foot_placement``."""

    plant = make_plant(bp, st)

    def f(p: float) -> float:
        return _map(plant, speed, foot_placement, p) - speed

    root = bracketed_root(f, bracket[0], bracket[1], scan, xtol)
    if root is None:
        raise NoFixedPointError(
            f"no push-off in [{bracket[0]:g}, {bracket[1]:g}] makes mid-stance speed {speed:g} "
            f"rad/s periodic at foot_placement={foot_placement:g} (tracking: {st.tracking})")
    return root


def poincare_map(plant: Plant, state: np.ndarray, foot_placement: float,
                 push_off: float) -> np.ndarray:
    """The 10-D map Theta -> Theta' (eq. 9), state ``[th, thd]``; NaN where the step fails."""
    r = plant.step(state[:5], state[5:], foot_placement, push_off)
    return np.concatenate([r.th, r.thd])


def poincare_jacobian(plant: Plant, state: np.ndarray, foot_placement: float,
                      push_off: float, h: float) -> np.ndarray:
    """Central-difference Jacobian (10, 10) of the Poincare map at ``state``."""
    J = np.empty((10, 10))
    for j in range(10):
        e = np.zeros(10)
        e[j] = h
        fp = poincare_map(plant, state + e, foot_placement, push_off)
        fm = poincare_map(plant, state - e, foot_placement, push_off)
        J[:, j] = (fp - fm) / (2 * h)
    return J


def sorted_eigenvalues(J: np.ndarray) -> np.ndarray:
    """Eigenvalues sorted by magnitude, descending."""
    ev = np.linalg.eigvals(J)
    return ev[np.argsort(-np.abs(ev), kind="stable")]


def find_gait(bp: Biped, st: StepSettings, foot_placement: float, push_off: float, *,
              speed: float | None = None, speed_bracket: tuple[float, float] = (-1.5, -0.7),
              push_off_bracket: tuple[float, float] = (0.0, 1.0), jacobian_step: float = 1e-5,
              xtol: float = 1e-12) -> GaitResult:
    """Find the periodic gait and its Jacobian.

    Without ``speed``: solve eq. 16 for the mid-stance speed at the given controls. With ``speed``:
    solve for the push-off that makes ``speed`` periodic at ``foot_placement``.
    """
    if speed is None:
        s = periodic_speed(bp, st, foot_placement, push_off, speed_bracket, xtol)
        p, solved = push_off, "mid_stance_speed"
    else:
        s = float(speed)
        p = periodic_push_off(bp, st, s, foot_placement, push_off_bracket, xtol)
        solved = "push_off"
    plant = make_plant(bp, st, metrics=True)  # the gait's peak torques and work too
    th, thd = plant.mid_stance(s)
    step = plant.step(th, thd, foot_placement, p, dense=True)
    state = np.concatenate([th, thd])
    J = poincare_jacobian(plant, state, foot_placement, p, jacobian_step)
    return GaitResult(
        mid_stance_speed=s, foot_placement=foot_placement, push_off=p, th=th, thd=thd,
        next_speed=step.next_speed, step_time=step.step_time, step_length=step.step_length,
        swing_time=step.swing_time, speed=step.step_length / step.step_time, jacobian=J,
        eigenvalues=sorted_eigenvalues(J), solved_for=solved, step=step,
    )
