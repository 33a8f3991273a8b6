"""Fast one-step simulator: eq. 8 alone, compiled with numba (``simulation.simulator: fast``).

Under computed torque control (eqs. 4-7) the controlled coordinates ``th_c = [th0, th2, th3, th4]``
obey the closed-loop error dynamics ``e'' + Kd e' + Kp e = 0`` about their quintic references
(paper 4.1), so they are known in closed form:

- ``tracking: ideal``: ``e = 0``; ``th_c`` are the references exactly (positions, rates and
  accelerations of the quintic);
- ``tracking: computed-torque``: ``e(0) = 0`` (each reference starts at the phase-start position) and
  ``e'(0)`` is the phase-start rate of ``th_c`` (the rates left by the impact of eq. 3), so
  ``e(t) = e'(0) exp(-s t) S(t)`` with ``s = Kd / 2`` and ``S(t) = sinh(r t) / r``, ``t`` or
  ``sin(r t) / r`` for the over-, critically and under-damped cases (``r^2 = |s^2 - Kp|``).

Only the unactuated stance-thigh angle ``th1`` is integrated: the torso row of the pinned dynamics
(eq. 2, ``B_theta = [0; I4]``) gives the scalar eq. 8,
``M_theta[0, 1] th1dd = -(h_theta[0] + sum_{j in c} M_theta[0, j] thdd_j)``.
The torso row and bias term are written with the coefficient tables of ``model.kinematics``
(every COM is ``sum_k c_bk u(a_k)``), so for ``W = C^T diag(m) C`` and ``mc = C^T m``:

    M_theta = A^T [W_kl cos(a_k - a_l)] A + R^T diag(J) R,
    h_theta = A^T hv,  hv_k = sum_l W_kl sin(a_k - a_l) ad_l^2 + g mc_k sin a_k,
    P_C1,y  = sum_k mc_k (sin a_k add_k + cos a_k ad_k^2) + M g     (ground force, eq. 1 rows 1-2).

Integrator: Dormand-Prince 8(5,3) (the tableau of scipy's DOP853) with its own adaptive step,
a step boundary forced at the end of each quintic (jerk discontinuity), and an upper step of
``hmax``. Events (paper 2.3, 4.2) are checked by sign change, with scipy's direction rule, at the
step ends *and* at interior points no more than ``dt_check`` apart, evaluated on a quintic Hermite
interpolant of ``(th1, th1d, th1dd)``; a root is bracketed on the interpolant (Illinois) and then
polished by Newton iterations on exact integrator steps from the step start, so the event state
has the integrator's accuracy. Foot-strike is eq. 3 (a 9x9 KKT solve), followed by the leg swap and,
under ideal tracking, the momentum-conserving reset of the actuated rates (model-notes). Failure
classification follows :func:`deadbeat_cli.sim.step.simulate_step` check by check.

No Python runs per step inside :func:`evaluate_points_fast`: all rows go through one compiled call.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.integrate._ivp import dop853_coefficients as _dop

from ..model.chain import FIVE_LINK
from ..model.kinematics import ANGLE_MATRIX, BODY_ANGLE, Biped
from .batch import MapValues, check_inputs
from .step import (
    EVENT_FAILURE,
    GUARD_DIRECTIONS,
    PHASE_EVENTS,
    START_GUARDS,
    Failure,
    StepResult,
    StepSettings,
    Trajectory,
)

#: every kernel: cached, and numpy's float semantics (no ZeroDivisionError checks, which block
#: LLVM's optimisation of the branches in the inner loop)
_jit = njit(cache=True, error_model="numpy")
#: the small kernels of the right-hand side are inlined at numba-IR level (calls of jitted functions
#: with many array arguments cost more than the arithmetic)
_jit_inline = njit(cache=True, error_model="numpy", inline="always")

#: largest integrator step (s); events are still checked every ``dt_check`` inside a step
FAST_HMAX = 0.02

# ---- Butcher tableau of DOP853 (Hairer, Norsett, Wanner), as in scipy -------------------------
_NS = _dop.N_STAGES  # 12
_A = np.ascontiguousarray(_dop.A[:_NS, :_NS], dtype=np.float64)
_B = np.ascontiguousarray(_dop.B, dtype=np.float64)
_C = np.ascontiguousarray(_dop.C[:_NS], dtype=np.float64)
_E3 = np.ascontiguousarray(_dop.E3, dtype=np.float64)
_E5 = np.ascontiguousarray(_dop.E5, dtype=np.float64)
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0
_ERR_EXP = -1.0 / 8.0

# ---- layout of the model table (rows of 5) ----------------------------------------------------
_R_A, _R_W, _R_RJR, _R_MC, _R_SW, _R_HIP, _R_SCAL = 0, 5, 10, 15, 16, 17, 18

# ---- layout of the settings vector ------------------------------------------------------------
(_S_KP, _S_KD, _S_IDEAL, _S_TA, _S_TB, _S_DA, _S_DB, _S_TMAX, _S_MINSW, _S_ISCALE, _S_RTOL,
 _S_ATOL, _S_HMAX, _S_DTC, _S_WORK, _S_MATCH) = (0, 1, 2, 3, 7, 11, 12, 13, 14, 15, 16, 17, 18, 19,
                                                 20, 21)
_N_SET = 22

# ---- layout of the phase vector: reference start (4), end (4), duration, e'(0) (4), s, q, flag -
#: ... and a push's jump of the controlled rates (4) at phase time tp (< 0: no push) under
#: computed torque, which the PD law then damps like e'(0)
_P_R0, _P_R1, _P_T, _P_V0, _P_SIG, _P_Q, _P_HASV, _P_MATCH, _P_V1, _P_TP = (0, 4, 8, 9, 13, 14, 15,
                                                                           16, 17, 21)
_N_PH = 22

# ---- events: the guards of sim.step, in the order _events fills them -------------------------
_GUARDS = ("swing_foot_height", "stance_rate", "hip_height", "ground_force", "stance_thigh_angle")
_EV_SWING, _EV_RATE, _EV_HIP, _EV_FORCE, _EV_MID = range(5)
_EV_DIR = np.array([GUARD_DIRECTIONS[g] for g in _GUARDS], dtype=float)
_EV_NONE = -1  # time-out (or the integrator gave up)
_EV_STOP = -2  # step size underflow


def _phase_tables(phase: str) -> tuple[np.ndarray, np.ndarray, int]:
    """sim.step.PHASE_EVENTS[phase] as (active guards, failure code per guard, goal guard)."""
    events = PHASE_EVENTS[phase]
    active = np.array([int(g in events.values()) for g in _GUARDS], dtype=np.int64)
    codes = np.full(len(_GUARDS), int(Failure.TIMEOUT), dtype=np.int64)
    for name, g in events.items():
        codes[_GUARDS.index(g)] = int(EVENT_FAILURE.get(name, Failure.OK))
    return active, codes, _GUARDS.index(next(iter(events.values())))


_ACTIVE_A, _FAIL_A, _GOAL_A = _phase_tables("A")
_ACTIVE_B, _FAIL_B, _GOAL_B = _phase_tables("B")
#: the failure conditions checked at each phase start, in sim.step.START_GUARDS' order
_START = np.array([_GUARDS.index(PHASE_EVENTS["A"][n]) for n in START_GUARDS], dtype=np.int64)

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
_F_OK, _F_STUB, _F_SHORT, _F_FLIGHT, _F_TIMEOUT = (
    int(Failure.OK), int(Failure.STUBBING), int(Failure.SWING_TOO_SHORT), int(Failure.FLIGHT),
    int(Failure.TIMEOUT))
_SWAP = np.array([0, 2, 1, 4, 3], dtype=np.int64)


def model_table(bp: Biped) -> np.ndarray:
    """Constant tables of the 5-link chain as one (19, 5) array (see the module docstring)."""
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
    scal = np.array([m.sum(), p.g, 0.0, 0.0, 0.0])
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
    if not np.all(np.isfinite(v)) or min(rtol, atol, hmax, v[_S_DTC]) <= 0:
        raise ValueError("fast simulator settings must be finite and positive")
    return v


# ==============================================================================================
# compiled core

@_jit_inline
def _damped(t, sig, q):
    """``E, E', E''`` of ``e = e'(0) E(t)``, the solution of e'' + Kd e' + Kp e = 0, e(0) = 0, e'(0) = 1.

    ``E = exp(-sig t) S(t)`` with ``S'' = q S``, ``S(0) = 0``, ``S'(0) = 1`` (``sig = Kd/2``,
    ``q = sig^2 - Kp``); series near critical damping.
    """
    x = q * t * t
    if abs(x) < 1e-3:
        S = t * (1.0 + x * (1.0 / 6.0 + x * (1.0 / 120.0 + x / 5040.0)))
        Sd = 1.0 + x * (0.5 + x * (1.0 / 24.0 + x / 720.0))
    elif q > 0.0:
        r = math.sqrt(q)
        S = math.sinh(r * t) / r
        Sd = math.cosh(r * t)
    else:
        r = math.sqrt(-q)
        S = math.sin(r * t) / r
        Sd = math.cos(r * t)
    ex = math.exp(-sig * t)
    return ex * S, ex * (Sd - sig * S), ex * (q * S - 2.0 * sig * Sd + sig * sig * S)


@_jit_inline
def _controlled(t, ph, th, thd, thdd):
    """Fill th_c, thd_c, thdd_c at phase time ``t``: quintic reference (paper 4.1) plus error e(t).

    With ``_P_MATCH`` the reference itself starts at the rates ``v0`` (``control.reference``'s
    ``H`` basis, ``x += v0 T H(t / T)``) and the error is zero; else ``e = v0 E(t)``.
    """
    T = ph[_P_T]
    if t >= T:
        P, V, Acc = 1.0, 0.0, 0.0
        H, Hd, Hdd = 0.0, 0.0, 0.0
    elif t <= 0.0:
        P, V, Acc = 0.0, 0.0, 0.0
        H, Hd, Hdd = 0.0, 1.0, 0.0
    else:
        s = t / T
        s1 = 1.0 - s
        P = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
        V = 30.0 * s * s * s1 * s1 / T
        Acc = 60.0 * s * s1 * (1.0 - 2.0 * s) / (T * T)
        s2 = s * s
        H = T * (s - s2 * s * (6.0 - 8.0 * s + 3.0 * s2))
        Hd = 1.0 - s2 * (18.0 - 32.0 * s + 15.0 * s2)
        Hdd = (-36.0 * s + 96.0 * s2 - 60.0 * s2 * s) / T
    E, Ed, Edd = 0.0, 0.0, 0.0
    if ph[_P_MATCH] != 0.0:
        E, Ed, Edd = H, Hd, Hdd
    elif ph[_P_HASV] != 0.0:
        E, Ed, Edd = _damped(t, ph[_P_SIG], ph[_P_Q])
    tp = ph[_P_TP]
    F, Fd, Fdd = 0.0, 0.0, 0.0
    if tp >= 0.0 and t >= tp:  # a push's rate jump at tp, damped by the PD law from e(tp) = 0
        F, Fd, Fdd = _damped(t - tp, ph[_P_SIG], ph[_P_Q])
    for k in range(4):
        j = 0 if k == 0 else k + 1  # th_c = [th0, th2, th3, th4]
        r0 = ph[_P_R0 + k]
        d = ph[_P_R1 + k] - r0
        v0 = ph[_P_V0 + k]
        v1 = ph[_P_V1 + k]
        th[j] = r0 + d * P + v0 * E + v1 * F
        thd[j] = d * V + v0 * Ed + v1 * Fd
        thdd[j] = d * Acc + v0 * Edd + v1 * Fdd


@_jit_inline
def _trig(tab, th, thd, sa, ca, ad):
    """Sines and cosines of the absolute angles a = A th (kinematics.ANGLE_MATRIX), rates ad = A thd.

    ``a = [th0, th0+th1, th0+th2, th0+th1+th3, th0+th2+th4]``.
    """
    a1 = th[0] + th[1]
    a2 = th[0] + th[2]
    a3 = a1 + th[3]
    a4 = a2 + th[4]
    sa[0] = math.sin(th[0])
    ca[0] = math.cos(th[0])
    sa[1] = math.sin(a1)
    ca[1] = math.cos(a1)
    sa[2] = math.sin(a2)
    ca[2] = math.cos(a2)
    sa[3] = math.sin(a3)
    ca[3] = math.cos(a3)
    sa[4] = math.sin(a4)
    ca[4] = math.cos(a4)
    ad[0] = thd[0]
    ad[1] = thd[0] + thd[1]
    ad[2] = thd[0] + thd[2]
    ad[3] = ad[1] + thd[3]
    ad[4] = ad[2] + thd[4]


@_jit_inline
def _accel(tab, th, thd, thdd, sa, ca, ad):
    """Eq. 8: th1dd from the torso row of eq. 2 with thdd_c prescribed; sets thdd[1], returns it.

    Every absolute angle contains th0 (column 0 of A is ones), so
    ``M_theta[0, j] = RJR[0, j] + sum_k w_k A[k, j]`` with ``w_k = c_k (W c)_k + s_k (W s)_k`` and
    ``h_theta[0] = sum_k hv_k``, ``hv_k = s_k (W (c ad^2))_k - c_k (W (s ad^2))_k + g mc_k s_k``.
    """
    _trig(tab, th, thd, sa, ca, ad)
    g = tab[_R_SCAL, 1]
    # accelerations of the absolute angles without the th1dd contribution
    q0 = thdd[0]
    q2 = thdd[0] + thdd[2]
    num = (tab[_R_RJR, 0] * thdd[0] + tab[_R_RJR, 2] * thdd[2] + tab[_R_RJR, 3] * thdd[3]
           + tab[_R_RJR, 4] * thdd[4])
    m01 = tab[_R_RJR, 1]
    for k in range(5):
        wc = 0.0
        ws = 0.0
        wc2 = 0.0
        ws2 = 0.0
        for m in range(5):
            Wkm = tab[_R_W + k, m]
            a2 = ad[m] * ad[m]
            wc += Wkm * ca[m]
            ws += Wkm * sa[m]
            wc2 += Wkm * ca[m] * a2
            ws2 += Wkm * sa[m] * a2
        w = ca[k] * wc + sa[k] * ws
        hv = sa[k] * wc2 - ca[k] * ws2 + g * tab[_R_MC, k] * sa[k]
        if k == 0 or k == 1:
            acc = q0
        elif k == 2:
            acc = q2
        elif k == 3:
            acc = q0 + thdd[3]
        else:
            acc = q2 + thdd[4]
        num += hv + w * acc
        if k == 1 or k == 3:
            m01 += w
    thdd[1] = -num / m01
    return thdd[1]


@_jit
def _full_dynamics(tab, th, Mth, Mxy):
    """M_theta (5, 5) and M_xy_theta (2, 5) of eqs. 1-2 at ``th``."""
    sa = np.empty(5)
    ca = np.empty(5)
    ad = np.empty(5)
    _trig(tab, th, th, sa, ca, ad)
    D = np.empty((5, 5))
    for k in range(5):
        for m in range(5):
            D[k, m] = tab[_R_W + k, m] * (ca[k] * ca[m] + sa[k] * sa[m])
    for i in range(5):
        for j in range(5):
            s = tab[_R_RJR + i, j]
            for k in range(5):
                aki = tab[_R_A + k, i]
                if aki != 0.0:
                    for m in range(5):
                        s += aki * D[k, m] * tab[_R_A + m, j]
            Mth[i, j] = s
        Mxy[0, i] = 0.0
        Mxy[1, i] = 0.0
        for k in range(5):
            Mxy[0, i] += tab[_R_MC, k] * ca[k] * tab[_R_A + k, i]
            Mxy[1, i] += tab[_R_MC, k] * sa[k] * tab[_R_A + k, i]


@_jit_inline
def _joint_torques(tab, thdd, sa, ca, ad, tau):
    """Eq. 2's actuated torques ``tau = (M_theta thdd + h_theta)[1:]`` (``B_theta = [0; I4]``), N m.

    With the tables of the module docstring, ``tau = A^T z + R^T diag(J) R thdd``, ``z_k = sum_l
    W_kl (cos(a_k - a_l) add_l + sin(a_k - a_l) ad_l^2) + g mc_k sin a_k``, ``add = A thdd``.
    ``sa, ca, ad`` must be those of the state (``_eval`` leaves them so).
    """
    g = tab[_R_SCAL, 1]
    z = np.empty(5)
    for k in range(5):
        zk = g * tab[_R_MC, k] * sa[k]
        for m in range(5):
            add = 0.0
            for j in range(5):
                add += tab[_R_A + m, j] * thdd[j]
            cos_km = ca[k] * ca[m] + sa[k] * sa[m]
            sin_km = sa[k] * ca[m] - ca[k] * sa[m]
            zk += tab[_R_W + k, m] * (cos_km * add + sin_km * ad[m] * ad[m])
        z[k] = zk
    for i in range(1, 5):
        t = 0.0
        for j in range(5):
            t += tab[_R_A + j, i] * z[j] + tab[_R_RJR + i, j] * thdd[j]
        tau[i - 1] = t


@_jit_inline
def _power(tab, th, thd, thdd, sa, ca, ad, work):
    """Joint power at the full state: (sum tau_i thd_i, sum max(tau_i thd_i, 0)) over the four
    actuated joints (:func:`_joint_torques`); ``work[2:6]`` keep the peak |tau_i| seen so far."""
    tau = np.empty(4)
    _joint_torques(tab, thdd, sa, ca, ad, tau)
    net = 0.0
    pos = 0.0
    for i in range(4):
        p = tau[i] * thd[i + 1]
        net += p
        if p > 0.0:
            pos += p
        if abs(tau[i]) > work[2 + i]:
            work[2 + i] = abs(tau[i])
    return net, pos


@_jit_inline
def _events(tab, th, thd, thdd, sa, ca, ad, gv):
    """Event functions [y_C2 (2.3), th1dot, hip height, ground force y (eq. 1), th0 + th1]."""
    ysw = 0.0
    yhip = 0.0
    fy = tab[_R_SCAL, 0] * tab[_R_SCAL, 1]
    add0 = thdd[0]
    add1 = thdd[0] + thdd[1]
    add2 = thdd[0] + thdd[2]
    for k in range(5):
        ysw -= tab[_R_SW, k] * ca[k]
        yhip -= tab[_R_HIP, k] * ca[k]
        if k == 0:
            add = add0
        elif k == 1:
            add = add1
        elif k == 2:
            add = add2
        elif k == 3:
            add = add1 + thdd[3]
        else:
            add = add2 + thdd[4]
        fy += tab[_R_MC, k] * (sa[k] * add + ca[k] * ad[k] * ad[k])
    gv[_EV_SWING] = ysw
    gv[_EV_RATE] = thd[1]
    gv[_EV_HIP] = yhip
    gv[_EV_FORCE] = fy
    gv[_EV_MID] = th[0] + th[1]


@_jit_inline
def _eval(tab, ph, t, th1, th1d, th, thd, thdd, sa, ca, ad):
    """Full state at phase time t from (th1, th1d); returns th1dd (eq. 8)."""
    _controlled(t, ph, th, thd, thdd)
    th[1] = th1
    thd[1] = th1d
    return _accel(tab, th, thd, thdd, sa, ca, ad)


@_jit
def _rk_step(tab, ph, t, y, f, h, K, ynew, th, thd, thdd, sa, ca, ad):
    """One DOP853 step of size h from (t, y) with f = y'(t); K (13, 2) receives the stages."""
    K[0, 0] = f[0]
    K[0, 1] = f[1]
    for s in range(1, _NS):
        d0 = 0.0
        d1 = 0.0
        for j in range(s):
            a = _A[s, j]
            if a != 0.0:
                d0 += a * K[j, 0]
                d1 += a * K[j, 1]
        y0 = y[0] + h * d0
        y1 = y[1] + h * d1
        K[s, 0] = y1
        K[s, 1] = _eval(tab, ph, t + _C[s] * h, y0, y1, th, thd, thdd, sa, ca, ad)
    d0 = 0.0
    d1 = 0.0
    for j in range(_NS):
        d0 += _B[j] * K[j, 0]
        d1 += _B[j] * K[j, 1]
    ynew[0] = y[0] + h * d0
    ynew[1] = y[1] + h * d1
    K[_NS, 0] = ynew[1]
    K[_NS, 1] = _eval(tab, ph, t + h, ynew[0], ynew[1], th, thd, thdd, sa, ca, ad)


