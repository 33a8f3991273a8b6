"""The rigid plant sensed and driven as a robot is (``hardware:`` on ``simulation.simulator: fast``,
issue 31): all of eq. 2 integrated at a fixed timestep under the torques the motors apply.

Under ideal sensing, computed torque makes the controlled coordinates obey their error equation
exactly (``tracking``), so the compiled plant integrates eq. 8 alone. With a robot's sensors, a
control clock, latency and motors that saturate and lag, the torques are eq. 7's at the
controller's delayed estimate (``torque.computed_torque`` on the controller's model), held between
ticks, and the plant is the whole of eq. 2, ``M_theta thdd = B_theta tau - h_theta``, stance foot
pinned: classical RK4 at ``mujoco.timestep`` (the hardware loop's timestep on both plants), the
applied torques constant over each timestep, the motors' lag stepped per timestep as on MuJoCo.

The guards are the compiled simulator's (``events``, ``sim.step.PHASE_EVENTS``): checked by sign
change at every timestep's end, a root found by bisection on the length of the timestep's RK4 step
from its start (so the map stays smooth in its inputs); the failure conditions at a phase start
(``START_GUARDS``) are checked there and just after a push. The foot-strike's checks and impact
(eq. 3) and the end of phase B are ``step._strike_at`` and ``step._phase_b_end_at``, in
``sim.step.simulate_step``'s order. A push is the compiled plant's impulse (``pushes``: finite
torques, ``dthd = M^-1 J^T P``). The sensors, estimator, delay line and motors are ``hardware``'s,
as in MuJoCo's loop; the layer's joint order puts leg 0 in stance in phase A and leg 1 in phase B.

Where ``simulation.max_slip`` is set (with ``simulation.friction``), the stance foot slides where
its ground force leaves the cone instead of ending the step as ``slip``: a hybrid mode of its own,
the foot a floating base on the floor under Coulomb friction (``dynamics.sliding_dynamics``), the
controller unaware (its eq. 7 assumes the pinned foot, as on MuJoCo). A slide ends where its rate
passes through zero: the foot sticks if the pinned force is within the cone, else slides on. The
landing foot may slide through the impact (``impact.sliding_strike``), the old stance foot's slide
entering the impact's momentum. The failure is MuJoCo's plant's rule (``sim.mujoco.loop``): a
foot that slid more than ``max_slip`` within a phase is ``slip`` at the phase's end, or at once
past ``SLIDE_AWAY`` times it; it lifts off as ``flight`` (the ground force's guard, as pinned).
The push within a step is resolved as on the pinned foot (its impulse, then the slide goes on).
With ``max_slip`` unset every step is the pinned plant's, bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import _jit, _jit_inline
from .dynamics import _trig, forward_dynamics, sliding_dynamics, write_row
from .events import (
    _ACTIVE_A,
    _ACTIVE_AT,
    _ACTIVE_B,
    _ACTIVE_BT,
    _EV_CONE,
    _EV_DIR,
    _EV_FORCE,
    _EV_NONE,
    _GOAL_A,
    _GOAL_AT,
    _GOAL_B,
    _GOAL_BT,
    _N_EV,
    _START,
    _ground_fx,
    _triggered,
    events_with,
)
from .hardware import _H_ND, _H_SENSE, actuate, command, end_of_step, impact, joint_order, motors_off, sense
from .pushes import push_rates
from .step import _phase_b_end_at, _strike_at
from .tables import (
    _N_PH,
    _O_FAIL,
    _O_LEN,
    _P_HIGH,
    _P_LOW,
    _P_RISER,
    _R_SCAL,
    _S_DA,
    _S_DB,
    _S_ISCALE,
    _S_KD,
    _S_KP,
    _S_MATCH,
    _S_RISER,
    _S_TA,
    _S_TB,
    _S_TMAX,
    _T_MU,
    _T_SLIP,
    N_OUT,
)
from .torque import computed_torque
from .tracking import _phase_vector

#: columns of a recorded row: phase time, th (5), thd (5), applied torques on th1..th4 (4)
N_REC = 15
#: bisection steps for an event's root within a timestep (its length halves each time)
_BISECT = 60
#: the stance foot's slide within a phase: position from the phase start (m), rate (m/s), the
#: friction's ``mu sign(rate)`` (0: pinned), the largest |position| so far (m)
_X_X, _X_XD, _X_MS, _X_SLIP = range(4)
_N_X = 4
#: ``_advance``'s event for a slide's rate through zero (after the guards' indices)
SLIDE_STOPS = _N_EV
#: ``_advance``'s event for a timestep whose end state is not finite or has a rate past
#: ``MAX_RATE``: near a slide's singular mode (Painleve's paradox, ``_slide_start``) eqs. 1-2's
#: accelerations grow without bound (one timestep from -2.06 rad/s to 9e8 rad/s, measured); the
#: phase ends there, the foot lost (``slip``), the state the last one within bounds
DIVERGED = _N_EV + 1
#: rad/s of a joint, m/s of a slide: no walking step comes within orders of magnitude of it
MAX_RATE = 1.0e3
#: a slide past this many times ``simulation.max_slip`` ends the phase at once (MuJoCo's plant's
#: ``sim.mujoco.loop.SLIDE_AWAY``, the same rule)
SLIDE_AWAY = 10.0
#: mode changes of the foot within one timestep before it counts as chattering (``slip``)
MAX_SWITCHES = 16


@_jit
def _accelerations(tab, th, thd, tau, ms, thdd):
    """Eq. 2's accelerations under ``tau`` into ``thdd``, the stance foot pinned (``ms`` 0) or
    sliding (``dynamics.sliding_dynamics``); returns the foot's acceleration (0 when pinned). At a
    state or torque that is not finite (an RK4 stage past a diverging slide) every acceleration is
    NaN, for ``_advance`` to see (``DIVERGED``)."""
    for i in range(5):
        if not (math.isfinite(th[i]) and math.isfinite(thd[i]) and (i == 4 or math.isfinite(tau[i]))):
            for j in range(5):
                thdd[j] = math.nan
            return math.nan
    if ms == 0.0:
        forward_dynamics(tab, th, thd, tau, thdd)
        return 0.0
    return sliding_dynamics(tab, th, thd, tau, ms, thdd)


@_jit_inline
def _stage(th, thd, rate, acc, c, q, v):
    """An RK4 stage's state: ``q = th + c rate``, ``v = thd + c acc``."""
    for i in range(5):
        q[i] = th[i] + c * rate[i]
        v[i] = thd[i] + c * acc[i]


