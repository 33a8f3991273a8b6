"""Decisions within the step: phase A stopped at sections and re-planned from there.

The paper's once-per-step control "is oblivious of the timing of the disturbances"; it proposes
"multiple step-to-step maps along the trajectory". A *section* is a phase time after mid-stance at
which phase A's integration stops (as it stops for a push, ``pushes._phase_with_push``), a policy
reads the state there and may replace the rest of phase A's reference (``tracking._replan_vector``:
from the actual position, rate and acceleration of th_c to the new target at rest). Phase A is then
a *plan history*: reference vectors ``phh[j]`` in force from phase time ``tsw[j]`` (``tsw[0] = 0``)
to ``tsw[j + 1]``; the integration is restarted at each switch, and the push of the step is applied
in the segment that holds its time (a push at a section's time comes just after the section).

Phase B may follow a plan history too (``phbh``, ``tbsw``: phase time after the foot-strike), for
decisions after the strike (:func:`_b_section_states`, the states there).

Kernels: :func:`_phase_plan` (a phase over a plan history, optionally stopped at ``t_stop``),
:func:`_section_state` (the state at a section under a plan history), :func:`_step_plan` (a whole
step under one), :func:`_dense_plan_step` (the same with dense samples), and the sampling drivers
:func:`_batch_section_states` and :func:`_batch_sections` (no Python per row). Without a re-plan the
plant does not come here: its outputs stay those of ``step._step_core`` bit for bit.
"""

from __future__ import annotations

import numpy as np

from ._jit import _jit
from .dynamics import _dense_row, _eval
from .events import _ACTIVE_A, _ACTIVE_B, _EV_NONE
from .phase import _run_phase
from .pushes import _push
from .step import _finish, _mid_stance, _phase_b_end, _phase_b_vector, _strike
from .tables import (
    _N_PH,
    _S_ATOL,
    _S_DA,
    _S_DTC,
    _S_HMAX,
    _S_IDEAL,
    _S_KD,
    _S_KP,
    _S_MATCH,
    _S_RTOL,
    _S_TA,
    _S_TMAX,
    _S_WORK,
    _X_IMP,
    _X_TIME,
    N_OUT,
)
from .tracking import _phase_vector, _replan_vector

#: a section state (``_section_state``): th (5), thd (5), thdd (5), then 1.0 if the section was
#: reached (0.0: phase A ended first)
N_SEC = 16


@_jit
def _initial_vector(cfg, th, thd, alpha, ph):
    """Phase A's reference from the mid-stance state to ``[torso, alpha, knees]`` (as ``_step_core``)."""
    tgt = np.empty(4)
    for k in range(4):
        tgt[k] = cfg[_S_TA + k]
    tgt[1] = alpha
    _phase_vector(th, tgt, cfg[_S_DA], thd, cfg[_S_KP], cfg[_S_KD], ph, cfg[_S_MATCH] != 0.0)


@_jit
def _phase_plan(tab, cfg, phh, tsw, m, y0, t_stop, push, work, rec, nrec, fmin, y, active):
    """A phase (events ``active``: phase A's or B's) under the plan history ``phh[:m]``, ``tsw[:m]``,
    to its first event, or stopped at ``t_stop`` (>= 0). The push (its time in phase time) acts in
    the segment that holds its time (it writes its tracking error into that segment's vector under
    computed torque). Returns (event, time, pushed, index of
    the segment in force at the end); (``_EV_NONE``, ``t_stop``) when the stop was reached."""
    rtol = cfg[_S_RTOL]
    atol = cfg[_S_ATOL]
    hmax = cfg[_S_HMAX]
    dtc = cfg[_S_DTC]
    tmax = cfg[_S_TMAX]
    ideal = cfg[_S_IDEAL] != 0.0
    t_push = push[_X_TIME]
    has_push = push[_X_IMP] != 0.0 and t_push >= 0.0
    pushed = False
    yin = np.empty(2)
    yin[0] = y0[0]
    yin[1] = y0[1]
    ev = _EV_NONE
    t = 0.0
    for j in range(m):
        ph = phh[j]
        t0 = tsw[j]
        last = j + 1 == m
        t_end = tsw[j + 1] if not last else (t_stop if t_stop >= 0.0 else tmax)
        if t_stop >= 0.0 and t_end > t_stop:
            t_end = t_stop
        if has_push and not pushed and t0 <= t_push < t_end and t_push < tmax:
            if t_push > t0:
                ev, t = _run_phase(tab, ph, yin, active, t_push, rtol, atol, hmax, dtc, y, t0,
                                   work, rec, nrec, fmin)
                if ev != _EV_NONE or t < t_push:
                    return ev, t, pushed, j
            else:
                y[0] = yin[0]
                y[1] = yin[1]
            _push(tab, ph, t_push, y, push[_X_IMP], push[1], ideal)
            pushed = True
            yin[0] = y[0]
            yin[1] = y[1]
            t0 = t_push
        ev, t = _run_phase(tab, ph, yin, active, t_end, rtol, atol, hmax, dtc, y, t0, work, rec,
                           nrec, fmin)
        if ev != _EV_NONE or t < t_end or (last and t_stop < 0.0):
            return ev, t, pushed, j
        if t_stop >= 0.0 and t_end >= t_stop:
            return _EV_NONE, t, pushed, j
        yin[0] = y[0]
        yin[1] = y[1]
    return ev, t, pushed, m - 1