@_jit
def _err_norm(K, h, y, ynew, rtol, atol):
    """scipy's DOP853 error norm (the 5th- and 3rd-order estimates combined)."""
    e5n = 0.0
    e3n = 0.0
    for i in range(2):
        sc = atol + max(abs(y[i]), abs(ynew[i])) * rtol
        e5 = 0.0
        e3 = 0.0
        for s in range(_NS + 1):
            e5 += K[s, i] * _E5[s]
            e3 += K[s, i] * _E3[s]
        e5n += (e5 / sc) ** 2
        e3n += (e3 / sc) ** 2
    if e5n == 0.0 and e3n == 0.0:
        return 0.0
    return abs(h) * e5n / math.sqrt((e5n + 0.01 * e3n) * 2.0)


@_jit_inline
def _hermite(t0, h, y0, f0, y1, f1, t):
    """Quintic Hermite interpolant of th1 from (th1, th1d, th1dd) at both ends; (th1, th1d) at t."""
    u = (t - t0) / h
    u2 = u * u
    u3 = u2 * u
    u4 = u3 * u
    u5 = u4 * u
    H0 = 1.0 - 10.0 * u3 + 15.0 * u4 - 6.0 * u5
    H1 = u - 6.0 * u3 + 8.0 * u4 - 3.0 * u5
    H2 = 0.5 * (u2 - 3.0 * u3 + 3.0 * u4 - u5)
    H3 = 10.0 * u3 - 15.0 * u4 + 6.0 * u5
    H4 = -4.0 * u3 + 7.0 * u4 - 3.0 * u5
    H5 = 0.5 * (u3 - 2.0 * u4 + u5)
    D0 = -30.0 * u2 + 60.0 * u3 - 30.0 * u4
    D1 = 1.0 - 18.0 * u2 + 32.0 * u3 - 15.0 * u4
    D2 = 0.5 * (2.0 * u - 9.0 * u2 + 12.0 * u3 - 5.0 * u4)
    D4 = -12.0 * u2 + 28.0 * u3 - 15.0 * u4
    D5 = 0.5 * (3.0 * u2 - 8.0 * u3 + 5.0 * u4)
    hh = h * h
    p = H0 * y0[0] + H1 * h * y0[1] + H2 * hh * f0[1] + H3 * y1[0] + H4 * h * y1[1] + H5 * hh * f1[1]
    v = (D0 * (y0[0] - y1[0]) + D1 * h * y0[1] + D2 * hh * f0[1] + D4 * h * y1[1]
         + D5 * hh * f1[1]) / h
    return p, v


