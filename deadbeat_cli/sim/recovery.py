"""The recovery's decision at a phase-B section, compiled: one rule for every plant.

At a phase-B section ``k`` the controller has two logistic maps of the state there (``learn/rescue``:
``P(ok)`` if the plan is kept, and if the recovery is taken) and takes the recovery when the kept
plan is more likely to fail than not and the recovery more likely to succeed than the kept plan
(:func:`recovery_choice`). The maps are rows of a table (:data:`MAP_WIDTH` numbers each: a flag and
value for a map of one class, the standardisation's mean and scale of the 10 state numbers, and
the weights on 1, z_i and z_i z_j, i <= j), so that a plant whose step runs compiled (MuJoCo's
timestep loop) decides inside it, and the compiled plant's Python policy with the same numbers.
"""

from __future__ import annotations

import math

import numpy as np

from .fast._jit import _jit, _jit_inline

#: numbers of the state the maps read: angles and rates (``learn.rescue.section_state``)
STATE = 10
#: weights on 1, z_i and z_i z_j (i <= j)
N_WEIGHTS = 1 + STATE + STATE * (STATE + 1) // 2
#: a map's row: [has a constant, the constant, mean (10), scale (10), weights]
MAP_WIDTH = 2 + 2 * STATE + N_WEIGHTS
_CONST, _VALUE, _MEAN, _SCALE, _W = 0, 1, 2, 2 + STATE, 2 + 2 * STATE
#: the kept plan fails more often than not below this probability
KEEP_BELOW = 0.5
#: what a plant's compiled phase-B sections do: the maps decide, record the state only, take the
#: recovery at one section (``sim.mujoco.loop``; the maps' sampler records and forces)
B_DECIDE, B_RECORD, B_FORCE = 0, 1, 2
#: a section's record in a compiled step: the state (10), then reached (1.0), P(ok) kept and
#: recovered, taken (1.0) at these columns
REC_REACHED, REC_KEEP, REC_RESCUE, REC_TAKEN = STATE, STATE + 1, STATE + 2, STATE + 3
RECORD_WIDTH = STATE + 4


def map_row(mean: np.ndarray | None, scale: np.ndarray | None, weights: np.ndarray | None,
            constant: float | None) -> np.ndarray:
    """One map as a row of the table (``constant``: a map of one class, else the regression)."""
    row = np.zeros(MAP_WIDTH)
    if constant is not None:
        row[_CONST], row[_VALUE] = 1.0, float(constant)
        return row
    row[_MEAN:_MEAN + STATE] = mean
    row[_SCALE:_SCALE + STATE] = scale
    row[_W:] = weights
    return row


def legs_rows(legs) -> np.ndarray:
    """A recovery's legs ``((posture (4), duration), ...)`` as rows ``[posture, duration]`` (L, 5)."""
    return np.array([[*posture, duration] for posture, duration in legs], dtype=float).reshape(-1, 5)


@_jit_inline
def probability(row, x):
    """``P(ok | x) = 1 / (1 + exp(-w . phi(z)))``, ``z = (x - mean) / scale`` (``learn.rescue.Logistic``)."""
    if row[_CONST] != 0.0:
        return row[_VALUE]
    z = np.empty(STATE)
    for i in range(STATE):
        z[i] = (x[i] - row[_MEAN + i]) / row[_SCALE + i]
    u = row[_W]
    for i in range(STATE):
        u += row[_W + 1 + i] * z[i]
    k = _W + 1 + STATE
    for i in range(STATE):
        for j in range(i, STATE):
            u += row[k] * z[i] * z[j]
            k += 1
    return 1.0 / (1.0 + math.exp(-u)) if u > -500.0 else 0.0


@_jit
def recovery_choice(table, k, x, out):
    """The decision at section ``k`` from the state ``x`` (10): ``out = [take (1/0), P(ok) kept,
    P(ok) recovered]`` (NaN where not needed), ``table`` (sections, 2, MAP_WIDTH): kept, recovered."""
    p_keep = probability(table[k, 0], x)
    out[1] = p_keep
    out[2] = np.nan
    out[0] = 0.0
    if p_keep < KEEP_BELOW:
        p_rescue = probability(table[k, 1], x)
        out[2] = p_rescue
        if p_rescue > p_keep:
            out[0] = 1.0


__all__ = ["MAP_WIDTH", "KEEP_BELOW", "B_DECIDE", "B_RECORD", "B_FORCE", "RECORD_WIDTH", "REC_REACHED",
           "REC_KEEP", "REC_RESCUE", "REC_TAKEN", "legs_rows", "map_row", "probability", "recovery_choice"]
