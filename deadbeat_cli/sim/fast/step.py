"""One step of the Poincare map (eq. 9), compiled: phase A, foot-strike, phase B.

A foothold height ``dh != 0`` puts the two treads of ``sim.step.TERRAIN_EVENTS`` under the swing foot
(the phase vectors' ``_P_RISER``, ``_P_LOW``, ``_P_HIGH``; phase A's carries ``dh`` to :func:`_finish`).

The 1-D map's mid-stance state, then each check in the order of
:func:`deadbeat_cli.sim.step.simulate_step`, filling one output row (``tables``) with the next
state, the times, the impulses, the work and the failure margins (:data:`tables.MARGINS`).
"""

from __future__ import annotations

import numpy as np

from ._jit import _jit, _jit_inline
from .dynamics import _full_dynamics, _trig
from .events import (
    _ACTIVE_A,
    _ACTIVE_AT,
    _ACTIVE_B,
    _ACTIVE_BT,
    _FAIL_A,
    _FAIL_AT,
    _FAIL_B,
    _FAIL_BT,
    _GOAL_A,
    _GOAL_AT,
    _GOAL_B,
    _GOAL_BT,
    _event_failure,
)
from .impact import _foot_strike, sliding_strike
from .pushes import _phase_with_push
from .tables import (
    _F_FLIGHT,
    _F_OK,
    _F_SHORT,
    _F_SLIP,
    _F_STUB,
    _N_PH,
    _O_B_T,
    _O_FAIL,
    _O_FAIL_T,
    _O_IMP,
    _O_LEN,
    _O_MARGIN,
    _O_PEAK,
    _O_POWORK,
    _O_PUSH,
    _O_PUSHED,
    _O_PWORK,
    _O_STEP_T,
    _O_SWING_T,
    _O_TH,
    _O_THD,
    _O_WORK,
    _P_HIGH,
    _P_LOW,
    _P_RISER,
    _R_SCAL,
    _R_SW,
    _S_ATOL,
    _S_DA,
    _S_DB,
    _S_DTC,
    _S_HMAX,
    _S_IDEAL,
    _S_ISCALE,
    _S_KD,
    _S_KP,
    _S_MATCH,
    _S_MINSW,
    _S_RISER,
    _S_RTOL,
    _S_TA,
    _S_TB,
    _S_TMAX,
    _S_WORK,
    _SWAP,
    _T_MU,
    _T_SLIP,
    _X_TIME,
    N_OUT,
)
from .tracking import _controlled_at, _phase_vector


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