@_jit
def _g_interp(tab, ph, t0, h, y0, f0, y1, f1, t, e, th, thd, thdd, sa, ca, ad, gv):
    p, v = _hermite(t0, h, y0, f0, y1, f1, t)
    _eval(tab, ph, t, p, v, th, thd, thdd, sa, ca, ad)
    _events(tab, th, thd, thdd, sa, ca, ad, gv)
    return gv[e]


@_jit
def _root_interp(tab, ph, t0, h, y0, f0, y1, f1, ta, ga, tb, gb, e, th, thd, thdd, sa, ca, ad, gv):
    """Root of event e in [ta, tb] on the interpolant (Illinois false position); ga, gb bracket it."""
    if ga == 0.0:
        return ta
    if gb == 0.0:
        return tb
    side = 0
    for _ in range(200):
        if tb - ta <= 1e-15 * max(1.0, abs(tb)):
            break
        tc = (ta * gb - tb * ga) / (gb - ga)
        if not (ta < tc < tb):
            tc = 0.5 * (ta + tb)
        gc = _g_interp(tab, ph, t0, h, y0, f0, y1, f1, tc, e, th, thd, thdd, sa, ca, ad, gv)
        if gc == 0.0:
            return tc
        if (gc > 0.0) == (gb > 0.0):
            tb, gb = tc, gc
            if side == 1:
                ga *= 0.5
            side = 1
        else:
            ta, ga = tc, gc
            if side == -1:
                gb *= 0.5
            side = -1
    return tb if abs(gb) < abs(ga) else ta


