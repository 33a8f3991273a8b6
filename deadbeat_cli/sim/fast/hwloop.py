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
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import _jit
from .dynamics import forward_dynamics, write_row
from .events import (
    _ACTIVE_A,
    _ACTIVE_AT,
    _ACTIVE_B,
    _ACTIVE_BT,
    _EV_DIR,
    _EV_FORCE,
    _EV_NONE,
    _N_EV,
    _START,
    _events_under,
    _triggered,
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
    N_OUT,
)
from .torque import computed_torque
from .tracking import _phase_vector

#: columns of a recorded row: phase time, th (5), thd (5), applied torques on th1..th4 (4)
N_REC = 15
#: bisection steps for an event's root within a timestep (its length halves each time)
_BISECT = 60


@_jit
def _rk4(tab, th, thd, tau, h, tho, thdo):
    """One classical RK4 step of length ``h`` of eq. 2 under constant ``tau``: from (th, thd) to
    (tho, thdo)."""
    k1 = np.empty(5)
    k2 = np.empty(5)
    k3 = np.empty(5)
    k4 = np.empty(5)
    q = np.empty(5)
    v = np.empty(5)
    forward_dynamics(tab, th, thd, tau, k1)
    for i in range(5):
        q[i] = th[i] + 0.5 * h * thd[i]
        v[i] = thd[i] + 0.5 * h * k1[i]
    v2 = v.copy()
    forward_dynamics(tab, q, v2, tau, k2)
    for i in range(5):
        q[i] = th[i] + 0.5 * h * v2[i]
        v[i] = thd[i] + 0.5 * h * k2[i]
    v3 = v.copy()
    forward_dynamics(tab, q, v3, tau, k3)
    for i in range(5):
        q[i] = th[i] + h * v3[i]
        v[i] = thd[i] + h * k3[i]
    v4 = v.copy()
    forward_dynamics(tab, q, v4, tau, k4)
    for i in range(5):
        tho[i] = th[i] + h / 6.0 * (thd[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i])
        thdo[i] = thd[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@_jit
def _guards(tab, ph, th, thd, tau, gv):
    """Every event function at the state (``events``; the ground force from eq. 2's accelerations
    under the applied torques)."""
    _events_under(tab, ph, th, thd, tau, np.empty(5), gv)


@_jit
def _advance(tab, ph, th, thd, tau, h, active, gold, work, fmin):
    """One timestep of length ``h`` from (th, thd), in place, with the active guards checked at its
    end (``gold``: their values at its start, updated). Returns (event, time into the timestep):
    -1 and ``h`` if none fired, else the earliest root (bisection on the RK4 step's length), where
    the state stops. ``work`` (6): the joints' net and positive work and peak |torque|."""
    tho = np.empty(5)
    thdo = np.empty(5)
    gnew = np.empty(_N_EV)
    _rk4(tab, th, thd, tau, h, tho, thdo)
    _guards(tab, ph, tho, thdo, tau, gnew)
    best = -1
    hbest = h
    for e in range(_N_EV):
        if active[e] != 0 and _triggered(gold[e], gnew[e], _EV_DIR[e]):
            lo, hi = 0.0, h
            g = np.empty(_N_EV)
            for _ in range(_BISECT):
                mid = 0.5 * (lo + hi)
                _rk4(tab, th, thd, tau, mid, tho, thdo)
                _guards(tab, ph, tho, thdo, tau, g)
                if _triggered(gold[e], g[e], _EV_DIR[e]):
                    hi = mid
                else:
                    lo = mid
                if hi - lo <= 1e-15:
                    break
            if best < 0 or hi < hbest:
                best = e
                hbest = hi
    if best >= 0:
        _rk4(tab, th, thd, tau, hbest, tho, thdo)
        _guards(tab, ph, tho, thdo, tau, gnew)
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
def _phase(tab, mtab, cfg, hv, hs, ph, tgt, duration, k_ref, th, thd, s, active, clock0, dt, cs, push,
           t_push, work, fmin, rec, nrec, eth, ethd):
    """One stance phase from (th, thd) (in place), its clock starting at the step's ``clock0``, until
    the first active event or ``simulation.max_phase_time``; returns (event or -1 for a time-out,
    phase time, pushed). The reference ``ph`` (its ground fields set) to ``tgt`` over ``duration``
    is planned from the controller's estimate at timestep ``k_ref`` (a tick; the reference's clock
    starts there), the motors commanded off before it. ``push``: an impulse (``tables._X_*``) at
    phase time ``t_push`` (< 0: none)."""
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
    pushed = False
    k = 0
    while True:
        t = k * dt
        if k % cs == 0:  # a control tick: the sensors on the true state, then eq. 7 at the delayed
            _sense(hv, hs, t + clock0, th, thd, s, eth, ethd)  # estimate on the controller's model
            if k == k_ref:
                _phase_vector(eth, tgt, duration, ethd, cfg[_S_KP], cfg[_S_KD], ph, cfg[_S_MATCH] != 0.0)
                ph[_P_RISER] = ground[0]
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
            _guards(tab, ph, th, thd, tap, gold)
            fmin[0] = min(fmin[0], gold[_EV_FORCE])
            for e in _START:
                if active[e] != 0 and _EV_DIR[e] * gold[e] >= 0.0:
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
                ev, hr = _advance(tab, ph, th, thd, tap, hp, active, gold, work, fmin)
                if ev >= 0:
                    return ev, t + hr, pushed
            push_rates(tab, th, thd, push[0], push[1])
            pushed = True
            _guards(tab, ph, th, thd, tap, gold)
            fmin[0] = min(fmin[0], gold[_EV_FORCE])
            for e in _START:  # ... and just after a push
                if active[e] != 0 and _EV_DIR[e] * gold[e] >= 0.0:
                    return e, t_push, pushed
            h = dt - hp
            t0 = t_push
        if h > 0.0:
            ev, hr = _advance(tab, ph, th, thd, tap, h, active, gold, work, fmin)
            if ev >= 0:
                return ev, t0 + hr, pushed
        k += 1
        if k * dt >= tmax:
            return _EV_NONE, k * dt, pushed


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
    ev, ta, pushed = _phase(tab, mtab, cfg, hv, hs, ph, tgt, cfg[_S_DA], 0, th, thd, 0,
                            _ACTIVE_AT if dh != 0.0 else _ACTIVE_A, 0.0, dt, cs, push, push[2], work, fmin,
                            rec[0], nrec[0:1], eth, ethd)
    thb = np.empty(5)
    thdb = np.empty(5)
    if not _strike_at(tab, cfg, ph, ev, ta, pushed, th, thd, push_frac, out, phs, work, fmin, thb, thdb):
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
    ev, tb, pushed_b = _phase(tab, mtab, cfg, hv, hs, phb, tgt, cfg[_S_DB], int(hv[_H_ND]) * cs, thb, thdb,
                              1, active_b, ta, dt, cs, push, t_push_b, work, fmin, rec[1], nrec[1:2], eth,
                              ethd)
    _phase_b_end_at(ev, tb, ta, pushed_b, dh != 0.0, thb, thdb, out, work, fmin)
    if out[_O_FAIL] == 0.0:
        for i in range(5):
            sensed[i] = eth[i]
            sensed[5 + i] = ethd[i]
        end_of_step(hs, ta + tb)


__all__ = ["hardware_step", "N_REC"]
