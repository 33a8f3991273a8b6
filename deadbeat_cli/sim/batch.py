"""Evaluate the 1-D step-to-step map (eq. 10) on many points: the unit of work of sampling.

The rows and values themselves are ``sim.points``; this module runs them on the plant.
"""

from __future__ import annotations

import numpy as np

from ..model.kinematics import Biped
from .plant import make_plant
from .points import MapValues
from .step import StepSettings


def evaluate_points(bp: Biped, st: StepSettings, inputs: np.ndarray) -> MapValues:
    """Run one step per row of ``inputs`` (N, 3): mid-stance speed, foot placement, push-off, on
    the plant of ``st.simulator`` (``sim.plant``)."""
    return make_plant(bp, st).evaluate(inputs)
