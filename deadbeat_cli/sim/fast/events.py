"""Events (paper 2.3, 4.2): the guards of ``sim.step`` as compiled event functions, the rule that
fires them, and the root of a fired one.

At a foothold height ``dh != 0`` the swing-foot height guard gives way to the two treads' guards
(``sim.step.TERRAIN_EVENTS``; their levels and riser are in the phase vector).

Events are checked by sign change, with scipy's direction rule, at the integrator's step ends *and*
at interior points no more than ``dt_check`` apart, evaluated on the quintic Hermite interpolant of
``(th1, th1d, th1dd)``; a root is bracketed on the interpolant (Illinois) and then polished by
Newton iterations on exact integrator steps from the step start, so the event state has the
integrator's accuracy. Which guards are active in each phase, which failure each one means and
which is the phase's goal come from ``sim.step.PHASE_EVENTS``.
"""

from __future__ import annotations

import math

import numpy as np

from ..step import EVENT_FAILURE, GUARD_DIRECTIONS, PHASE_EVENTS, START_GUARDS, TERRAIN_EVENTS, Failure
from ._jit import _jit, _jit_inline
from .dynamics import _eval, _trig, forward_dynamics
from .integrator import _hermite, _rk_step
from .tables import _F_TIMEOUT, _P_HIGH, _P_LOW, _P_RISER, _R_HIP, _R_MC, _R_SCAL, _R_SW, _T_MU

# ---- events: the guards of sim.step, in the order _events fills them -------------------------
_GUARDS = ("swing_foot_height", "stance_rate", "hip_height", "ground_force", "stance_thigh_angle",
           "tread_behind", "tread_ahead", "friction_cone")
_EV_SWING, _EV_RATE, _EV_HIP, _EV_FORCE, _EV_MID, _EV_BEHIND, _EV_AHEAD, _EV_CONE = range(8)
_N_EV = len(_GUARDS)
_EV_DIR = np.array([GUARD_DIRECTIONS[g] for g in _GUARDS], dtype=float)
_EV_NONE = -1  # time-out (or the integrator gave up)
_EV_STOP = -2  # step size underflow


def _phase_tables(phase: str, table: dict = PHASE_EVENTS) -> tuple[np.ndarray, np.ndarray, int]:
    """sim.step.PHASE_EVENTS[phase] (or ``TERRAIN_EVENTS``) as (active guards, failure code per
    guard, goal guard)."""
    events = table[phase]
    active = np.array([int(g in events.values()) for g in _GUARDS], dtype=np.int64)
    codes = np.full(len(_GUARDS), int(Failure.TIMEOUT), dtype=np.int64)
    for name, g in events.items():
        codes[_GUARDS.index(g)] = int(EVENT_FAILURE.get(name, Failure.OK))
    return active, codes, _GUARDS.index(next(iter(events.values())))


_ACTIVE_A, _FAIL_A, _GOAL_A = _phase_tables("A")
_ACTIVE_B, _FAIL_B, _GOAL_B = _phase_tables("B")
_ACTIVE_AT, _FAIL_AT, _GOAL_AT = _phase_tables("A", TERRAIN_EVENTS)
_ACTIVE_BT, _FAIL_BT, _GOAL_BT = _phase_tables("B", TERRAIN_EVENTS)
#: the failure conditions checked at each phase start, in sim.step.START_GUARDS' order
_START = np.array([_GUARDS.index(PHASE_EVENTS["A"][n]) for n in START_GUARDS], dtype=np.int64)


@_jit_inline
def _abs_acc(thdd, k):
    """The acceleration of the absolute angle ``a_k`` (``a = A th``, ``dynamics._trig``)."""
    if k == 0:
        return thdd[0]
    if k == 1:
        return thdd[0] + thdd[1]
    if k == 2:
        return thdd[0] + thdd[2]
    if k == 3:
        return (thdd[0] + thdd[1]) + thdd[3]
    return (thdd[0] + thdd[2]) + thdd[4]


@_jit_inline
def _ground_fx(tab, thdd, sa, ca, ad):
    """The ground's tangential force on the pinned stance foot (eq. 1, row 1), N."""
    fx = 0.0
    for k in range(5):
        add = _abs_acc(thdd, k)
        fx += tab[_R_MC, k] * (ca[k] * add - sa[k] * ad[k] * ad[k])
    return fx


