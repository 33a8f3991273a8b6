"""The flat arrays the compiled kernels share, and the Python functions that fill them.

- the model table (:func:`model_table`, rows of 5): the coefficient tables of ``model.kinematics``
  (every COM is ``sum_k c_bk u(a_k)``): the angle matrix ``A``, ``W = C^T diag(m) C``,
  ``R^T diag(J) R``, ``mc = C^T m``, the swing-foot and hip coefficients, total mass and ``g``;
- the settings vector (:func:`settings_vector`): ``StepSettings`` as floats;
- the phase vector: one phase's references and tracking error (``tracking``) and the ground under
  the swing foot (two treads and the riser between, ``sim.step.TERRAIN_EVENTS``);
- one output row (``N_OUT`` floats) of a step, its failure margins (:data:`MARGINS`) included;
- the 5-link chain the kernels write out (absolute angles, controlled set, leg swap) and the
  failure codes decided outside the guards.
"""

from __future__ import annotations

import math

import numpy as np

from ...model.chain import FIVE_LINK
from ...model.kinematics import ANGLE_MATRIX, BODY_ANGLE, Biped
from ..step import Failure, StepSettings

#: largest integrator step (s); events are still checked every ``dt_check`` inside a step
FAST_HMAX = 0.02

# ---- layout of the model table (rows of 5) ----------------------------------------------------
_R_A, _R_W, _R_RJR, _R_MC, _R_SW, _R_HIP, _R_SCAL = 0, 5, 10, 15, 16, 17, 18
#: the scalar row's columns of the stance foot's friction coefficient (0: no cone) and of
#: ``simulation.max_slip`` (m; 0: a ground force off the cone is ``slip`` at once, else the stance
#: foot slides, ``hwloop``)
_T_MU, _T_SLIP = 2, 3

# ---- layout of the settings vector ------------------------------------------------------------
(_S_KP, _S_KD, _S_IDEAL, _S_TA, _S_TB, _S_DA, _S_DB, _S_TMAX, _S_MINSW, _S_ISCALE, _S_RTOL,
 _S_ATOL, _S_HMAX, _S_DTC, _S_WORK, _S_MATCH, _S_RISER) = (0, 1, 2, 3, 7, 11, 12, 13, 14, 15, 16, 17,
                                                           18, 19, 20, 21, 22)
_N_SET = 23

# ---- layout of the phase vector: reference start (4), end (4), duration, e'(0) (4), s, q, flag -
#: ... and a push's jump of the controlled rates (4) at phase time tp (< 0: no push) under
#: computed torque, which the PD law then damps like e'(0)
_P_R0, _P_R1, _P_T, _P_V0, _P_SIG, _P_Q, _P_HASV, _P_MATCH, _P_V1, _P_TP = (0, 4, 8, 9, 13, 14, 15,
                                                                           16, 17, 21)
#: ... and a reference re-planned within the phase at a section (``_P_RP`` != 0): it starts at phase
#: time ``_P_T0`` from the position ``_P_R0``, rate ``_P_V0`` and acceleration ``_P_A0`` (4) of th_c
#: there and ends at ``_P_T`` (phase time) on ``_P_R1`` at rest
_P_RP, _P_T0, _P_A0 = 22, 23, 24
#: ... and the ground under the swing foot: the riser's x (m, from the stance foot), the levels of
#: the treads behind and ahead of it (m; ``_P_HIGH - _P_LOW`` = 0: flat, the terrain guards off)
_P_RISER, _P_LOW, _P_HIGH = 28, 29, 30
_N_PH = 31

# ---- layout of one output row -------------------------------------------------------------------
(_O_FAIL, _O_TH, _O_THD, _O_STEP_T, _O_SWING_T, _O_B_T, _O_LEN, _O_IMP, _O_PUSH, _O_FAIL_T,
 _O_WORK, _O_PWORK, _O_POWORK, _O_PEAK, _O_MARGIN, _O_PUSHED) = (0, 1, 6, 11, 12, 13, 14, 15, 17, 19,
                                                                20, 21, 22, 23, 27, 31)
#: the failure margins of a step (``_O_MARGIN`` onwards; NaN where the step ended before): phase A's
#: least vertical ground force (N), swing time minus the shortest allowed (s), the foot-strike's
#: vertical impulse on the new stance foot (N s), phase B's least vertical ground force (N). A step
#: fails by flight exactly when a force or the impulse is <= 0, by a short swing when the swing
#: margin is < 0 (``learn.viability``).
MARGINS = ("ground_force_a", "swing_time", "impact_impulse", "ground_force_b")
N_OUT = 28 + len(MARGINS)
#: an external push: horizontal impulse (N s, + forward) on the torso, at a height above the hip
#: (m), at a time after mid-stance (s); see _push
_X_IMP, _X_HEIGHT, _X_TIME = 0, 1, 2
NO_PUSH = np.zeros(3)