@_jit
def _polish(tab, ph, t0, h, y0, f0, y1, f1, tr, e, K, ys, th, thd, thdd, sa, ca, ad, gv):
    """Newton iterations on exact integrator steps from t0: the event time to the integrator's accuracy.

    Leaves the exact state at the returned time in ``ys``.
    """
    dt = 1e-7 * h
    gp = _g_interp(tab, ph, t0, h, y0, f0, y1, f1, tr + dt, e, th, thd, thdd, sa, ca, ad, gv)
    gm = _g_interp(tab, ph, t0, h, y0, f0, y1, f1, tr - dt, e, th, thd, thdd, sa, ca, ad, gv)
    slope = (gp - gm) / (2.0 * dt)  # chord method: the interpolant's slope is accurate to ~1e-6
    good = slope != 0.0 and math.isfinite(slope)
    t_done = -1.0  # time at which ys holds the exact state
    for _ in range(8):
        hs = tr - t0
        if hs > 0.0:
            _rk_step(tab, ph, t0, y0, f0, hs, K, ys, th, thd, thdd, sa, ca, ad)
        else:
            ys[0] = y0[0]
            ys[1] = y0[1]
        t_done = tr
        if not good:
            break
        _eval(tab, ph, tr, ys[0], ys[1], th, thd, thdd, sa, ca, ad)
        _events(tab, th, thd, thdd, sa, ca, ad, gv)
        step = gv[e] / slope
        if abs(step) > 0.01 * h:  # grazing root: keep the interpolant's
            break
        tn = min(max(tr - step, t0), t0 + 1.01 * h)
        if abs(tn - tr) <= 4e-16 * max(1.0, abs(tr)):
            break
        tr = tn
    if t_done != tr:
        hs = tr - t0
        if hs > 0.0:
            _rk_step(tab, ph, t0, y0, f0, hs, K, ys, th, thd, thdd, sa, ca, ad)
        else:
            ys[0] = y0[0]
            ys[1] = y0[1]
    return tr


@_jit
def _triggered(gold, gnew, direction):
    """scipy's rule: a falling event fires if g_old >= 0 >= g_new, a rising one if g_old <= 0 <= g_new."""
    if direction < 0.0:
        return gold >= 0.0 and gnew <= 0.0
    return gold <= 0.0 and gnew >= 0.0


@_jit
def _event_failure(ev, codes):
    """Failure code of a terminal event other than the phase's goal (``codes``: _FAIL_A or _FAIL_B,
    from sim.step.PHASE_EVENTS); a time-out or an integrator that gave up is a time-out."""
    return codes[ev] if ev >= 0 else _F_TIMEOUT


@_jit
def _record(rec, nrec, t, p, v):
    """Append (t, th1, th1d) to the dense samples ``rec`` (R, 3) while there is room."""
    n = nrec[0]
    if n < rec.shape[0]:
        rec[n, 0] = t
        rec[n, 1] = p
        rec[n, 2] = v
        nrec[0] = n + 1


@_jit
def _run_phase(tab, ph, y_init, active, t_end, rtol, atol, hmax, dt_check, yout, t0, work, rec,
               nrec, fmin):
    """Integrate eq. 8 over one stance phase from phase time ``t0`` until the first active event or
    ``t_end``.

    Returns (event index or -1 for time-out, time); ``yout`` receives (th1, th1d) there. The
    failure conditions of START_GUARDS are checked at ``t0`` (a phase start, or just after a push).
    ``work`` (2,) accumulates the joints' net and positive work (J): the trapezoidal rule on the
    event-check points (at most ``dt_check`` apart) of :func:`_power`; an empty ``work`` skips it
    (it costs about half a step); ``work[2:6]`` receive the peak |torque| of each joint there.
    ``rec`` (R, 3) receives (t, th1, th1d) at the same points while it has room (R = 0: none).
    ``fmin`` (1,) receives the least vertical ground force at the phase start and those points (0
    where the flight guard fires).
    """
    dowork = work.size > 0
    p_net = p_pos = q_net = q_pos = 0.0
    th = np.zeros(5)
    thd = np.zeros(5)
    thdd = np.zeros(5)
    sa = np.empty(5)
    ca = np.empty(5)
    ad = np.empty(5)
    gold = np.empty(5)
    gnew = np.empty(5)
    gv = np.empty(5)
    K = np.empty((_NS + 1, 2))
    y = np.empty(2)
    f = np.empty(2)
    ynew = np.empty(2)
    fnew = np.empty(2)
    ys = np.empty(2)
    T = ph[_P_T]

    t = t0
    y[0] = y_init[0]
    y[1] = y_init[1]
    f[0] = y[1]
    f[1] = _eval(tab, ph, t, y[0], y[1], th, thd, thdd, sa, ca, ad)
    if dowork:
        p_net, p_pos = _power(tab, th, thd, thdd, sa, ca, ad, work)
    _record(rec, nrec, t, y[0], y[1])
    _events(tab, th, thd, thdd, sa, ca, ad, gold)
    fmin[0] = min(fmin[0], gold[_EV_FORCE])
    for e in _START:  # a failure condition that already holds at the phase start is a failure
        if active[e] != 0 and _EV_DIR[e] * gold[e] >= 0.0:
            yout[0] = y[0]
            yout[1] = y[1]
            return e, t0
    h_abs = min(1e-3, hmax)
    while t < t_end:
        min_step = 10.0 * max(abs(t) * 2.220446049250313e-16, 5e-324)
        h_abs = min(max(h_abs, min_step), hmax)
        rejected = False
        while True:
            if h_abs < min_step:
                yout[0] = y[0]
                yout[1] = y[1]
                return _EV_STOP, t
            t_new = t + h_abs
            truncated = False
            if t < T < t_new:
                t_new = T  # step boundary at the end of the quintic (its jerk jumps there)
                truncated = True
            if t_new > t_end:
                t_new = t_end
                truncated = True
            h = t_new - t
            _rk_step(tab, ph, t, y, f, h, K, ynew, th, thd, thdd, sa, ca, ad)
            err = _err_norm(K, h, y, ynew, rtol, atol)
            if err < 1.0:
                if err == 0.0:
                    fac = _MAX_FACTOR
                else:
                    fac = min(_MAX_FACTOR, _SAFETY * err**_ERR_EXP)
                if rejected:
                    fac = min(1.0, fac)
                if not truncated:  # a full step: grow or shrink as the controller says
                    h_abs = h * fac
                elif fac < 1.0:  # a step truncated at a boundary: keep the proposal unless too big
                    h_abs = min(h_abs, h * fac)
                break
            if not math.isfinite(err):
                fac = _MIN_FACTOR
            else:
                fac = max(_MIN_FACTOR, _SAFETY * err**_ERR_EXP)
            h_abs = h * fac
            rejected = True
        fnew[0] = K[_NS, 0]
        fnew[1] = K[_NS, 1]
        # ---- events: sign changes at interior points and at the step end
        n = int(math.ceil(h / dt_check - 1e-9))
        n = max(n, 1)
        ta = t
        for i in range(1, n + 1):
            if i == n:
                tb = t_new
                p, v = ynew[0], ynew[1]
            else:
                tb = t + h * i / n
                p, v = _hermite(t, h, y, f, ynew, fnew, tb)
            _eval(tab, ph, tb, p, v, th, thd, thdd, sa, ca, ad)
            if dowork:
                q_net, q_pos = _power(tab, th, thd, thdd, sa, ca, ad, work)
            _events(tab, th, thd, thdd, sa, ca, ad, gnew)
            best = -1
            tbest = 0.0
            for e in range(5):
                if active[e] != 0 and _triggered(gold[e], gnew[e], _EV_DIR[e]):
                    ga = gold[e]
                    gb = gnew[e]
                    tr = _root_interp(tab, ph, t, h, y, f, ynew, fnew, ta, ga, tb, gb, e,
                                      th, thd, thdd, sa, ca, ad, gv)
                    if best < 0 or tr < tbest:
                        best = e
                        tbest = tr
            if best >= 0:
                tr = _polish(tab, ph, t, h, y, f, ynew, fnew, tbest, best, K, ys,
                             th, thd, thdd, sa, ca, ad, gv)
                if dowork:
                    _eval(tab, ph, tr, ys[0], ys[1], th, thd, thdd, sa, ca, ad)
                    q_net, q_pos = _power(tab, th, thd, thdd, sa, ca, ad, work)
                    work[0] += 0.5 * (tr - ta) * (p_net + q_net)
                    work[1] += 0.5 * (tr - ta) * (p_pos + q_pos)
                yout[0] = ys[0]
                yout[1] = ys[1]
                _record(rec, nrec, tr, ys[0], ys[1])
                if best == _EV_FORCE:
                    fmin[0] = min(fmin[0], 0.0)
                return best, tr
            if dowork:
                work[0] += 0.5 * (tb - ta) * (p_net + q_net)
                work[1] += 0.5 * (tb - ta) * (p_pos + q_pos)
                p_net = q_net
                p_pos = q_pos
            _record(rec, nrec, tb, p, v)
            fmin[0] = min(fmin[0], gnew[_EV_FORCE])
            for e in range(5):
                gold[e] = gnew[e]
            ta = tb
        t = t_new
        y[0] = ynew[0]
        y[1] = ynew[1]
        f[0] = fnew[0]
        f[1] = fnew[1]
    yout[0] = y[0]
    yout[1] = y[1]
    return _EV_NONE, t


