"""One stance phase: integrate eq. 8 from a phase time until the first active event or the
time-out, with the event checks of ``events`` on the way, and the phase's work, peak torques,
least ground force and dense samples recorded at the check points.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import _jit
from .dynamics import _eval, _power_at
from .events import (
    _EV_DIR,
    _EV_FORCE,
    _EV_NONE,
    _EV_STOP,
    _N_EV,
    _START,
    _events_at,
    _polish,
    _root_interp,
    _state_events,
    _triggered,
)
from .integrator import _ERR_EXP, _MAX_FACTOR, _MIN_FACTOR, _NS, _SAFETY, _err_norm, _hermite, _rk_step
from .tables import _P_T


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
    gold = np.empty(_N_EV)
    gnew = np.empty(_N_EV)
    gv = np.empty(_N_EV)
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
    f[1] = _state_events(tab, ph, t, y[0], y[1], th, thd, thdd, sa, ca, ad, gold)
    if dowork:
        p_net, p_pos = _power_at(tab, th, thd, thdd, sa, ca, ad, work)
    _record(rec, nrec, t, y[0], y[1])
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
                q_net, q_pos = _power_at(tab, th, thd, thdd, sa, ca, ad, work)
            _events_at(tab, ph, th, thd, thdd, sa, ca, ad, gnew)
            best = np.int64(-1)  # not the literal -1: _polish would be compiled for it too
            tbest = 0.0
            for e in range(_N_EV):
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
                    q_net, q_pos = _power_at(tab, th, thd, thdd, sa, ca, ad, work)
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
            for e in range(_N_EV):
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