@_jit
def _rk4(tab, th, thd, tau, h, tho, thdo, xs, xo):
    """One classical RK4 step of length ``h`` of eq. 2 under constant ``tau``: from (th, thd) to
    (tho, thdo), the stance foot's slide ``xs`` (``_X_*``) to its position and rate ``xo``."""
    k1 = np.empty(5)
    k2 = np.empty(5)
    k3 = np.empty(5)
    k4 = np.empty(5)
    q = np.empty(5)
    v = np.empty(5)
    ms = xs[_X_MS]
    xd = xs[_X_XD]
    half = 0.5 * h
    a1 = _accelerations(tab, th, thd, tau, ms, k1)
    _stage(th, thd, thd, k1, half, q, v)
    v2 = v.copy()
    u2 = xd + half * a1
    a2 = _accelerations(tab, q, v2, tau, ms, k2)
    _stage(th, thd, v2, k2, half, q, v)
    v3 = v.copy()
    u3 = xd + half * a2
    a3 = _accelerations(tab, q, v3, tau, ms, k3)
    _stage(th, thd, v3, k3, h, q, v)
    v4 = v.copy()
    u4 = xd + h * a3
    a4 = _accelerations(tab, q, v4, tau, ms, k4)
    for i in range(5):
        tho[i] = th[i] + h / 6.0 * (thd[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i])
        thdo[i] = thd[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    xo[0] = xs[_X_X] + h / 6.0 * (xd + 2.0 * u2 + 2.0 * u3 + u4)
    xo[1] = xd + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)


@_jit
def _guards(tab, ph, th, thd, tau, ms, gv):
    """Every event function at the state (``events``; the ground force from eq. 2's accelerations
    under the applied torques, the foot pinned or sliding: :func:`_accelerations`)."""
    thdd = np.empty(5)
    _accelerations(tab, th, thd, tau, ms, thdd)
    events_with(tab, ph, th, thd, thdd, gv)