@_jit_inline
def _events(tab, th, thd, thdd, sa, ca, ad, gv):
    """Event functions [y_C2 (2.3), th1dot, hip height, ground force y (eq. 1), th0 + th1] and the
    friction cone's ``mu F_y - |F_x|`` (1 without a cone: ``tab[_R_SCAL, _T_MU] <= 0``)."""
    ysw = 0.0
    yhip = 0.0
    fy = tab[_R_SCAL, 0] * tab[_R_SCAL, 1]
    for k in range(5):
        ysw -= tab[_R_SW, k] * ca[k]
        yhip -= tab[_R_HIP, k] * ca[k]
        add = _abs_acc(thdd, k)
        fy += tab[_R_MC, k] * (sa[k] * add + ca[k] * ad[k] * ad[k])
    mu = tab[_R_SCAL, _T_MU]
    gv[_EV_CONE] = mu * fy - abs(_ground_fx(tab, thdd, sa, ca, ad)) if mu > 0.0 else 1.0
    gv[_EV_SWING] = ysw
    gv[_EV_RATE] = thd[1]
    gv[_EV_HIP] = yhip
    gv[_EV_FORCE] = fy
    gv[_EV_MID] = th[0] + th[1]


@_jit_inline
def _treads(tab, ph, sa, ca, gv):
    """The treads' event functions (``sim.step.TERRAIN_EVENTS``) from the phase vector's ground:
    ``max(y_C2 - low, x_C2 - riser)`` behind the riser, ``max(y_C2 - high, riser - x_C2)`` ahead."""
    ysw = 0.0
    xsw = 0.0
    for k in range(5):
        ysw -= tab[_R_SW, k] * ca[k]
        xsw += tab[_R_SW, k] * sa[k]
    gv[_EV_BEHIND] = max(ysw - ph[_P_LOW], xsw - ph[_P_RISER])
    gv[_EV_AHEAD] = max(ysw - ph[_P_HIGH], ph[_P_RISER] - xsw)


@_jit
def _state_events(tab, ph, t, p, v, th, thd, thdd, sa, ca, ad, gv):
    """The full state at phase time t from (th1, th1d) = (p, v) (``dynamics._eval``) and every event
    function there into ``gv``; returns th1dd. A call, for the evaluations once a phase or an event
    (the phase loop's event checks inline the same functions)."""
    f = _eval(tab, ph, t, p, v, th, thd, thdd, sa, ca, ad)
    _events(tab, th, thd, thdd, sa, ca, ad, gv)
    _treads(tab, ph, sa, ca, gv)
    return f


@_jit
def _events_at(tab, ph, th, thd, thdd, sa, ca, ad, gv):
    """:func:`_events` and :func:`_treads` as a call."""
    _events(tab, th, thd, thdd, sa, ca, ad, gv)
    _treads(tab, ph, sa, ca, gv)


@_jit
def events_with(tab, ph, th, thd, thdd, gv):
    """Every event function at the full state ``(th, thd)`` under the accelerations ``thdd`` into
    ``gv`` (the ground force from those accelerations), for a plant that integrates all of eq. 2."""
    sa = np.empty(5)
    ca = np.empty(5)
    ad = np.empty(5)
    _trig(tab, th, thd, sa, ca, ad)
    _events_at(tab, ph, th, thd, thdd, sa, ca, ad, gv)


@_jit
def _events_under(tab, ph, th, thd, tau, thdd, gv):
    """A plant that integrates all of eq. 2 (``hwloop``, the HZD loops): the accelerations under
    the joint torques ``tau`` (``dynamics.forward_dynamics``) into ``thdd`` and every event function
    at the state into ``gv`` (:func:`events_with`)."""
    forward_dynamics(tab, th, thd, tau, thdd)
    events_with(tab, ph, th, thd, thdd, gv)


@_jit
def _g_interp(tab, ph, t0, h, y0, f0, y1, f1, t, e, th, thd, thdd, sa, ca, ad, gv):
    p, v = _hermite(t0, h, y0, f0, y1, f1, t)
    _state_events(tab, ph, t, p, v, th, thd, thdd, sa, ca, ad, gv)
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
        _state_events(tab, ph, tr, ys[0], ys[1], th, thd, thdd, sa, ca, ad, gv)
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