@_jit
def _phase_a_alone(tab, cfg, th, thd, phh, tsw, m, t_stop, push):
    """Phase A from mid-stance (th, thd) under a copy of the plan history (a push's error is written
    into the copy), no records, to its event or ``t_stop`` (>= 0): (event, time, pushed, segment,
    the copy, state y)."""
    ph2 = phh[:m].copy()
    y0 = np.empty(2)
    y0[0] = th[1]
    y0[1] = thd[1]
    y = np.empty(2)
    ev, t, pushed, j = _phase_plan(tab, cfg, ph2, tsw, m, y0, t_stop, push, np.zeros(0), np.empty((0, 3)),
                                   np.zeros(1, dtype=np.int64), np.full(1, np.inf), y, _ACTIVE_A)
    return ev, t, pushed, j, ph2, y


@_jit
def _state_row(tab, ph, t, y, sec):
    """``sec`` (N_SEC,): the state at phase time ``t`` under the reference ``ph`` with the stance
    thigh at ``y``, flagged reached."""
    q = np.zeros(5)
    qd = np.zeros(5)
    qdd = np.zeros(5)
    sa = np.empty(5)
    ca = np.empty(5)
    ad = np.empty(5)
    _eval(tab, ph, t, y[0], y[1], q, qd, qdd, sa, ca, ad)
    for i in range(5):
        sec[i] = q[i]
        sec[5 + i] = qd[i]
        sec[10 + i] = qdd[i]
    sec[N_SEC - 1] = 1.0


@_jit
def _section_state(tab, cfg, th, thd, phh, tsw, m, t_sec, push, sec):
    """The state at phase time ``t_sec`` of the step from mid-stance (th, thd) under the plan history
    (a copy: a push's error is written into the copy): ``sec`` (N_SEC,) as :data:`N_SEC`."""
    ev, t, pushed, j, ph2, y = _phase_a_alone(tab, cfg, th, thd, phh, tsw, m, t_sec, push)
    for i in range(N_SEC):
        sec[i] = np.nan
    sec[N_SEC - 1] = 0.0
    if ev != _EV_NONE or t < t_sec:
        return
    _state_row(tab, ph2[j], t_sec, y, sec)


@_jit
def _replan_at(cfg, sec, t_sec, alpha, min_remaining, ph):
    """The re-planned reference at a section (state ``sec``) to ``[torso, alpha, knees]``, ending at
    phase A's reference end or ``min_remaining`` after the section, whichever is later."""
    tgt = np.empty(4)
    for k in range(4):
        tgt[k] = cfg[_S_TA + k]
    tgt[1] = alpha
    duration = max(cfg[_S_DA] - t_sec, min_remaining)
    _replan_vector(t_sec, sec[0:5], sec[5:10], sec[10:15], tgt, duration, cfg[_S_KP], cfg[_S_KD], ph)


@_jit
def _phase_b_push(push, pushed, ta):
    """The step's push in phase B's time (a copy; time -1: none left, it came in phase A)."""
    pb = push.copy()
    pb[_X_TIME] = -1.0 if pushed else push[_X_TIME] - ta
    return pb