@_jit
def _slide_start(tab, th, thd, tau):
    """The slide a pinned foot starts where its ground force leaves the cone: ``ms = -mu sign F_x``
    (against the force the pinned foot would need), if the foot's acceleration in that slide is
    along it; else 0: no consistent slide exists (Painlevé's paradox, common for a point foot on
    an articulated leg under held torques) and the foot jams, held by the impulsive friction of
    an impact without collision (Génot and Brogliato, Eur. J. Mech. A 18, 1999), and stays pinned
    until its force returns within the cone and leaves it again."""
    thdd = np.empty(5)
    forward_dynamics(tab, th, thd, tau, thdd)
    sa = np.empty(5)
    ca = np.empty(5)
    ad = np.empty(5)
    _trig(tab, th, thd, sa, ca, ad)
    mu = tab[_R_SCAL, _T_MU]
    ms = -mu if _ground_fx(tab, thdd, sa, ca, ad) > 0.0 else mu
    return ms if sliding_dynamics(tab, th, thd, tau, ms, thdd) * ms > 0.0 else 0.0


@_jit
def _begin_slide(tab, ph, th, thd, tau, xs, gv):
    """The pinned foot off the cone: the slide it starts, or its jam (``_slide_start``), into
    ``xs``, and the guards of that mode into ``gv``."""
    xs[_X_MS] = _slide_start(tab, th, thd, tau)
    _guards(tab, ph, th, thd, tau, xs[_X_MS], gv)


@_jit
def _at_rest(tab, ph, th, thd, tau, xs, gv):
    """A sliding foot come to rest (Coulomb): it sticks where the pinned ground force is within
    the cone, else slides on against that force or jams (``_slide_start``); the guards of the mode
    into ``gv``."""
    xs[_X_XD] = 0.0
    xs[_X_MS] = 0.0
    _guards(tab, ph, th, thd, tau, 0.0, gv)
    if gv[_EV_CONE] < 0.0:
        _begin_slide(tab, ph, th, thd, tau, xs, gv)


@_jit
def _advance(tab, ph, th, thd, tau, h, active, gold, work, fmin, xs):
    """One timestep of length ``h`` from (th, thd) and the foot's slide ``xs``, in place, with the
    active guards checked at its end (``gold``: their values at its start, updated; the cone's
    not while the foot slides) and, while it slides, its coming to rest (event ``SLIDE_STOPS``).
    Returns (event, time into the timestep): -1 and ``h`` if none fired, ``DIVERGED`` and 0 (the
    state unchanged) if the step's end is past ``MAX_RATE`` or not finite, else the earliest root
    (bisection on the RK4 step's length), where the state stops. ``work`` (6): the joints' net and
    positive work and peak |torque|."""
    tho = np.empty(5)
    thdo = np.empty(5)
    xo = np.empty(2)
    gnew = np.empty(_N_EV)
    ms = xs[_X_MS]
    _rk4(tab, th, thd, tau, h, tho, thdo, xs, xo)
    if not (abs(xo[1]) <= MAX_RATE and math.isfinite(xo[0])):
        return DIVERGED, 0.0
    for i in range(5):
        if not (abs(thdo[i]) <= MAX_RATE and math.isfinite(tho[i])):
            return DIVERGED, 0.0
    _guards(tab, ph, tho, thdo, tau, ms, gnew)
    best = -1
    hbest = h
    for e in range(_N_EV + 1):
        if e == SLIDE_STOPS:  # the slide's end: its rate through zero
            fired = ms != 0.0 and xo[1] * ms <= 0.0
        else:
            fired = (active[e] != 0 and not (e == _EV_CONE and ms != 0.0)
                     and _triggered(gold[e], gnew[e], _EV_DIR[e]))
        if fired:
            lo, hi = 0.0, h
            g = np.empty(_N_EV)
            for _ in range(_BISECT):
                mid = 0.5 * (lo + hi)
                _rk4(tab, th, thd, tau, mid, tho, thdo, xs, xo)
                if e == SLIDE_STOPS:
                    now = xo[1] * ms <= 0.0
                else:
                    _guards(tab, ph, tho, thdo, tau, ms, g)
                    now = _triggered(gold[e], g[e], _EV_DIR[e])
                if now:
                    hi = mid
                else:
                    lo = mid
                if hi - lo <= 1e-15:
                    break
            if best < 0 or hi < hbest:
                best = e
                hbest = hi
    if best >= 0:
        _rk4(tab, th, thd, tau, hbest, tho, thdo, xs, xo)
        _guards(tab, ph, tho, thdo, tau, ms, gnew)
    for i in range(4):  # tau . (the joint angles' change), as MuJoCo's loop counts it
        w = tau[i] * (tho[1 + i] - th[1 + i])
        work[0] += w
        if w > 0.0:
            work[1] += w
        work[2 + i] = max(work[2 + i], abs(tau[i]))
    for i in range(5):
        th[i] = tho[i]
        thd[i] = thdo[i]
    for e in range(_N_EV):
        gold[e] = gnew[e]
    if ms != 0.0:
        xs[_X_X] = xo[0]
        xs[_X_XD] = xo[1]
        xs[_X_SLIP] = max(xs[_X_SLIP], abs(xo[0]))
    fmin[0] = min(fmin[0], 0.0 if best == _EV_FORCE else gnew[_EV_FORCE])
    return best, hbest


