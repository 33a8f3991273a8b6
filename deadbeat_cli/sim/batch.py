"""Evaluate the 1-D step-to-step map (eq. 10) on many points: the unit of work of sampling."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.kinematics import Biped
from .step import StepSettings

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


def check_inputs(inputs: np.ndarray) -> np.ndarray:
    """``inputs`` as a finite (N, 3) float array of rows (mid-stance speed, foot placement, push-off)."""
    x = np.atleast_2d(np.asarray(inputs, dtype=float))
    if x.ndim != 2 or x.shape[1] != 3:
        raise ValueError(f"inputs must have 3 columns {INPUT_COLUMNS}, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("inputs must be finite")
    return np.ascontiguousarray(x)


def evaluate_points(bp: Biped, st: StepSettings, inputs: np.ndarray) -> MapValues:
    """Run one step per row of ``inputs`` (N, 3): mid-stance speed, foot placement, push-off, on
    the plant of ``st.simulator`` (``sim.plant``)."""
    from .plant import make_plant  # noqa: PLC0415 (plant imports this module)

    return make_plant(bp, st).evaluate(inputs)