@_jit
def _push(tab, ph, t, y, impulse, height, ideal):
    """A horizontal impulse ``P`` on the torso at ``height`` above the hip, stance foot pinned:
    ``M_theta dthd = J^T P + B dtau`` (eq. 2's impulsive form, B = [0; I4]).

    ``(J^T P)_j = P dx_p/dth_j`` with ``x_p = sum_k c_hip,k sin a_k - height sin a_0``; its torso
    entry is the impulse's moment about the stance foot, ``-y_p P``.

    - ``ideal``: impulsive joint torques keep the controlled rates, so only ``th1dot`` jumps,
      ``M[0, 1] dth1dot = -y_p P`` (the angular momentum about the foot changes by the moment);
    - computed torque: the torques are finite, ``dtau = 0`` and ``dthd = M^-1 J^T P``; the
      controlled rates' jump becomes a tracking error that the PD law damps (``_P_V1``, ``_P_TP``).
    """
    th = np.zeros(5)
    thd = np.zeros(5)
    thdd = np.zeros(5)
    _controlled(t, ph, th, thd, thdd)
    th[1] = y[0]
    sa = np.empty(5)
    ca = np.empty(5)
    ad = np.empty(5)
    _trig(tab, th, thd, sa, ca, ad)
    Mth = np.empty((5, 5))
    Mxy = np.empty((2, 5))
    _full_dynamics(tab, th, Mth, Mxy)
    Q = np.zeros(5)
    for k in range(5):
        dx = tab[_R_HIP, k] * ca[k] - (height * ca[0] if k == 0 else 0.0)  # d x_p / d a_k
        for jj in range(5):
            Q[jj] += impulse * dx * tab[_R_A + k, jj]
    if ideal:
        y[1] += Q[0] / Mth[0, 1]
        return
    dthd = np.linalg.solve(Mth, Q)
    y[1] += dthd[1]
    for k in range(4):
        ph[_P_V1 + k] = dthd[_CTRL[k]]
    ph[_P_TP] = t


@_jit
def _phase_with_push(tab, ph, y0, active, tmax, rtol, atol, hmax, dtc, y, push, t_push, work, rec,
                     nrec, ideal, fmin):
    """``_run_phase`` from 0 with the push applied at phase time ``t_push`` if the phase lasts that
    long; returns (event, time, pushed)."""
    if push[_X_IMP] == 0.0 or t_push < 0.0 or t_push >= tmax:
        ev, t = _run_phase(tab, ph, y0, active, tmax, rtol, atol, hmax, dtc, y, 0.0, work, rec,
                           nrec, fmin)
        return ev, t, False
    if t_push > 0.0:
        ev, t = _run_phase(tab, ph, y0, active, t_push, rtol, atol, hmax, dtc, y, 0.0, work, rec,
                           nrec, fmin)
        if ev != _EV_NONE or t < t_push:  # an event first (or the integrator gave up)
            return ev, t, False
    else:
        y[0] = y0[0]
        y[1] = y0[1]
    _push(tab, ph, t_push, y, push[_X_IMP], push[_X_HEIGHT], ideal)
    yp = np.empty(2)
    yp[0] = y[0]
    yp[1] = y[1]
    ev, t = _run_phase(tab, ph, yp, active, tmax, rtol, atol, hmax, dtc, y, t_push, work, rec, nrec,
                       fmin)
    return ev, t, True


@_jit
def _foot_strike(tab, th, thd, push, qd_plus, imp_c2, imp_c1):
    """Eq. 3: ``[[M, -J2^T], [J2, 0]] [qd+; I_C2] = [M qd- + J1^T I_C1; 0]`` (stance foot at the origin).

    ``push`` (N s) acts at the trailing foot C1 along the stance calf, ``[-sin a13, cos a13]``.
    """
    Mth = np.empty((5, 5))
    Mxy = np.empty((2, 5))
    _full_dynamics(tab, th, Mth, Mxy)
    mt = tab[_R_SCAL, 0]
    sa = np.empty(5)
    ca = np.empty(5)
    ad = np.empty(5)
    _trig(tab, th, th, sa, ca, ad)
    J2 = np.zeros((2, 7))
    J2[0, 0] = 1.0
    J2[1, 1] = 1.0
    for j in range(5):
        for k in range(5):
            akj = tab[_R_A + k, j]
            J2[0, 2 + j] += tab[_R_SW, k] * ca[k] * akj
            J2[1, 2 + j] += tab[_R_SW, k] * sa[k] * akj
    M = np.zeros((7, 7))
    M[0, 0] = mt
    M[1, 1] = mt
    for j in range(5):
        for d in range(2):
            M[d, 2 + j] = Mxy[d, j]
            M[2 + j, d] = Mxy[d, j]
        for i in range(5):
            M[2 + i, 2 + j] = Mth[i, j]
    a13 = 0.0
    for j in range(5):
        a13 += tab[_R_A + 3, j] * th[j]
    imp_c1[0] = -push * math.sin(a13)
    imp_c1[1] = push * math.cos(a13)
    Kk = np.zeros((9, 9))
    rhs = np.zeros(9)
    for i in range(7):
        s = 0.0
        for j in range(7):
            Kk[i, j] = M[i, j]
            if j >= 2:
                s += M[i, j] * thd[j - 2]
        rhs[i] = s
        for d in range(2):
            Kk[i, 7 + d] = -J2[d, i]
            Kk[7 + d, i] = J2[d, i]
    rhs[0] += imp_c1[0]  # J1 = [I2, 0]: the push-off enters the base rows only
    rhs[1] += imp_c1[1]
    sol = np.linalg.solve(Kk, rhs)
    for i in range(7):
        qd_plus[i] = sol[i]
    imp_c2[0] = sol[7]
    imp_c2[1] = sol[8]