@_jit
def _sense(hv, hs, clock, th, thd, s, eth, ethd):
    """The sensors on the true state at the step's time ``clock``; the delayed estimate into
    ``eth, ethd`` (``hardware.sense``)."""
    qpos = np.zeros(7)
    qvel = np.zeros(7)
    joint_order(th, thd, s, qpos, qvel)
    sense(hv, hs, qpos, qvel, clock, s, eth, ethd)


@_jit
def _start_guards(tab, ph, th, thd, tau, active, gold, fmin, xs):
    """The failure conditions that hold at a phase's start or just after a push (``START_GUARDS``):
    the first that holds, or -1. Where the foot may slide, a ground force off the cone starts a
    slide instead (a foot already sliding has no cone to leave)."""
    _guards(tab, ph, th, thd, tau, xs[_X_MS], gold)
    fmin[0] = min(fmin[0], gold[_EV_FORCE])
    for e in _START:
        if active[e] != 0 and _EV_DIR[e] * gold[e] >= 0.0:
            if e != _EV_CONE or tab[_R_SCAL, _T_SLIP] == 0.0:
                return e
            if xs[_X_MS] == 0.0:
                _begin_slide(tab, ph, th, thd, tau, xs, gold)
    return -1


@_jit
def _timestep(tab, ph, th, thd, tau, h, active, gold, work, fmin, xs):
    """One timestep of length ``h`` (``_advance``), the stance foot changing mode within it where it
    may slide: off the cone it starts to slide (``_slide_start``), at rest it sticks or slides on
    (``_at_rest``); a step that diverges (``DIVERGED``) is the cone's event, ``slip``. Returns (a
    terminal event or -1, time into the timestep)."""
    slides = tab[_R_SCAL, _T_SLIP] > 0.0
    done = 0.0
    for _ in range(MAX_SWITCHES):
        ev, hr = _advance(tab, ph, th, thd, tau, h - done, active, gold, work, fmin, xs)
        done += hr
        if ev == SLIDE_STOPS:
            _at_rest(tab, ph, th, thd, tau, xs, gold)
        elif ev == _EV_CONE and slides:
            _begin_slide(tab, ph, th, thd, tau, xs, gold)
        elif ev == DIVERGED:
            return _EV_CONE, done
        else:
            return ev, done
        if done >= h:
            return -1, h
    return _EV_CONE, done  # the foot chatters between sticking and sliding: slip