@_jit
def _step_plan(tab, cfg, th, thd, phh, tsw, m, push_frac, push, out, rec, nrec, phs, phbh, tbsw, mb):
    """One step (eq. 9) from (th, thd) whose phase A follows the plan history ``phh[:m]``, ``tsw``
    (written back: a push's error under computed torque) and whose phase B follows ``phbh[:mb]``,
    ``tbsw`` (phase time after the foot-strike; ``phbh[0]`` is written here, the strike's own
    reference; ``mb = 0``: phase B as in ``_step_core``); fills ``out`` like ``_step_core``.
    Returns the indices of the segments in force at the ends of phases A and B."""
    for i in range(N_OUT):
        out[i] = np.nan
    y0 = np.empty(2)
    y0[0] = th[1]
    y0[1] = thd[1]
    y = np.empty(2)
    work = np.zeros(6 if cfg[_S_WORK] != 0.0 else 0)
    fmin = np.full(1, np.inf)
    ev, ta, pushed, j = _phase_plan(tab, cfg, phh, tsw, m, y0, -1.0, push, work, rec[0], nrec[0:1],
                                    fmin, y, _ACTIVE_A)
    if mb == 0:
        _finish(tab, cfg, phh[j], ev, ta, pushed, y, push_frac, push, out, rec, nrec, phs, work, fmin)
        return j, 0
    thb = np.empty(5)
    thdb = np.empty(5)
    if not _strike(tab, cfg, phh[j], ev, ta, pushed, y, push_frac, out, phs, work, fmin, thb, thdb):
        return j, 0
    _phase_b_vector(cfg, thb, thdb, phh[j], out, phbh[0])
    y0[0] = thb[1]
    y0[1] = thdb[1]
    fmin[0] = np.inf
    ev, tb, pushed_b, jb = _phase_plan(tab, cfg, phbh, tbsw, mb, y0, -1.0, _phase_b_push(push, pushed, ta),
                                       work, rec[1], nrec[1:2], fmin, y, _ACTIVE_B)
    for i in range(_N_PH):
        phs[1, i] = phbh[jb, i]
    _phase_b_end(ev, tb, ta, pushed_b, False, phbh[jb], y, out, work, fmin)
    return j, jb


@_jit
def _b_section_states(tab, cfg, th, thd, phh, tsw, m, push_frac, push, times, phb0, secs):
    """The states at phase-B times ``times`` (after the foot-strike, increasing) of the step from
    mid-stance (th, thd) under phase A's plan history (a copy) and phase B's own reference (written
    to ``phb0``), in one integration: ``secs`` (K, N_SEC) as :data:`N_SEC`, a row's flag 0 where
    the step failed or phase B ended before its time."""
    for k in range(secs.shape[0]):
        for i in range(N_SEC):
            secs[k, i] = np.nan
        secs[k, N_SEC - 1] = 0.0
    ev, ta, pushed, j, ph2, y = _phase_a_alone(tab, cfg, th, thd, phh, tsw, m, -1.0, push)
    work = np.zeros(0)
    fmin = np.full(1, np.inf)
    thb = np.empty(5)
    thdb = np.empty(5)
    out = np.empty(N_OUT)
    if not _strike(tab, cfg, ph2[j], ev, ta, pushed, y, push_frac, out, np.empty((2, _N_PH)), work, fmin,
                   thb, thdb):
        return
    _phase_b_vector(cfg, thb, thdb, ph2[j], out, phb0)
    pb = phb0.reshape((1, _N_PH)).copy()  # a push's error under computed torque is written here
    pushb = _phase_b_push(push, pushed, ta)
    y0 = np.empty(2)
    y0[0] = thb[1]
    y0[1] = thdb[1]
    t0 = np.zeros(1)
    rec = np.empty((0, 3))
    nrec = np.zeros(1, dtype=np.int64)
    for k in range(len(times)):
        if times[k] <= t0[0]:
            continue
        ev, t, pushed_b, jb = _phase_plan(tab, cfg, pb, t0, 1, y0, times[k], pushb, work, rec, nrec,
                                          fmin, y, _ACTIVE_B)
        if ev != _EV_NONE or t < times[k]:
            return
        _state_row(tab, pb[0], times[k], y, secs[k])
        y0[0] = y[0]
        y0[1] = y[1]
        t0[0] = times[k]


@_jit
def _dense_plan_step(tab, cfg, th, thd, phh, tsw, m, push_frac, push, phbh, tbsw, mb, rows):
    """:func:`_step_plan` recording up to ``rows`` dense samples (t, th1, th1d) of each phase, as
    ``batch._dense_step``: returns (out, the samples, their counts, the phases' references, the
    indices of the segments in force at the ends of phases A and B); :func:`_plan_rows` makes full
    samples of them."""
    out = np.empty(N_OUT)
    rec = np.empty((2, rows, 3))
    nrec = np.zeros(2, dtype=np.int64)
    phs = np.full((2, _N_PH), np.nan)
    jend, jbend = _step_plan(tab, cfg, th, thd, phh, tsw, m, push_frac, push, out, rec, nrec, phs,
                             phbh, tbsw, mb)
    return out, rec, nrec, phs, jend, jbend


