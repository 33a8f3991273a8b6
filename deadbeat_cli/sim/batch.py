"""Evaluate the 1-D step-to-step map (eq. 10) on many points: the unit of work of sampling."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.kinematics import Biped
from .step import StepSettings, step_from_speed

#: columns of an input row
INPUT_COLUMNS = ("mid_stance_speed", "foot_placement", "push_off")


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


def evaluate_points(bp: Biped, st: StepSettings, inputs: np.ndarray) -> MapValues:
    """Run one step per row of ``inputs`` (N, 3): mid-stance speed, foot placement, push-off.

    Uses the simulator selected by ``st.simulator`` (``reference`` or ``fast``).
    """
    x = np.atleast_2d(np.asarray(inputs, dtype=float))
    if x.shape[1] != 3:
        raise ValueError(f"inputs must have 3 columns {INPUT_COLUMNS}, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("inputs must be finite")
    if st.simulator == "fast":
        from .fast import evaluate_points_fast  # noqa: PLC0415 (optional compiled path)

        return evaluate_points_fast(bp, st, x)
    n = len(x)
    out = MapValues(np.full(n, np.nan), np.zeros(n, dtype=np.int64), np.full(n, np.nan),
                    np.full(n, np.nan))
    for i, (s, a, p) in enumerate(x):
        r = step_from_speed(bp, st, s, a, p)
        out.failure[i] = int(r.failure)
        out.next_speed[i] = r.next_speed
        out.step_time[i] = r.step_time
        out.step_length[i] = r.step_length
    return out