@_jit_inline
def _step_core(tab, cfg, th, thd, alpha, push_frac, push, out, rec, nrec, phs, dh):
    """One step of the Poincare map (eq. 9) from the mid-stance state (th, thd) (5 + 5) onto a
    foothold ``dh`` (m) above the stance foot; fills ``out`` (N_OUT,).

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
    if dh != 0.0:  # the stance foot's tread up to the riser, the foothold's beyond
        ph[_P_RISER] = cfg[_S_RISER]
        ph[_P_HIGH] = dh
    y = np.empty(2)
    y0 = np.empty(2)
    y0[0] = th[1]
    y0[1] = thd[1]
    # the joints' net and positive work (J), continuous and impulsive; empty: not wanted
    # and the peak |torque| of each joint (N m)
    work = np.zeros(6 if cfg[_S_WORK] != 0.0 else 0)
    fmin = np.full(1, np.inf)
    active = _ACTIVE_AT if dh != 0.0 else _ACTIVE_A
    ev, ta, pushed = _phase_with_push(tab, ph, y0, active, tmax, rtol, atol, hmax, dtc, y, push,
                                      push[_X_TIME], work, rec[0], nrec[0:1], cfg[_S_IDEAL] != 0.0,
                                      fmin)
    _finish(tab, cfg, ph, ev, ta, pushed, y, push_frac, push, out, rec, nrec, phs, work, fmin)


@_jit_inline
def _finish(tab, cfg, ph, ev, ta, pushed, y, push_frac, push, out, rec, nrec, phs, work, fmin):
    """The step after phase A: its outcome (event ``ev`` at ``ta``, state ``y``, under the phase-A
    reference ``ph`` in force then), foot-strike with push-off (eq. 3), the leg swap and phase B;
    fills ``out`` as :func:`_step_core` describes."""
    thb = np.empty(5)
    thdb = np.empty(5)
    if not _strike(tab, cfg, ph, ev, ta, pushed, y, push_frac, out, phs, work, fmin, thb, thdb):
        return
    phb = np.empty(_N_PH)
    _phase_b_vector(cfg, thb, thdb, ph, out, phb)
    y0 = np.empty(2)
    y0[0] = thb[1]
    y0[1] = thdb[1]
    t_push_b = -1.0 if pushed else push[_X_TIME] - ta
    fmin[0] = np.inf
    terrain = ph[_P_HIGH] - ph[_P_LOW] != 0.0
    active = _ACTIVE_BT if terrain else _ACTIVE_B
    ev, tb, pushed_b = _phase_with_push(tab, phb, y0, active, cfg[_S_TMAX], cfg[_S_RTOL], cfg[_S_ATOL],
                                        cfg[_S_HMAX], cfg[_S_DTC], y, push, t_push_b, work, rec[1],
                                        nrec[1:2], cfg[_S_IDEAL] != 0.0, fmin)
    for i in range(_N_PH):
        phs[1, i] = phb[i]
    _phase_b_end(ev, tb, ta, pushed_b, terrain, phb, y, out, work, fmin)


@_jit
def _state_at(ph, t, y, th, thd):
    """The full state ``th, thd`` at phase time ``t`` from ``y = (th1, th1d)`` under the reference
    ``ph`` (the controlled coordinates in closed form, ``tracking``)."""
    thdd = np.zeros(5)
    for i in range(5):
        th[i] = 0.0
        thd[i] = 0.0
    _controlled_at(t, ph, th, thd, thdd)
    th[1] = y[0]
    thd[1] = y[1]


@_jit
def _strike(tab, cfg, ph, ev, ta, pushed, y, push_frac, out, phs, work, fmin, thb, thdb):
    """Phase A's outcome and the foot-strike: the checks at phase A's end in ``simulate_step``'s
    order, then the impact with push-off (eq. 3), the leg swap and (ideal tracking) the impulsive
    reset of th_c; the post-strike state into ``thb``, ``thdb``. Writes the strike's fields of
    ``out`` (swing time, step length, impulses); False where the step failed there."""
    tha = np.empty(5)
    thda = np.empty(5)
    _state_at(ph, ta, y, tha, thda)
    return _strike_at(tab, cfg, ph, ev, ta, pushed, tha, thda, 0.0, push_frac, out, phs, work, fmin, thb,
                      thdb, np.empty(1))


@_jit
def _strike_at(tab, cfg, ph, ev, ta, pushed, tha, thda, xd, push_frac, out, phs, work, fmin, thb, thdb,
               slide):
    """:func:`_strike` at phase A's end state ``(tha, thda)`` (the full state, which a plant that
    integrates all of eq. 2 has: ``hwloop``). Where the stance foot may slide (``tables._T_SLIP``
    > 0: ``hwloop``) ``xd`` is its slide rate at the strike and the landing foot may slide through
    the impact (``impact.sliding_strike``), its slide rate after into ``slide[0]``; otherwise a
    landing impulse off the cone is ``slip``."""
    for i in range(_N_PH):
        phs[0, i] = ph[i]
    out[_O_MARGIN] = fmin[0]
    out[_O_PUSHED] = 1.0 if pushed else 0.0
    dh = ph[_P_HIGH] - ph[_P_LOW]
    riser = ph[_P_RISER]
    terrain = dh != 0.0
    if ev != (_GOAL_AT if terrain else _GOAL_A):
        out[_O_FAIL] = _event_failure(ev, _FAIL_AT if terrain else _FAIL_A)
        out[_O_FAIL_T] = ta
        return False
    sa = np.empty(5)
    ca = np.empty(5)
    ad = np.empty(5)
    _trig(tab, tha, thda, sa, ca, ad)
    foot_x = 0.0
    foot_y = 0.0
    for k in range(5):
        foot_x += tab[_R_SW, k] * sa[k]
        foot_y -= tab[_R_SW, k] * ca[k]
    out[_O_MARGIN + 1] = ta - cfg[_S_MINSW]
    if terrain and foot_y - dh < riser - foot_x:  # into the riser's face, not onto the tread
        out[_O_FAIL] = _F_STUB
        out[_O_FAIL_T] = ta
        return False
    if foot_x <= 0.0:
        out[_O_FAIL] = _F_STUB
        out[_O_FAIL_T] = ta
        return False
    if ta < cfg[_S_MINSW]:
        out[_O_FAIL] = _F_SHORT
        out[_O_FAIL_T] = ta
        out[_O_SWING_T] = ta
        return False
    # ---- foot-strike with push-off (eq. 3), then the leg swap
    qd_plus = np.empty(7)
    imp2 = np.empty(2)
    imp1 = np.empty(2)
    mu = tab[_R_SCAL, _T_MU]
    slide[0] = 0.0
    if tab[_R_SCAL, _T_SLIP] > 0.0:
        slide[0] = sliding_strike(tab, tha, thda, xd, push_frac * cfg[_S_ISCALE], mu, qd_plus, imp2, imp1)
    else:
        _foot_strike(tab, tha, thda, push_frac * cfg[_S_ISCALE], qd_plus, imp2, imp1)
    out[_O_MARGIN + 2] = imp2[1]
    if imp2[1] <= 0.0:
        out[_O_FAIL] = _F_FLIGHT
        out[_O_FAIL_T] = ta
        out[_O_SWING_T] = ta
        return False
    if tab[_R_SCAL, _T_SLIP] == 0.0 and mu > 0.0 and abs(imp2[0]) > mu * imp2[1]:
        # the landing foot slides (its impulse off the cone), where the foot may not
        out[_O_FAIL] = _F_SLIP
        out[_O_FAIL_T] = ta
        out[_O_SWING_T] = ta
        return False
    for i in range(5):
        thb[i] = tha[_SWAP[i]]
        thdb[i] = qd_plus[2 + _SWAP[i]]
    # the push-off's work: I_C1 . (v1- + v1+) / 2 with the trailing foot at rest before
    out[_O_POWORK] = 0.5 * (imp1[0] * (xd + qd_plus[0]) + imp1[1] * qd_plus[1])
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
    out[_O_SWING_T] = ta
    out[_O_LEN] = foot_x
    out[_O_IMP] = imp2[0]
    out[_O_IMP + 1] = imp2[1]
    out[_O_PUSH] = imp1[0]
    out[_O_PUSH + 1] = imp1[1]
    return True


@_jit
def _phase_b_vector(cfg, thb, thdb, pha, out, ph):
    """Phase B's reference from the post-strike state to the phase-B target (``ph``); on uneven
    ground the tread left behind and the riser, from phase A's vector ``pha`` and the step length."""
    tgtb = np.empty(4)
    for k in range(4):
        tgtb[k] = cfg[_S_TB + k]
    _phase_vector(thb, tgtb, cfg[_S_DB], thdb, cfg[_S_KP], cfg[_S_KD], ph, cfg[_S_MATCH] != 0.0)
    dh = pha[_P_HIGH] - pha[_P_LOW]
    if dh != 0.0:  # the tread left behind (-dh) up to the riser, the new stance foot's (0) beyond
        ph[_P_RISER] = pha[_P_RISER] - out[_O_LEN]
        ph[_P_LOW] = -dh


@_jit
def _phase_b_end(ev, tb, ta, pushed_b, terrain, ph, y, out, work, fmin):
    """Phase B's outcome (event ``ev`` at phase time ``tb``, state ``y``, under the reference ``ph``
    in force then): the failure, or the next mid-stance state, the times, the work."""
    thm = np.empty(5)
    thdm = np.empty(5)
    _state_at(ph, tb, y, thm, thdm)
    _phase_b_end_at(ev, tb, ta, pushed_b, terrain, thm, thdm, out, work, fmin)


@_jit
def _phase_b_end_at(ev, tb, ta, pushed_b, terrain, thm, thdm, out, work, fmin):
    """:func:`_phase_b_end` at phase B's end state ``(thm, thdm)`` (the full state)."""
    out[_O_MARGIN + 3] = fmin[0]
    if pushed_b:
        out[_O_PUSHED] = 1.0
    if ev != (_GOAL_BT if terrain else _GOAL_B):
        out[_O_FAIL] = _event_failure(ev, _FAIL_BT if terrain else _FAIL_B)
        out[_O_FAIL_T] = ta + tb
        return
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