#: the kernels below write this chain out (the absolute angles in _trig, _accel, _events, the
#: controlled set and the leg swap); model_table refuses a biped of another chain
_ANGLES = np.array([[1, 0, 0, 0, 0], [1, 1, 0, 0, 0], [1, 0, 1, 0, 0], [1, 1, 0, 1, 0], [1, 0, 1, 0, 1]],
                   dtype=float)
_CTRL = np.array([0, 2, 3, 4], dtype=np.int64)
#: the failures decided outside the guards (at foot-strike), as in sim.step.simulate_step
_F_OK, _F_STUB, _F_SHORT, _F_FLIGHT, _F_TIMEOUT, _F_SLIP = (
    int(Failure.OK), int(Failure.STUBBING), int(Failure.SWING_TOO_SHORT), int(Failure.FLIGHT),
    int(Failure.TIMEOUT), int(Failure.SLIP))
_SWAP = np.array([0, 2, 1, 4, 3], dtype=np.int64)


def model_table(bp: Biped, friction: float = math.inf, max_slip: float | None = None) -> np.ndarray:
    """Constant tables of the 5-link chain as one (19, 5) array (see the module docstring); the
    stance foot's friction coefficient (0: no cone) and ``simulation.max_slip`` (0: none, the
    foot does not slide) ride in the scalar row."""
    A = np.asarray(ANGLE_MATRIX, dtype=float)  # kinematics reads it from model.chain.FIVE_LINK
    ch = FIVE_LINK
    if not (np.array_equal(A, _ANGLES) and ch.controlled == tuple(_CTRL)
            and ch.leg_swap == tuple(_SWAP)):  # the compiled kernels write this topology out
        raise ValueError("fast simulator: model.chain.FIVE_LINK is not the 5-link chain its kernels "
                         "were written for")
    R = A[list(BODY_ANGLE)]
    C = bp.com_coeffs
    m = bp.masses
    W = C.T @ (m[:, None] * C)
    rjr = R.T @ (bp.inertias[:, None] * R)
    p = bp.params
    scal = np.array([m.sum(), p.g, friction if math.isfinite(friction) else 0.0, max_slip or 0.0, 0.0])
    tab = np.vstack([A, W, rjr, C.T @ m, bp.point_coeffs["swing_foot"], bp.point_coeffs["hip"], scal])
    return np.ascontiguousarray(tab, dtype=np.float64)


def settings_vector(st: StepSettings, *, rtol: float | None = None, atol: float | None = None,
                    hmax: float = FAST_HMAX, dt_check: float | None = None,
                    work: bool = False) -> np.ndarray:
    """StepSettings as a flat float array.

    The integrator honours ``simulation.rtol`` and ``atol`` (``rtol``, ``atol`` override them) and
    is always DOP853 (the config refuses another ``simulation.method`` with this simulator).
    ``dt_check`` (default half of ``simulation.max_step``) is the largest spacing of the event checks.
    """
    rtol = st.rtol if rtol is None else rtol
    atol = st.atol if atol is None else atol
    if st.tracking not in ("ideal", "computed-torque"):
        raise ValueError(f"unknown tracking {st.tracking!r}")
    if st.torque_limit < math.inf:  # the closed-form tracking error of the module docstring is lost
        raise ValueError("control.torque_limit: the fast simulator does not saturate torques; "
                         "use simulation.simulator: reference")
    v = np.zeros(_N_SET)
    v[_S_KP], v[_S_KD] = st.kp, st.kd
    v[_S_IDEAL] = 1.0 if st.tracking == "ideal" else 0.0
    v[_S_TA:_S_TA + 4] = st.target_a
    v[_S_TB:_S_TB + 4] = st.target_b
    v[_S_DA], v[_S_DB] = st.duration_a, st.duration_b
    v[_S_TMAX], v[_S_MINSW], v[_S_ISCALE] = st.max_phase_time, st.min_swing_time, st.impulse_scale
    v[_S_RTOL], v[_S_ATOL], v[_S_HMAX] = rtol, atol, hmax
    v[_S_DTC] = 0.5 * st.max_step if dt_check is None else dt_check
    v[_S_WORK] = 1.0 if work else 0.0
    v[_S_MATCH] = 1.0 if st.matched else 0.0
    v[_S_RISER] = st.riser
    if not np.all(np.isfinite(v)) or min(rtol, atol, hmax, v[_S_DTC]) <= 0:
        raise ValueError("fast simulator settings must be finite and positive")
    return v