@_jit
def _phase(tab, mtab, cfg, hv, hs, ph, tgt, duration, k_ref, th, thd, s, active, clock0, dt, cs, push,
           t_push, work, fmin, rec, nrec, eth, ethd, xs):
    """One stance phase from (th, thd) (in place), its clock starting at the step's ``clock0``, until
    the first active event or ``simulation.max_phase_time``; returns (event or -1 for a time-out,
    phase time, pushed). The reference ``ph`` (its ground fields set) to ``tgt`` over ``duration``
    is planned from the controller's estimate at timestep ``k_ref`` (a tick; the reference's clock
    starts there), the motors commanded off before it. ``push``: an impulse (``tables._X_*``) at
    phase time ``t_push`` (< 0: none). ``xs``: the stance foot's slide (``_X_*``), from its rate at
    the phase start; a foot that slid more than ``SLIDE_AWAY`` times ``simulation.max_slip`` ends
    the phase at once (the cone's event: ``slip``), as on MuJoCo."""
    ground = np.empty(3)
    ground[0] = ph[_P_RISER]
    ground[1] = ph[_P_LOW]
    ground[2] = ph[_P_HIGH]
    tau = np.zeros(4)
    tacc = np.zeros(5)
    tap = np.zeros(4)
    ctrl = np.zeros(4)
    gold = np.empty(_N_EV)
    tmax = cfg[_S_TMAX]
    away = SLIDE_AWAY * tab[_R_SCAL, _T_SLIP]
    terrain = ground[1] != ground[2]
    pushed = False
    k = 0
    while True:
        t = k * dt
        if k % cs == 0:  # a control tick: the sensors on the true state, then eq. 7 at the delayed
            _sense(hv, hs, t + clock0, th, thd, s, eth, ethd)  # estimate on the controller's model
            if k == k_ref:
                _phase_vector(eth, tgt, duration, ethd, cfg[_S_KP], cfg[_S_KD], ph, cfg[_S_MATCH] != 0.0)
                ph[_P_RISER] = ground[0] - xs[_X_X]
                ph[_P_LOW] = ground[1]
                ph[_P_HIGH] = ground[2]
            if k >= k_ref:
                computed_torque(mtab, ph, (k - k_ref) * dt, eth, ethd, cfg[_S_KP], cfg[_S_KD], math.inf,
                                tau, tacc)
                command(hs, s, tau, tacc)
        if k < k_ref:
            motors_off(hs)
        actuate(hv, hs, ctrl, dt, s, tap)
        if k == 0:  # a failure that already holds at the phase start is a failure
            e = _start_guards(tab, ph, th, thd, tap, active, gold, fmin, xs)
            if e >= 0:
                return e, 0.0, pushed
        n = nrec[0]
        if n < rec.shape[0]:
            write_row(rec[n], t, th, thd, tap)
            nrec[0] = n + 1
        h = dt
        t0 = t
        if not pushed and push[0] != 0.0 and t <= t_push < t + dt:
            hp = t_push - t
            if hp > 0.0:
                ev, hr = _timestep(tab, ph, th, thd, tap, hp, active, gold, work, fmin, xs)
                if ev >= 0:
                    return ev, t + hr, pushed
            push_rates(tab, th, thd, push[0], push[1])
            pushed = True
            e = _start_guards(tab, ph, th, thd, tap, active, gold, fmin, xs)  # ... and just after a push
            if e >= 0:
                return e, t_push, pushed
            h = dt - hp
            t0 = t_push
        if h > 0.0:
            ev, hr = _timestep(tab, ph, th, thd, tap, h, active, gold, work, fmin, xs)
            if ev >= 0:
                return ev, t0 + hr, pushed
        if away > 0.0 and xs[_X_SLIP] > away:
            return _EV_CONE, t0 + h, pushed
        if terrain:  # the treads stay where they are as the stance foot slides
            ph[_P_RISER] = ground[0] - xs[_X_X]
        k += 1
        if k * dt >= tmax:
            return _EV_NONE, k * dt, pushed


@_jit
def _slid(tab, ev, goal, xs, mid_stance):
    """A phase that reached its goal on a foot that slid more than ``simulation.max_slip`` is
    ``slip`` (the cone's event), judged at its end as MuJoCo's plant judges it; so is mid-stance
    reached on a foot still sliding (the map's state, the angles and their rates, has no foot
    velocity to carry)."""
    if ev != goal or tab[_R_SCAL, _T_SLIP] == 0.0:
        return ev
    if xs[_X_SLIP] > tab[_R_SCAL, _T_SLIP] or (mid_stance and xs[_X_MS] != 0.0):
        return _EV_CONE
    return ev


