"""The points of the 1-D step-to-step map (eq. 10): the input rows and the values at them.

Shared by every backend (``sim.plant``, ``sim.fast``) and by ``sim.batch``, which runs them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: columns of an input row
INPUT_COLUMNS = ("mid_stance_speed", "foot_placement", "push_off")
#: the optional fourth column: the next foothold's height over the stance foot (m; 0 if absent)
HEIGHT_COLUMN = "foothold_height"


@dataclass(frozen=True)
class MapValues:
    """Outputs of the map for N input rows; NaN where the step failed (``failure != 0``)."""

    next_speed: np.ndarray  # (N,) rad/s
    failure: np.ndarray  # (N,) int codes of sim.step.Failure
    step_time: np.ndarray  # (N,) s
    step_length: np.ndarray  # (N,) m

    @property
    def valid(self) -> np.ndarray:
        return self.failure == 0


def check_inputs(inputs: np.ndarray) -> np.ndarray:
    """``inputs`` as a finite (N, 3) or (N, 4) float array of rows (mid-stance speed, foot placement,
    push-off[, foothold height])."""
    x = np.atleast_2d(np.asarray(inputs, dtype=float))
    if x.ndim != 2 or x.shape[1] not in (3, 4):
        raise ValueError(f"inputs must have 3 columns {INPUT_COLUMNS} or a fourth, {HEIGHT_COLUMN}, "
                         f"got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("inputs must be finite")
    return np.ascontiguousarray(x)


def heights(x: np.ndarray) -> np.ndarray:
    """The foothold heights of checked input rows (N,): the fourth column, or zeros."""
    return x[:, 3] if x.shape[1] == 4 else np.zeros(len(x))


def step_inputs(th, thd, push=None, **scalars: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One step's inputs checked, as every backend's ``step`` takes them: the full mid-stance state
    (5 angles, 5 rates), the push (3 numbers; None: none, zeros) and the named scalars (foot
    placement, push-off, foothold height) finite; a ValueError naming the input otherwise."""
    th = np.asarray(th, dtype=float)
    thd = np.asarray(thd, dtype=float)
    for name, v in (("mid-stance angles", th), ("mid-stance rates", thd)):
        if v.shape != (5,) or not np.all(np.isfinite(v)):
            raise ValueError(f"{name} must be 5 finite numbers, got {v!r}")
    for name, x in scalars.items():
        if not np.isfinite(x):
            raise ValueError(f"{name} must be finite, got {x!r}")
    pu = np.zeros(3) if push is None else np.asarray(push, dtype=float).reshape(3)
    if not np.all(np.isfinite(pu)):
        raise ValueError("push must be 3 finite numbers")
    return th, thd, pu


def map_values(rows: np.ndarray, fail: int, next_rates: int, step_time: int, step_length: int) -> MapValues:
    """The map's values (eq. 10) from a backend's raw output rows and its columns of the failure
    code, the next mid-stance rates, the step time and the step length."""
    failure = rows[:, fail].astype(np.int64)
    return MapValues(next_speed=np.where(failure == 0, rows[:, next_rates + 1], np.nan), failure=failure,
                     step_time=rows[:, step_time].copy(), step_length=rows[:, step_length].copy())
