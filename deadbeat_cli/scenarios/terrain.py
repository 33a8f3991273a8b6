"""Uneven ground for the closed loops (issue 24): courses of footholds and the steps they ask for.

A course is the world positions ``(x, h)`` of successive footholds, the first under the stance foot
at the start. Step ``i`` lands on foothold ``i + 1``: ``dx = x[i+1] - x[i]`` ahead and
``dh = h[i+1] - h[i]`` up. The controller is told the foothold: the foot placement that lands there
is geometry (``control.footholds.foot_placement_for``), the push-off is the deadbeat law's on the map
at ``dh`` (eq. 13). The ground between footholds is the plant's two treads and riser
(``simulation.riser``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import ControlConfig
from ..control.footholds import foot_placement_for
from ..model.kinematics import Biped


@dataclass(frozen=True)
class Course:
    """Footholds' world positions (m): ``x`` strictly increasing, ``h`` their heights."""

    x: np.ndarray
    h: np.ndarray

    def __post_init__(self) -> None:
        x, h = np.asarray(self.x, dtype=float), np.asarray(self.h, dtype=float)
        if x.ndim != 1 or x.shape != h.shape or len(x) < 2:
            raise ValueError("a course needs at least two footholds, each with x and h")
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "h", h)

    @property
    def dx(self) -> np.ndarray:
        return np.diff(self.x)

    @property
    def dh(self) -> np.ndarray:
        return np.diff(self.h)

    @property
    def footholds(self) -> np.ndarray:
        """(n + 1, 2) positions, the start at x = 0."""
        return np.column_stack([self.x - self.x[0], self.h - self.h[0]])


def foot_placements(bp: Biped, ctrl: ControlConfig, course: Course) -> list[float]:
    """Each step's foot placement (rad) that lands on the course's next foothold; ValueError names
    the step that is out of reach."""
    out = []
    for i, (dx, dh) in enumerate(zip(course.dx, course.dh, strict=True)):
        try:
            out.append(foot_placement_for(bp, ctrl, float(dx), float(dh)))
        except ValueError as exc:
            raise ValueError(f"step {i + 1}: {exc}") from None
    return out


def stairs(step_length: float, rise: float, count: int) -> Course:
    """``count`` steps up by ``rise`` m, then ``count`` down, treads ``step_length`` m apart."""
    up = rise * np.arange(count + 1)
    h = np.concatenate([up, up[-2::-1]])
    return Course(step_length * np.arange(len(h)), h)


def rough(step_length: float, roughness: float, steps: int, seed: int) -> Course:
    """A seeded rough course: ``steps`` footholds ``step_length`` m apart, each ``N(0, roughness)`` m
    above the last (the map's input ``dh`` is that draw; Byl and Tedrake, IJRR 2009, draw the
    terrain per step the same way)."""
    rng = np.random.default_rng(seed)
    h = np.concatenate([[0.0], np.cumsum(rng.normal(0.0, roughness, steps))])
    return Course(step_length * np.arange(steps + 1), h)