@_jit
def hardware_step(tab, mtab, cfg, hv, hs, dt, cs, seed, th_in, thd_in, alpha, push_frac, push, dh, out,
                  sensed, rec, nrec):
    """One step (eq. 9) from the mid-stance state ``(th_in, thd_in)`` onto a foothold ``dh`` (m)
    above the stance foot (``step._step_core``'s treads and riser) of the rigid plant ``tab``
    (``tables.model_table``, its friction cone included) under the controller's model ``mtab``,
    the fast settings ``cfg`` and the hardware layer ``hv, hs`` (``hardware``; ``hs`` carried in
    place to the next step), timestep ``dt``, ``cs`` timesteps a control tick, ``seed`` the
    sensors' noise. Fills ``out`` (``tables.N_OUT``), ``sensed`` (10: the controller's estimate at
    the next mid-stance), ``rec`` (2, R, ``N_REC``) and ``nrec`` (2,)."""
    for i in range(N_OUT):
        out[i] = np.nan
    for i in range(10):
        sensed[i] = np.nan
    nrec[0] = 0
    nrec[1] = 0
    if hv[_H_SENSE] != 0.0:
        np.random.seed(seed)
    th = th_in.copy()
    thd = thd_in.copy()
    eth = np.empty(5)
    ethd = np.empty(5)
    work = np.zeros(6)
    fmin = np.full(1, np.inf)
    phs = np.empty((2, _N_PH))
    # ---- phase A: mid-stance -> foot-strike, the reference from the controller's estimate
    tgt = np.empty(4)
    for k in range(4):
        tgt[k] = cfg[_S_TA + k]
    tgt[1] = alpha
    ph = np.zeros(_N_PH)
    if dh != 0.0:
        ph[_P_RISER] = cfg[_S_RISER]
        ph[_P_HIGH] = dh
    xs = np.zeros(_N_X)
    ev, ta, pushed = _phase(tab, mtab, cfg, hv, hs, ph, tgt, cfg[_S_DA], 0, th, thd, 0,
                            _ACTIVE_AT if dh != 0.0 else _ACTIVE_A, 0.0, dt, cs, push, push[2], work, fmin,
                            rec[0], nrec[0:1], eth, ethd, xs)
    ev = _slid(tab, ev, _GOAL_AT if dh != 0.0 else _GOAL_A, xs, False)
    thb = np.empty(5)
    thdb = np.empty(5)
    slide = np.zeros(1)
    if not _strike_at(tab, cfg, ph, ev, ta, pushed, th, thd, xs[_X_XD], push_frac, out, phs, work, fmin, thb,
                      thdb, slide):
        return
    impact(hv, hs, mtab, 0, push_frac * cfg[_S_ISCALE])  # the estimator's side of the strike
    # ---- phase B: foot-strike -> mid-stance, leg 1 in stance; planned once the delayed estimate
    # is of after the strike (the latency's ticks later, the motors off until then, as at the end
    # of MuJoCo's torque-off window)
    for k in range(4):
        tgt[k] = cfg[_S_TB + k]
    phb = np.zeros(_N_PH)
    if dh != 0.0:  # the tread left behind (-dh) up to the riser, the new stance foot's (0) beyond
        phb[_P_RISER] = ph[_P_RISER] - out[_O_LEN]
        phb[_P_LOW] = -dh
    fmin[0] = np.inf
    active_b = _ACTIVE_BT if dh != 0.0 else _ACTIVE_B
    t_push_b = -1.0 if pushed else push[2] - ta
    xs[:] = 0.0  # the landing foot, at rest or sliding through the impact
    if slide[0] != 0.0:
        xs[_X_XD] = slide[0]
        xs[_X_MS] = tab[_R_SCAL, _T_MU] * (1.0 if slide[0] > 0.0 else -1.0)
    ev, tb, pushed_b = _phase(tab, mtab, cfg, hv, hs, phb, tgt, cfg[_S_DB], int(hv[_H_ND]) * cs, thb, thdb,
                              1, active_b, ta, dt, cs, push, t_push_b, work, fmin, rec[1], nrec[1:2], eth,
                              ethd, xs)
    ev = _slid(tab, ev, _GOAL_BT if dh != 0.0 else _GOAL_B, xs, True)
    _phase_b_end_at(ev, tb, ta, pushed_b, dh != 0.0, thb, thdb, out, work, fmin)
    if out[_O_FAIL] == 0.0:
        for i in range(5):
            sensed[i] = eth[i]
            sensed[5 + i] = ethd[i]
        end_of_step(hs, ta + tb)


__all__ = ["hardware_step", "N_REC"]