@_jit
def _phase_vector(start, target, duration, rates, kp, kd, ph, matched):
    """References from ``start`` (th_c at phase start) to ``target``; with ``matched`` starting at
    the start rates of th_c (zero error), else at rest with e'(0) = the start rates."""
    hasv = 0.0
    for k in range(4):
        ph[_P_R0 + k] = start[_CTRL[k]]
        ph[_P_R1 + k] = target[k]
        ph[_P_V0 + k] = rates[_CTRL[k]]
        if rates[_CTRL[k]] != 0.0:
            hasv = 1.0
    ph[_P_T] = duration
    ph[_P_SIG] = 0.5 * kd
    ph[_P_Q] = 0.25 * kd * kd - kp
    ph[_P_HASV] = hasv
    ph[_P_MATCH] = 1.0 if matched and hasv != 0.0 else 0.0
    for k in range(4):
        ph[_P_V1 + k] = 0.0
    ph[_P_TP] = -1.0


@_jit
def _mid_stance(cfg, speed, th, thd):
    """The 1-D map's mid-stance state: controlled coordinates on the phase-B target, ``th1 = -th0``,
    at rest but for ``th1d = speed``."""
    th[0] = cfg[_S_TB]
    th[1] = -cfg[_S_TB]
    th[2] = cfg[_S_TB + 1]
    th[3] = cfg[_S_TB + 2]
    th[4] = cfg[_S_TB + 3]
    for i in range(5):
        thd[i] = 0.0
    thd[1] = speed


@_jit
def _step_core(tab, cfg, th, thd, alpha, push_frac, push, out, rec, nrec, phs):
    """One step of the Poincare map (eq. 9) from the mid-stance state (th, thd) (5 + 5); fills
    ``out`` (N_OUT,).

    The order of the checks is that of ``sim.step.simulate_step``. ``push`` (3,): an external
    impulse at a time after mid-stance (``_push``; in phase B if the foot-strike comes first, at
    the start of phase B if it is the foot-strike time; not applied if the step ends first).
    ``rec`` (2, R, 3) and ``nrec`` (2,) receive each phase's dense samples (``_record``; R = 0:
    none) and ``phs`` (2, _N_PH) the phases' reference vectors.
    """
    for i in range(N_OUT):
        out[i] = np.nan
    kp = cfg[_S_KP]
    kd = cfg[_S_KD]
    rtol = cfg[_S_RTOL]
    atol = cfg[_S_ATOL]
    hmax = cfg[_S_HMAX]
    dtc = cfg[_S_DTC]
    tmax = cfg[_S_TMAX]
    # ---- phase A: mid-stance -> foot-strike
    tgt = np.empty(4)
    for k in range(4):
        tgt[k] = cfg[_S_TA + k]
    tgt[1] = alpha
    ph = np.empty(_N_PH)
    _phase_vector(th, tgt, cfg[_S_DA], thd, kp, kd, ph, cfg[_S_MATCH] != 0.0)
    y = np.empty(2)
    y0 = np.empty(2)
    y0[0] = th[1]
    y0[1] = thd[1]
    # the joints' net and positive work (J), continuous and impulsive; empty: not wanted
    # and the peak |torque| of each joint (N m)
    work = np.zeros(6 if cfg[_S_WORK] != 0.0 else 0)
    fmin = np.full(1, np.inf)
    ev, ta, pushed = _phase_with_push(tab, ph, y0, _ACTIVE_A, tmax, rtol, atol, hmax, dtc, y, push,
                                      push[_X_TIME], work, rec[0], nrec[0:1], cfg[_S_IDEAL] != 0.0,
                                      fmin)
    phs[0, :] = ph
    out[_O_MARGIN] = fmin[0]
    out[_O_PUSHED] = 1.0 if pushed else 0.0
    if ev != _GOAL_A:
        out[_O_FAIL] = _event_failure(ev, _FAIL_A)
        out[_O_FAIL_T] = ta
        return
    tha = np.zeros(5)
    thda = np.zeros(5)
    thdda = np.zeros(5)
    _controlled(ta, ph, tha, thda, thdda)
    tha[1] = y[0]
    thda[1] = y[1]
    sa = np.empty(5)
    ca = np.empty(5)
    ad = np.empty(5)
    _trig(tab, tha, thda, sa, ca, ad)
    foot_x = 0.0
    for k in range(5):
        foot_x += tab[_R_SW, k] * sa[k]
    out[_O_MARGIN + 1] = ta - cfg[_S_MINSW]
    if foot_x <= 0.0:
        out[_O_FAIL] = _F_STUB
        out[_O_FAIL_T] = ta
        return
    if ta < cfg[_S_MINSW]:
        out[_O_FAIL] = _F_SHORT
        out[_O_FAIL_T] = ta
        out[_O_SWING_T] = ta
        return
    # ---- foot-strike with push-off (eq. 3), then the leg swap
    qd_plus = np.empty(7)
    imp2 = np.empty(2)
    imp1 = np.empty(2)
    _foot_strike(tab, tha, thda, push_frac * cfg[_S_ISCALE], qd_plus, imp2, imp1)
    out[_O_MARGIN + 2] = imp2[1]
    if imp2[1] <= 0.0:
        out[_O_FAIL] = _F_FLIGHT
        out[_O_FAIL_T] = ta
        out[_O_SWING_T] = ta
        return
    thb = np.empty(5)
    thdb = np.empty(5)
    for i in range(5):
        thb[i] = tha[_SWAP[i]]
        thdb[i] = qd_plus[2 + _SWAP[i]]
    # the push-off's work: I_C1 . (v1- + v1+) / 2 with the trailing foot at rest before
    out[_O_POWORK] = 0.5 * (imp1[0] * qd_plus[0] + imp1[1] * qd_plus[1])
    if cfg[_S_IDEAL] != 0.0:
        # impulsive internal torques bring th_c to rest: angular momentum about the new stance foot
        Mth = np.empty((5, 5))
        Mxy = np.empty((2, 5))
        _full_dynamics(tab, thb, Mth, Mxy)
        mom = 0.0
        for j in range(5):
            mom += Mth[0, j] * thdb[j]
        before = thdb.copy()
        for j in range(5):
            thdb[j] = 0.0
        thdb[1] = mom / Mth[0, 1]
        # their work, joint by joint: impulse (M dthd)_i times the mean of the rates before and after
        for i in range(1, 5 if work.size > 0 else 1):  # (the impulsive torques have no peak)
            imp = 0.0
            for j in range(5):
                imp += Mth[i, j] * (thdb[j] - before[j])
            w = 0.5 * imp * (before[i] + thdb[i])
            work[0] += w
            if w > 0.0:
                work[1] += w
    # ---- phase B: foot-strike -> next mid-stance
    tgtb = np.empty(4)
    for k in range(4):
        tgtb[k] = cfg[_S_TB + k]
    _phase_vector(thb, tgtb, cfg[_S_DB], thdb, kp, kd, ph, cfg[_S_MATCH] != 0.0)
    y0[0] = thb[1]
    y0[1] = thdb[1]
    t_push_b = -1.0 if pushed else push[_X_TIME] - ta
    fmin[0] = np.inf
    ev, tb, pushed_b = _phase_with_push(tab, ph, y0, _ACTIVE_B, tmax, rtol, atol, hmax, dtc, y, push,
                                        t_push_b, work, rec[1], nrec[1:2], cfg[_S_IDEAL] != 0.0,
                                        fmin)
    phs[1, :] = ph
    out[_O_MARGIN + 3] = fmin[0]
    if pushed_b:
        out[_O_PUSHED] = 1.0
    out[_O_SWING_T] = ta
    out[_O_LEN] = foot_x
    out[_O_IMP] = imp2[0]
    out[_O_IMP + 1] = imp2[1]
    out[_O_PUSH] = imp1[0]
    out[_O_PUSH + 1] = imp1[1]
    if ev != _GOAL_B:
        out[_O_FAIL] = _event_failure(ev, _FAIL_B)
        out[_O_FAIL_T] = ta + tb
        return
    thm = np.zeros(5)
    thdm = np.zeros(5)
    thddm = np.zeros(5)
    _controlled(tb, ph, thm, thdm, thddm)
    thm[1] = y[0]
    thdm[1] = y[1]
    out[_O_FAIL] = _F_OK
    if work.size > 0:
        out[_O_WORK] = work[0]
        out[_O_PWORK] = work[1]
        for i in range(4):
            out[_O_PEAK + i] = work[2 + i]
    for i in range(5):
        out[_O_TH + i] = thm[i]
        out[_O_THD + i] = thdm[i]
    out[_O_STEP_T] = ta + tb
    out[_O_B_T] = tb