@_jit
def _plan_rows(tab, phh, tsw, jend, phbh, tbsw, jbend, mb, phs, rec, idx, nidx):
    """The dense samples ``rec[k, idx[k, :nidx[k]]]`` (increasing) of :func:`_dense_plan_step` as
    (2, P, 15) rows of (t, th 5, thd 5, tau 4), each reconstructed with the reference in force at
    its time in its phase."""
    traj = np.full((2, idx.shape[1], 15), np.nan)
    q = np.zeros(5)
    qd = np.zeros(5)
    qdd = np.zeros(5)
    sa = np.empty(5)
    ca = np.empty(5)
    ad = np.empty(5)
    tau = np.empty(4)
    for k in range(2):
        j = 0
        for r in range(nidx[k]):
            i = idx[k, r]
            t = rec[k, i, 0]
            if k == 0:
                while j < jend and tsw[j + 1] <= t:
                    j += 1
                ph = phh[j]
            elif mb > 0:
                while j < jbend and tbsw[j + 1] <= t:
                    j += 1
                ph = phbh[j]
            else:
                ph = phs[1]
            _dense_row(tab, ph, t, rec[k, i, 1], rec[k, i, 2], traj[k, r], q, qd, qdd, sa, ca, ad, tau)
    return traj


@_jit
def _batch_section_states(tab, cfg, x, pushes, t_sec):
    """The section state at phase time ``t_sec`` for each row of ``x`` (N, 2: mid-stance speed, foot
    placement) from the 1-D map's mid-stance state, with the push of the same row (N, 3; (0, 3):
    none): (N, N_SEC)."""
    n = x.shape[0]
    sec = np.empty((n, N_SEC))
    th = np.empty(5)
    thd = np.empty(5)
    phh = np.empty((1, _N_PH))
    tsw = np.zeros(1)
    none = np.zeros(3)
    for i in range(n):
        _mid_stance(cfg, x[i, 0], th, thd)
        _initial_vector(cfg, th, thd, x[i, 1], phh[0])
        _section_state(tab, cfg, th, thd, phh, tsw, 1, t_sec, pushes[i] if pushes.shape[0] > 0 else none,
                       sec[i])
    return sec


@_jit
def _batch_sections(tab, cfg, x, pushes, t_sec, min_remaining):
    """Steps re-planned at phase time ``t_sec``: each row of ``x`` (N, 4: mid-stance speed, the
    mid-stance plan's foot placement, the section's new foot placement and push-off) from the 1-D
    map's mid-stance state with the push of the same row (N, 3). Returns (out (N, N_OUT), section
    state (N, N_SEC)); a row whose phase A ends before the section has the state's flag 0 and the
    outcome of the step under the mid-stance plan with the new push-off."""
    n = x.shape[0]
    out = np.empty((n, N_OUT))
    sec = np.empty((n, N_SEC))
    th = np.empty(5)
    thd = np.empty(5)
    phh = np.empty((2, _N_PH))
    tsw = np.zeros(2)
    rec = np.empty((2, 0, 3))
    nrec = np.zeros(2, dtype=np.int64)
    phs = np.empty((2, _N_PH))
    phb = np.empty((1, _N_PH))
    tbsw = np.zeros(1)
    none = np.zeros(3)
    for i in range(n):
        pu = pushes[i] if pushes.shape[0] > 0 else none
        _mid_stance(cfg, x[i, 0], th, thd)
        _initial_vector(cfg, th, thd, x[i, 1], phh[0])
        _section_state(tab, cfg, th, thd, phh, tsw, 1, t_sec, pu, sec[i])
        m = 1
        if sec[i, N_SEC - 1] != 0.0:
            _replan_at(cfg, sec[i], t_sec, x[i, 2], min_remaining, phh[1])
            tsw[1] = t_sec
            m = 2
        _initial_vector(cfg, th, thd, x[i, 1], phh[0])  # a push's error written into it: afresh
        _step_plan(tab, cfg, th, thd, phh, tsw, m, x[i, 3], pu, out[i], rec, nrec, phs, phb, tbsw, 0)
    return out, sec
