"""Steps of the biped held on HZD virtual constraints (``control.hzd``), integrated in time (scipy).

Two plants, one step each from the post-impact state to the next one:

- :func:`zero_dynamics_step`: the ideal plant, the constraints held exactly (``tracking: ideal``):
  the stance dynamics restricted to them, ``theta_ddot`` from the unactuated torso row of eq. 2;
- :func:`io_linearised_step`: the full pinned dynamics (eq. 2) under input-output linearisation on
  the outputs ``y = th_c - h(theta)`` (Westervelt et al. 2007, eq. 5.37; ``u = (L_g L_f y)^-1
  (-L_f^2 y + v)``, ``v = -K_P y - K_D y_dot``), finite torques, the computed-torque plant's reading.

Both strike when the swing foot comes down through the ground ahead of the stance foot (eq. 3,
no push-off), swap the legs, and fail as the other simulators do on a stance vertical force
<= 0 (flight) or a fall backward (theta_dot changing sign).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from ..control.hzd import (
    OUTPUTS,
    VirtualConstraints,
    bezier,
    foot_momentum,
    mid_stance_phase,
    phase_rate,
    step_constraints,
)
from ..model.dynamics import B_THETA, stance_dynamics
from ..model.impact import foot_strike, swap_legs
from ..model.kinematics import Biped, center_of_mass, point, step_length, swing_foot_height
from .step import EVENT_FAILURE, START_GUARDS, Failure, StepResult

_SEL = np.eye(5)[list(OUTPUTS)]  # th -> th_c


@dataclass(frozen=True)
class HZDStep:
    """One step: the post-impact angles and rates it ends with, its status and metrics."""

    status: str  # "ok", "flight", "fell_backward", "timeout"
    th: np.ndarray
    thd: np.ndarray
    step_time: float
    step_length: float
    peak_torque: float
    max_output_error: float  # max |y| over the step (rad)
    mid_stance_speed: float  # th1_dot when th0 + th1 = 0 (nan if not reached)


def _events(bp: Biped, vc: VirtualConstraints, unpack):
    def strike(t, x):
        th, _ = unpack(x)
        return swing_foot_height(bp, th) if step_length(bp, th) > 0.05 else 1.0

    strike.terminal, strike.direction = True, -1

    def backward(t, x):
        th, thd = unpack(x)
        return phase_rate(vc, th, thd)

    backward.terminal, backward.direction = True, 1

    def mid(t, x):
        th, _ = unpack(x)
        return th[0] + th[1]

    mid.terminal, mid.direction = False, -1
    return [strike, backward, mid]


def _finish(bp: Biped, vc: VirtualConstraints, sol, unpack, torques) -> HZDStep:
    th, thd = unpack(sol.y[:, -1])
    mid = math.nan
    if len(sol.t_events[2]):
        _, thd_mid = unpack(sol.y_events[2][0])
        mid = float(thd_mid[1])
    errors = [np.max(np.abs(vc.outputs(unpack(x)[0]))) for x in sol.y.T]
    peak = float(np.max(np.abs(torques))) if len(torques) else 0.0
    if len(sol.t_events[1]):
        return HZDStep("fell_backward", th, thd, float(sol.t[-1]), math.nan, peak, max(errors), mid)
    if not len(sol.t_events[0]):
        return HZDStep("timeout", th, thd, float(sol.t[-1]), math.nan, peak, max(errors), mid)
    length = step_length(bp, th)
    imp = foot_strike(bp, th, thd, 0.0)
    th_p, thd_p = swap_legs(th, imp.qd_plus[2:])
    return HZDStep("ok", th_p, thd_p, float(sol.t[-1]), length, peak, max(errors), mid)


def zero_dynamics_step(bp: Biped, vc: VirtualConstraints, theta_dot: float,
                       t_max: float = 3.0) -> HZDStep:
    """The ideal plant from the start of the constraints (``theta+``) at ``theta_dot`` (rad/s)."""
    def unpack(x):
        return vc.q(x[0]), vc.dq(x[0]) * x[1]

    torques: list[float] = []
    flight = [False]

    def rhs(t, x):
        th, dq, ddq = vc.q(x[0]), vc.dq(x[0]), vc.ddq(x[0])
        Mth, hth, Mxy, hxy = stance_dynamics(bp, th, dq * x[1])
        tdd = -(hth[0] + Mth[0] @ ddq * x[1] ** 2) / (Mth[0] @ dq)
        thdd = ddq * x[1] ** 2 + dq * tdd
        torques.append(float(np.max(np.abs((Mth @ thdd + hth)[1:]))))
        if (Mxy @ thdd + hxy)[1] <= 0:
            flight[0] = True
        return [x[1], tdd]

    sol = solve_ivp(rhs, (0, t_max), [vc.theta_plus, theta_dot], method="DOP853", rtol=1e-10,
                    atol=1e-12, events=_events(bp, vc, unpack), dense_output=False)
    out = _finish(bp, vc, sol, unpack, np.array(torques))
    return _flighted(out) if flight[0] else out


def _flighted(step: HZDStep) -> HZDStep:
    return HZDStep("flight", step.th, step.thd, step.step_time, math.nan, step.peak_torque,
                   step.max_output_error, step.mid_stance_speed)


def _output_jacobian(vc: VirtualConstraints, th: np.ndarray) -> np.ndarray:
    """dy/dth (4, 5): ``y = th_c - h(theta(th))``, ``theta = th0 + th1 + phi(th3)``."""
    s = vc.s(vc.phase(th))
    h1 = bezier(vc.alpha, s, 1) / vc.span
    dtheta = np.array([1.0, 1.0, 0.0, vc._phi(th[3], 1), 0.0])
    return _SEL - np.outer(h1, dtheta)


def io_torque(bp: Biped, vc: VirtualConstraints, th: np.ndarray, thd: np.ndarray, kp: float,
              kd: float, torque_limit: float | None = None, eps: float = 1e-6
              ) -> tuple[np.ndarray, np.ndarray, float]:
    """Input-output linearisation on ``y = th_c - h(theta)`` with the pinned model (eq. 2):
    ``u = (L_g L_f y)^-1 (-L_f^2 y - K_P y - K_D y_dot)`` (Westervelt et al. 2007, eq. 5.37), then
    saturated at ``torque_limit``; returns (u (4,), thdd, the stance foot's vertical force)."""
    Mth, hth, Mxy, hxy = stance_dynamics(bp, th, thd)
    J = _output_jacobian(vc, th)
    y = vc.outputs(th)
    yd = J @ thd
    ahead, behind = _output_jacobian(vc, th + eps * thd), _output_jacobian(vc, th - eps * thd)
    Jdot_thd = (ahead - behind) @ thd / (2 * eps)
    Minv = np.linalg.inv(Mth)
    LgLf = J @ Minv @ B_THETA
    Lf2 = Jdot_thd - J @ Minv @ hth
    u = np.linalg.solve(LgLf, -Lf2 - kp * y - kd * yd)
    if torque_limit is not None:
        u = np.clip(u, -torque_limit, torque_limit)
    thdd = Minv @ (B_THETA @ u - hth)
    return u, thdd, float((Mxy @ thdd + hxy)[1])


def io_linearised_step(bp: Biped, vc: VirtualConstraints, th: np.ndarray, thd: np.ndarray,
                       kp: float = 400.0, kd: float = 40.0, t_max: float = 3.0,
                       torque_limit: float | None = None) -> HZDStep:
    """The computed-torque plant: eq. 2 under input-output linearisation of ``y`` from (th, thd)."""
    def unpack(x):
        return x[:5], x[5:]

    torques: list[float] = []
    flight = [False]

    def control(th, thd):
        return io_torque(bp, vc, th, thd, kp, kd, torque_limit)

    def rhs(t, x):
        th, thd = unpack(x)
        u, thdd, fy = control(th, thd)
        torques.append(float(np.max(np.abs(u))))
        if fy <= 0:
            flight[0] = True
        return np.concatenate([thd, thdd])

    sol = solve_ivp(rhs, (0, t_max), np.concatenate([th, thd]), method="DOP853", rtol=1e-9,
                    atol=1e-11, events=_events(bp, vc, unpack))
    out = _finish(bp, vc, sol, unpack, np.array(torques))
    return _flighted(out) if flight[0] else out


def on_constraints(vc: VirtualConstraints, theta_dot: float) -> tuple[np.ndarray, np.ndarray]:
    """The state at the start of the constraints moving at ``theta_dot``."""
    return vc.q(vc.theta_plus), vc.dq(vc.theta_plus) * theta_dot


# ---------------------------------------------------------------------------------------------
# the ideal plant on the constraints, mid-stance to mid-stance, as the closed loops step it

#: the sweep's step in the phase variable (rad): about 70 nodes a step
SWEEP_STEP = 0.01


@dataclass(frozen=True)
class _Sweep:
    status: Failure
    theta: float
    sigma: float
    time: float
    peak: np.ndarray  # (4,) peak |torque| per joint
    positive_work: float


@dataclass(frozen=True)
class _Node:
    """What a node of the sweep needs that does not depend on the rate: the eq. 2 terms at rest
    and at unit phase rate (the velocity terms are quadratic in it), the gravity moment term."""

    th: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    Mth: np.ndarray
    h_rest: np.ndarray
    h_unit: np.ndarray
    Mxy: np.ndarray
    f_rest: np.ndarray
    f_unit: np.ndarray
    inertia: float
    moment: float
    height: float
    hip: float

    def rated(self, sigma: float) -> tuple[np.ndarray, float, np.ndarray]:
        """(torques (4,), vertical ground force, rates) at angular momentum ``sigma``."""
        rate = sigma / self.inertia
        r2 = rate * rate
        h = self.h_rest + r2 * (self.h_unit - self.h_rest)
        tdd = -(h[0] + self.Mth[0] @ self.ddq * r2) / self.inertia
        thdd = self.ddq * r2 + self.dq * tdd
        fy = self.Mxy[1] @ thdd + self.f_rest[1] + r2 * (self.f_unit[1] - self.f_rest[1])
        return (self.Mth @ thdd + h)[1:], float(fy), self.dq * rate


def _node(bp: Biped, vc: VirtualConstraints, theta: float) -> _Node:
    th, dq, ddq = vc.q(theta), vc.dq(theta), vc.ddq(theta)
    Mth, h0, Mxy, f0 = stance_dynamics(bp, th, np.zeros(5))
    _, h1, _, f1 = stance_dynamics(bp, th, dq)
    inertia = float(Mth[0] @ dq)
    q = np.concatenate([[0.0, 0.0], th])
    moment = bp.masses.sum() * bp.params.g * center_of_mass(bp, q)[0] * inertia
    return _Node(th, dq, ddq, Mth, h0, h1, Mxy, f0, f1, inertia, float(moment),
                 swing_foot_height(bp, th), float(point(bp, q, "hip")[1]))


def _push_moment(bp: Biped, th: np.ndarray, impulse: float, height: float) -> float:
    """The angular impulse about the stance foot of a horizontal ``impulse`` on the torso
    ``height`` above the hip (``sim.fast.pushes``: ``-y_p P``)."""
    q = np.concatenate([[0.0, 0.0], th])
    y_p = point(bp, q, "hip")[1] + height * math.cos(th[0])
    return -y_p * impulse


def sweep(bp: Biped, vc: VirtualConstraints, theta: float, sigma: float, *, to_strike: bool,
          end: float | None = None, push: np.ndarray | None = None, t0: float = 0.0) -> _Sweep:
    """The ideal plant on ``vc`` from (theta, sigma) to the strike (the swing foot through the
    ground past mid-swing) or to ``end``: ``zeta = sigma^2 / 2`` falls by the gravity moment's
    integral (trapezoid rule), a push at step time ``push[2]`` changes sigma by its moment (ideal
    tracking keeps the constraints: ``sim.fast.pushes``), and the guards of ``sim.step`` are
    checked at every node: the rate's sign (fell backward), the hip's height, the vertical ground
    force (flight), the swing foot under the ground before the strike (stubbing)."""
    stop = end if end is not None else vc.theta_minus + 0.25 * vc.span  # past theta-
    n = max(8, int(math.ceil(abs(stop - theta) / SWEEP_STEP)))
    grid = np.linspace(theta, stop, n + 1)
    peak, work, t = np.zeros(4), 0.0, t0
    pending = push is not None and push[0] != 0.0
    if sigma >= 0:
        return _Sweep(Failure.FELL_BACKWARD, theta, sigma, t, peak, work)
    na = _node(bp, vc, theta)
    torque, fy, thd = na.rated(sigma)
    for a, b in zip(grid[:-1], grid[1:], strict=True):
        if na.hip <= 0:
            return _Sweep(Failure.HIP_BELOW_GROUND, a, sigma, t, peak, work)
        if fy <= 0:
            return _Sweep(Failure.FLIGHT, a, sigma, t, peak, work)
        peak = np.maximum(peak, np.abs(torque))
        nb = _node(bp, vc, b)
        zeta, zeta_b = 0.5 * sigma ** 2, 0.5 * sigma ** 2 - 0.5 * (na.moment + nb.moment) * (b - a)
        if zeta_b <= 0:
            return _Sweep(Failure.FELL_BACKWARD, b, 0.0, t, peak, work)
        sigma_b = -math.sqrt(2 * zeta_b)
        tq_b, fy_b, thd_b = nb.rated(sigma_b)
        dt = abs(b - a) * 0.5 * (abs(na.inertia / sigma) + abs(nb.inertia / sigma_b))
        work += dt * 0.5 * (max(float(torque @ thd[1:]), 0.0) + max(float(tq_b @ thd_b[1:]), 0.0))
        s = vc.s(b)
        if to_strike and nb.height <= 0 and s > 0.5:  # the strike between a and b
            f = na.height / (na.height - nb.height)
            z = zeta + f * (zeta_b - zeta)
            return _Sweep(Failure.OK, a + f * (b - a), -math.sqrt(2 * z), t + f * dt, peak, work)
        if nb.height < -1e-9 and 0.05 < s <= 0.5:
            return _Sweep(Failure.STUBBING, b, sigma_b, t + dt, peak, work)
        t += dt
        na, sigma, torque, fy, thd = nb, sigma_b, tq_b, fy_b, thd_b
        if pending and t >= push[2]:
            pending = False
            sigma = sigma + _push_moment(bp, na.th, push[0], push[1])
            if sigma >= 0:
                return _Sweep(Failure.FELL_BACKWARD, b, sigma, t, peak, work)
            torque, fy, thd = na.rated(sigma)
    if to_strike:
        return _Sweep(Failure.TIMEOUT, stop, sigma, t, peak, work)
    return _Sweep(Failure.OK, stop, sigma, t, peak, work)


def on_design(design: VirtualConstraints, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """The state at mid-stance on ``design`` with ``th1_dot = speed``, where every HZD plant
    starts a walk."""
    tm = mid_stance_phase(design)
    dq = design.dq(tm)
    return design.q(tm), dq * (speed / dq[1])


def hzd_update(design: VirtualConstraints, foot_placement: float, within: dict) -> float:
    """The update an HZD plant's ``step`` is asked for (the final swing-thigh angle less the
    design's); a ValueError for what no HZD plant does: footholds with heights (``dh``) and
    decisions within the step (``sections``, ``b_sections``)."""
    if within.get("dh", 0.0) != 0.0 or within.get("sections") or within.get("b_sections"):
        raise ValueError("the HZD plant walks flat ground and decides once per step (no footholds "
                         "with heights, no sections)")
    return float(foot_placement) - float(design.alpha[1, -1])


@dataclass(eq=False)
class ZeroDynamicsPlant:
    """The ideal plant held on HZD constraints, stepped mid-stance to mid-stance as the closed
    loops step a plant (``sim.plant.Plant``: ``mid_stance``, ``step``). The robot simulated is
    ``bp``; the constraints ``design`` (from the model). ``foot_placement`` is the final
    swing-thigh angle the step after the next foot-strike aims at (the event-based update,
    ``control.hzd.step_constraints``); the push-off is zero (an HZD gait has none). The plant
    remembers the current step's constraints between calls (they came from the last foot-strike);
    :meth:`mid_stance` starts a walk on the designed ones."""

    bp: Biped
    design: VirtualConstraints
    _vc: VirtualConstraints | None = None

    def mid_stance(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """The state at mid-stance on the designed constraints with ``th1_dot = speed``."""
        self._vc = self.design
        return on_design(self.design, speed)

    def step(self, th: np.ndarray, thd: np.ndarray, foot_placement: float, push_off: float, *,
             push: np.ndarray | None = None, **within: object) -> StepResult:
        update = hzd_update(self.design, foot_placement, within)
        vc = self._vc if self._vc is not None else self.design
        theta = vc.phase(th)
        sigma = foot_momentum(self.bp, th, thd)
        a = sweep(self.bp, vc, theta, sigma, to_strike=True, push=push)
        if a.status != Failure.OK:
            return StepResult(a.status, np.full(5, np.nan), np.full(5, np.nan), failure_time=a.time)
        th_m = vc.q(a.theta)
        rate = a.sigma / foot_momentum(self.bp, th_m, vc.dq(a.theta))
        length = step_length(self.bp, th_m)
        imp = foot_strike(self.bp, th_m, vc.dq(a.theta) * rate, 0.0)
        th_p, thd_p = swap_legs(th_m, imp.qd_plus[2:])
        nxt = step_constraints(self.bp, self.design, th_p, thd_p, update)
        sigma_p = foot_momentum(self.bp, th_p, thd_p)
        end = mid_stance_phase(nxt)
        b = sweep(self.bp, nxt, nxt.theta_plus, sigma_p, to_strike=False, end=end, push=push,
                  t0=a.time)
        if b.status != Failure.OK:
            return StepResult(b.status, np.full(5, np.nan), np.full(5, np.nan), failure_time=b.time)
        self._vc = nxt
        th_e = nxt.q(end)
        dq = nxt.dq(end)
        rate_e = b.sigma / foot_momentum(self.bp, th_e, dq)
        return StepResult(Failure.OK, th_e, dq * rate_e, step_time=b.time, swing_time=a.time,
                          phase_b_time=b.time - a.time, step_length=length,
                          peak_torque=np.maximum(a.peak, b.peak),
                          joint_work=math.nan, positive_work=a.positive_work + b.positive_work,
                          push_off_work=0.0)


@dataclass(frozen=True)
class _Phase:
    status: Failure
    x: np.ndarray  # (10,) the state it ends in
    time: float  # step time at its end
    peak: np.ndarray  # (4,) peak |torque| per joint
    positive_work: float


@dataclass(eq=False)
class ComputedTorqueHZDPlant:
    """The computed-torque plant on HZD constraints: eq. 2 of the robot ``bp`` (stance foot
    pinned, 10 states) under the input-output linearisation computed on ``model`` (default ``bp``;
    ``sim.fast.hzd``), DOP853 (scipy) mid-stance to mid-stance as the closed loops step a plant;
    the foot-strike is eq. 3 on ``bp`` (no push-off), then the next step's constraints start from
    the post-impact state (``control.hzd.step_constraints``, the event-based update). A push
    (impulse N s, height above the hip m, step time s) jumps the rates by ``M^-1 J^T P`` (finite
    torques), which the law's PD terms then damp. Guards, checked at each phase's start too: the
    stance foot's vertical force (flight), the phase variable's rate (fell backward), the hip's
    height, the swing foot through the ground before mid-swing (stubbing), ``t_max``."""

    bp: Biped
    design: VirtualConstraints
    model: Biped | None = None
    kp: float = 400.0
    kd: float = 40.0
    t_max: float = 3.0
    rtol: float = 1e-9
    atol: float = 1e-11
    _vc: VirtualConstraints | None = None

    def __post_init__(self) -> None:
        from .fast.tables import model_table

        self._model = self.model or self.bp
        self._tab, self._mtab = model_table(self.bp), model_table(self._model)

    def mid_stance(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """The state at mid-stance on the designed constraints with ``th1_dot = speed``."""
        self._vc = self.design
        return on_design(self.design, speed)

    def _law(self, vc: VirtualConstraints):
        from .fast.hzd import hzd_rhs

        alpha = np.ascontiguousarray(vc.alpha, dtype=float)
        xd, tau, y, g = np.empty(10), np.empty(4), np.empty(4), np.empty(5)

        def rhs(t: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            hzd_rhs(self._tab, self._mtab, alpha, vc.theta_plus, vc.span, vc.l1, vc.l2, self.kp,
                    self.kd, np.ascontiguousarray(x, dtype=float), xd, tau, y, g)
            return xd, tau, g
        return rhs

    def _phase(self, vc: VirtualConstraints, x0: np.ndarray, t0: float, goal: str,
               push: np.ndarray | None) -> _Phase:
        """One phase from ``x0`` at step time ``t0`` to its goal: ``strike`` (the swing foot down
        through the ground past mid-swing) or ``mid`` (``th0 + th1`` through zero, mid-stance)."""
        from .fast.hzd import G_FORCE, G_HIP, G_MID, G_RATE, G_SWING
        from .fast.pushes import push_rates

        law = self._law(vc)
        #: sim.step's guards this plant has: the value ``hzd_rhs`` writes, the sign change that fires
        #: it; checked where a phase starts in ``START_GUARDS``' order, as every plant checks them
        own = {"fell_backward": (G_RATE, 1), "hip_below_ground": (G_HIP, -1), "flight": (G_FORCE, -1)}
        names = [n for n in START_GUARDS if n in own]

        def past_mid_swing(x: np.ndarray) -> bool:
            return vc.s(vc.phase(x[:5])) > 0.5

        def guard(index: int, direction: float, when=None):
            def ev(t: float, x: np.ndarray) -> float:
                if when is not None and not when(x):
                    return 1.0
                return float(law(t, x)[2][index])
            ev.terminal, ev.direction = True, direction
            return ev

        goal_ev = (guard(G_SWING, -1, past_mid_swing) if goal == "strike" else guard(G_MID, -1))
        failures = [(guard(*own[n]), EVENT_FAILURE[n]) for n in names]
        if goal == "strike":
            failures.append((guard(G_SWING, -1, lambda x: 0.05 < vc.s(vc.phase(x[:5])) <= 0.5),
                             Failure.STUBBING))
        events = [goal_ev, *(e for e, _ in failures)]
        x, t, peak, work = np.asarray(x0, dtype=float), t0, np.zeros(4), 0.0
        pending = push is not None and push[0] != 0.0 and push[2] >= t0
        while True:
            g = law(t, x)[2]
            for n in names:  # a failure that holds where the phase (or its part) starts
                index, direction = own[n]
                if direction * g[index] >= 0.0:
                    return _Phase(EVENT_FAILURE[n], x, t, peak, work)
            end = min(push[2], t0 + self.t_max) if pending else t0 + self.t_max
            sol = solve_ivp(lambda tt, xx: law(tt, xx)[0].copy(), (t, end), x, method="DOP853",
                            rtol=self.rtol, atol=self.atol, events=events)
            power = np.empty(len(sol.t))
            for k in range(len(sol.t)):  # at the integrator's steps: peaks and positive work
                _, tau, _ = law(sol.t[k], sol.y[:, k])
                peak = np.maximum(peak, np.abs(tau))
                power[k] = max(float(tau @ sol.y[6:, k]), 0.0)
            work += float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(sol.t)))
            x, t = sol.y[:, -1].copy(), float(sol.t[-1])
            for i, te in enumerate(sol.t_events):
                if len(te):
                    x = sol.y_events[i][0].copy()
                    status = Failure.OK if i == 0 else failures[i - 1][1]
                    return _Phase(status, x, float(te[0]), peak, work)
            if not pending:
                return _Phase(Failure.TIMEOUT, x, t, peak, work)
            th, thd = x[:5].copy(), x[5:].copy()
            push_rates(self._tab, th, thd, float(push[0]), float(push[1]))
            x, pending = np.concatenate([th, thd]), False

    def step(self, th: np.ndarray, thd: np.ndarray, foot_placement: float, push_off: float, *,
             push: np.ndarray | None = None, **within: object) -> StepResult:
        update = hzd_update(self.design, foot_placement, within)
        vc = self._vc if self._vc is not None else self.design
        a = self._phase(vc, np.concatenate([th, thd]), 0.0, "strike", push)
        if a.status != Failure.OK:
            return StepResult(a.status, np.full(5, np.nan), np.full(5, np.nan), failure_time=a.time)
        th_m, thd_m = a.x[:5], a.x[5:]
        length = step_length(self.bp, th_m)
        imp = foot_strike(self.bp, th_m, thd_m, 0.0)
        th_p, thd_p = swap_legs(th_m, imp.qd_plus[2:])
        nxt = step_constraints(self._model, self.design, th_p, thd_p, update)
        b = self._phase(nxt, np.concatenate([th_p, thd_p]), a.time, "mid", push)
        if b.status != Failure.OK:
            return StepResult(b.status, np.full(5, np.nan), np.full(5, np.nan), failure_time=b.time)
        self._vc = nxt
        return StepResult(Failure.OK, b.x[:5], b.x[5:], step_time=b.time, swing_time=a.time,
                          phase_b_time=b.time - a.time, step_length=length,
                          peak_torque=np.maximum(a.peak, b.peak), joint_work=math.nan,
                          positive_work=a.positive_work + b.positive_work, push_off_work=0.0)


def event_gains(plant: ZeroDynamicsPlant | ComputedTorqueHZDPlant, speed: float, h: float = 1e-3
                ) -> tuple[float, float, float]:
    """``(F_s, F_u, F_v)``: the mid-stance map's slopes about the orbit (mid-stance speed
    ``speed``) in the speed, this step's update and the previous step's, by central differences
    on ``plant`` (two steps for ``F_v``: ``s2 = F(s1(v), 0)``, ``F_v = ds2/dv - F_s ds1/dv``)."""
    a = float(plant.design.alpha[1, -1])

    def walk(s: float, updates: tuple[float, ...]) -> list[float]:
        th, thd = plant.mid_stance(s)
        out = []
        for u in updates:
            r = plant.step(th, thd, a + u, 0.0)
            if not r.ok:
                raise ValueError(f"hzd: a step next to the orbit fails ({r.status})")
            th, thd = r.th, r.thd
            out.append(r.next_speed)
        return out

    f_s = (walk(speed * (1 + h), (0.0,))[0] - walk(speed * (1 - h), (0.0,))[0]) / (2 * speed * h)
    up, down = walk(speed, (h, 0.0)), walk(speed, (-h, 0.0))
    f_u = (up[0] - down[0]) / (2 * h)
    f_v = (up[1] - down[1]) / (2 * h) - f_s * f_u
    return f_s, f_u, f_v


def orbit_speed(plant: ZeroDynamicsPlant | ComputedTorqueHZDPlant, guess: float, tol: float = 1e-10
                ) -> tuple[float, float]:
    """The plant's own periodic mid-stance speed (its sweep's discretisation; secant iterations on
    ``F(s) - s`` from ``guess``, e.g. the closed form's) and that step's time."""
    a = float(plant.design.alpha[1, -1])

    def F(s: float):
        r = plant.step(*plant.mid_stance(s), a, 0.0)
        if not r.ok:
            raise ValueError(f"hzd: the step from the orbit's speed fails ({r.status})")
        return r

    x0, x1 = guess, F(guess).next_speed
    g0, r1 = x1 - x0, F(x1)
    for _ in range(20):
        g1 = r1.next_speed - x1
        if abs(g1) < tol or g1 == g0:
            break
        x0, x1, g0 = x1, x1 - g1 * (x1 - x0) / (g1 - g0), g1
        r1 = F(x1)
    return float(x1), float(r1.step_time)