@_jit
def _batch(tab, cfg, x, pushes):
    """All rows of ``x`` (N, 3: speed, foot placement, push-off) in one compiled loop, with the push
    of the same row of ``pushes`` (N, 3; or (0, 3): none); returns (N, N_OUT)."""
    n = x.shape[0]
    out = np.empty((n, N_OUT))
    th = np.empty(5)
    thd = np.empty(5)
    rec = np.empty((2, 0, 3))
    nrec = np.zeros(2, dtype=np.int64)
    phs = np.empty((2, _N_PH))
    for i in range(n):
        _mid_stance(cfg, x[i, 0], th, thd)
        _step_core(tab, cfg, th, thd, x[i, 1], x[i, 2], pushes[i] if pushes.shape[0] > 0 else NO_PUSH,
                   out[i], rec, nrec, phs)
    return out


@_jit
def _batch_state(tab, cfg, states, controls, pushes):
    """Like ``_batch`` from full mid-stance states ``states`` (N, 10: th, thd) with ``controls``
    (N, 2: foot placement, push-off)."""
    n = states.shape[0]
    out = np.empty((n, N_OUT))
    rec = np.empty((2, 0, 3))
    nrec = np.zeros(2, dtype=np.int64)
    phs = np.empty((2, _N_PH))
    for i in range(n):
        _step_core(tab, cfg, states[i, :5].copy(), states[i, 5:].copy(), controls[i, 0],
                   controls[i, 1], pushes[i] if pushes.shape[0] > 0 else NO_PUSH, out[i], rec,
                   nrec, phs)
    return out


@_jit
def _dense_step(tab, cfg, th, thd, alpha, push_frac, push, rows):
    """One step from (th, thd) with dense samples: returns (out, traj (2, rows, 15), counts (2,)),
    each sample (t, th 5, thd 5, tau 4) in its phase's own labelling and time."""
    out = np.empty(N_OUT)
    rec = np.empty((2, rows, 3))
    nrec = np.zeros(2, dtype=np.int64)
    phs = np.full((2, _N_PH), np.nan)
    _step_core(tab, cfg, th, thd, alpha, push_frac, push, out, rec, nrec, phs)
    traj = np.full((2, rows, 15), np.nan)
    q = np.zeros(5)
    qd = np.zeros(5)
    qdd = np.zeros(5)
    sa = np.empty(5)
    ca = np.empty(5)
    ad = np.empty(5)
    tau = np.empty(4)
    for k in range(2):
        for r in range(nrec[k]):
            t = rec[k, r, 0]
            _eval(tab, phs[k], t, rec[k, r, 1], rec[k, r, 2], q, qd, qdd, sa, ca, ad)
            _joint_torques(tab, qdd, sa, ca, ad, tau)
            traj[k, r, 0] = t
            traj[k, r, 1:6] = q
            traj[k, r, 6:11] = qd
            traj[k, r, 11:15] = tau
    return out, traj, nrec


# ==============================================================================================
# Python API

def _check_finite(name: str, x: float) -> None:
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x!r}")


def _result(row: np.ndarray, trajectory: Trajectory | None = None) -> StepResult:
    failure = Failure(int(row[_O_FAIL]))
    ok = failure == Failure.OK
    nan5 = np.full(5, np.nan)
    return StepResult(
        failure=failure,
        th=row[_O_TH:_O_TH + 5].copy() if ok else nan5,
        thd=row[_O_THD:_O_THD + 5].copy() if ok else nan5.copy(),
        step_time=float(row[_O_STEP_T]), swing_time=float(row[_O_SWING_T]),
        phase_b_time=float(row[_O_B_T]), step_length=float(row[_O_LEN]),
        impact_impulse=row[_O_IMP:_O_IMP + 2].copy(), push_off_impulse=row[_O_PUSH:_O_PUSH + 2].copy(),
        failure_time=float(row[_O_FAIL_T]), peak_torque=row[_O_PEAK:_O_PEAK + 4].copy(),
        joint_work=float(row[_O_WORK]), positive_work=float(row[_O_PWORK]),
        push_off_work=float(row[_O_POWORK]), trajectory=trajectory,
    )


def _trajectory(traj: np.ndarray, counts: np.ndarray, step_length: float,
                samples_per_phase: int) -> Trajectory:
    """The dense samples of :func:`_dense_step` as a ``Trajectory`` (about ``samples_per_phase``
    evenly spread samples of each phase, its end included)."""
    parts = []
    t_off = 0.0
    for k in range(2):
        rows = traj[k, :int(counts[k])]
        if len(rows) == 0:
            continue
        pick = np.unique(np.round(np.linspace(0, len(rows) - 1, min(samples_per_phase, len(rows))))
                         .astype(int))
        rows = rows[pick]
        parts.append(dict(t=rows[:, 0] + t_off, th=rows[:, 1:6], thd=rows[:, 6:11],
                          torque=rows[:, 11:15], phase=np.full(len(rows), k),
                          stance_x=np.full(len(rows), 0.0 if k == 0 else step_length)))
        t_off += rows[-1, 0]
    return Trajectory(**{key: np.concatenate([p[key] for p in parts]) for key in parts[0]})


#: ``pushes`` of the compiled batches meaning "no push in any row"
_NO_PUSHES = np.empty((0, 3))


def _rows(x: np.ndarray, width: int, name: str) -> np.ndarray:
    a = np.ascontiguousarray(np.asarray(x, dtype=float)).reshape(-1, width)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite")
    return a


def fast_step_from_speed(bp: Biped, st: StepSettings, speed: float, foot_placement: float,
                         push_off: float, **kw: float) -> StepResult:
    """The 1-D step-to-step map (eq. 10) by the fast simulator; like ``sim.step.step_from_speed``.

    ``push_off`` is the fraction of M sqrt(g L). No dense trajectory. ``kw`` go to
    :func:`settings_vector` (``rtol``, ``atol``, ``hmax``, ``dt_check``, ``work``).
    """
    _check_finite("mid_stance_speed", speed)
    _check_finite("foot_placement", foot_placement)
    _check_finite("push_off", push_off)
    x = np.array([[speed, foot_placement, push_off]], dtype=float)
    return _result(_batch(model_table(bp), settings_vector(st, **kw), x, _NO_PUSHES)[0])


@dataclass(frozen=True, eq=False)
class CompiledPlant:
    """One biped (``model_table``) under one set of step settings (``settings_vector``), stepped by
    the compiled kernels; a mismatched plant is another biped under the model's settings.

    The compiled backend of the plant: :meth:`step` from a full mid-stance state is the
    counterpart of :func:`deadbeat_cli.sim.step.simulate_step`, :meth:`evaluate` of
    ``sim.batch.evaluate_points``.
    """

    table: np.ndarray
    settings: np.ndarray

    @classmethod
    def of(cls, bp: Biped, st: StepSettings, **kw: float) -> CompiledPlant:
        return cls(model_table(bp), settings_vector(st, **kw))

    def _pushes(self, pushes: np.ndarray | None, n: int) -> np.ndarray:
        if pushes is None:
            return _NO_PUSHES
        pu = _rows(pushes, 3, "pushes")
        if len(pu) != n:
            raise ValueError(f"pushes: {len(pu)} rows for {n} steps")
        return pu

    def mid_stance(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """The 1-D map's mid-stance state (``sim.step.mid_stance_state``)."""
        th = np.empty(5)
        thd = np.empty(5)
        _mid_stance(self.settings, float(speed), th, thd)
        return th, thd

    def rows(self, inputs: np.ndarray, pushes: np.ndarray | None = None) -> np.ndarray:
        """Raw (N, N_OUT) rows of one step per row of ``inputs`` (N, 3: mid-stance speed, foot
        placement, push-off) from the 1-D map's mid-stance state, with the push of the same row of
        ``pushes`` (N, 3: impulse N s, + forward; height above the hip m; time after mid-stance
        s; None: no push). Under computed torque a push knocks the controlled joints off their
        references (``_push``) and the next mid-stance state is off the 1-D map's section: see
        :meth:`state_steps`."""
        x = _rows(inputs, 3, "inputs")
        return _batch(self.table, self.settings, x, self._pushes(pushes, len(x)))

    def failure_margins(self, inputs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each row's failure code and its :data:`MARGINS` (N, 4; NaN where the step ended first):
        how far the step kept from a flight or a short swing, which a pass/fail outcome does not
        say (``learn.viability.MarginClassifier``)."""
        out = self.rows(inputs)
        return out[:, _O_FAIL].astype(np.int64), out[:, _O_MARGIN:_O_MARGIN + len(MARGINS)].copy()

    def steps(self, inputs: np.ndarray, pushes: np.ndarray | None = None) -> PushedSteps:
        """:meth:`rows` as a ``PushedSteps``."""
        return PushedSteps.of(self.rows(inputs, pushes))

    def state_steps(self, states: np.ndarray, controls: np.ndarray,
                    pushes: np.ndarray | None = None) -> PushedSteps:
        """:meth:`state_rows` (full mid-stance states, N x 10) as a ``PushedSteps``."""
        return PushedSteps.of(self.state_rows(states, controls, pushes))

    def evaluate(self, inputs: np.ndarray) -> MapValues:
        """The step-to-step map (eq. 10) at each row of ``inputs`` (N, 3), in one compiled call."""
        r = self.steps(check_inputs(inputs))
        return MapValues(next_speed=r.next_speed, failure=r.failure, step_time=r.step_time,
                         step_length=r.step_length)

    def state_rows(self, states: np.ndarray, controls: np.ndarray,
                   pushes: np.ndarray | None = None) -> np.ndarray:
        """Raw (N, N_OUT) rows of one step per row of ``states`` (N, 10: the mid-stance angles and
        rates, any of them) with ``controls`` (N, 2: foot placement, push-off)."""
        x = _rows(states, 10, "mid-stance states")
        u = _rows(controls, 2, "controls")
        if len(u) != len(x):
            raise ValueError(f"controls: {len(u)} rows for {len(x)} states")
        return _batch_state(self.table, self.settings, x, u, self._pushes(pushes, len(x)))

    def step(self, th: np.ndarray, thd: np.ndarray, foot_placement: float, push_off: float, *,
             push: np.ndarray | None = None, dense: bool = False,
             samples_per_phase: int = 120) -> StepResult:
        """One step (eq. 9) from the full mid-stance state (th, thd); like ``simulate_step``, with
        the peak joint torques and (with ``work=True`` settings) the joints' work. ``dense`` adds
        the trajectory, sampled on the event-check grid."""
        th = np.asarray(th, dtype=float)
        thd = np.asarray(thd, dtype=float)
        for name, v in (("mid-stance angles", th), ("mid-stance rates", thd)):
            if v.shape != (5,) or not np.all(np.isfinite(v)):
                raise ValueError(f"{name} must be 5 finite numbers, got {v!r}")
        _check_finite("foot_placement", foot_placement)
        _check_finite("push_off", push_off)
        pu = NO_PUSH if push is None else self._pushes(push, 1)[0]
        if not dense:
            u = np.array([[foot_placement, push_off]])
            return _result(_batch_state(self.table, self.settings, np.concatenate([th, thd])[None],
                                        u, pu[None])[0])
        cap = int(math.ceil(self.settings[_S_TMAX] / self.settings[_S_DTC])) + 64
        out, traj, counts = _dense_step(self.table, self.settings, th.copy(), thd.copy(),
                                        float(foot_placement), float(push_off), pu, cap)
        tr = None
        if out[_O_FAIL] == _F_OK:
            tr = _trajectory(traj, counts, float(out[_O_LEN]), samples_per_phase)
        return _result(out, tr)


@dataclass(frozen=True)
class PushedSteps:
    """Outcome of :meth:`CompiledPlant.steps`: like ``MapValues`` plus whether each push landed
    (a push timed after the step's end is not applied) and the step's mechanical work (J, NaN
    where it failed): the four joint torques' net and positive work (continuous, plus the
    impulsive reset of ideal tracking) and the push-off impulse's ``I_C1 . v_C1+ / 2``."""

    next_speed: np.ndarray
    failure: np.ndarray
    step_time: np.ndarray
    step_length: np.ndarray
    pushed: np.ndarray
    joint_work: np.ndarray
    positive_work: np.ndarray
    push_off_work: np.ndarray
    next_state: np.ndarray  # (N, 10): the next mid-stance angles and rates (NaN where it failed)

    @classmethod
    def of(cls, out: np.ndarray) -> PushedSteps:
        failure = out[:, _O_FAIL].astype(np.int64)
        ok = (failure == 0)[:, None]
        return cls(next_speed=np.where(failure == 0, out[:, _O_THD + 1], np.nan),
                   failure=failure, step_time=out[:, _O_STEP_T].copy(),
                   step_length=out[:, _O_LEN].copy(), pushed=out[:, _O_PUSHED] != 0.0,
                   joint_work=out[:, _O_WORK].copy(), positive_work=out[:, _O_PWORK].copy(),
                   push_off_work=out[:, _O_POWORK].copy(),
                   next_state=np.where(ok, out[:, _O_TH:_O_THD + 5], np.nan))


def evaluate_points_fast(bp: Biped, st: StepSettings, inputs: np.ndarray, **kw: float) -> MapValues:
    """``sim.batch.evaluate_points`` by the fast simulator: one compiled call over all rows (N, 3)."""
    return CompiledPlant.of(bp, st, **kw).evaluate(inputs)


def fast_step_rows(bp: Biped, st: StepSettings, inputs: np.ndarray, **kw: float) -> np.ndarray:
    """Raw (N, N_OUT) output rows of the compiled batch (for diagnostics and benchmarks)."""
    return CompiledPlant.of(bp, st, **kw).rows(inputs)


__all__ = ["fast_step_from_speed", "evaluate_points_fast", "fast_step_rows", "model_table",
           "settings_vector", "CompiledPlant", "PushedSteps", "FAST_HMAX"]
