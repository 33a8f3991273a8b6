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

from ..control.hzd import OUTPUTS, VirtualConstraints, bezier, impact_direction
from ..model.dynamics import B_THETA, stance_dynamics
from ..model.impact import foot_strike, swap_legs
from ..model.kinematics import Biped, step_length, swing_foot_height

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
        return thd[0] + thd[1] + vc._phi(th[3], 1) * thd[3]  # the phase variable's rate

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


def io_linearised_step(bp: Biped, vc: VirtualConstraints, th: np.ndarray, thd: np.ndarray,
                       kp: float = 400.0, kd: float = 40.0, t_max: float = 3.0,
                       torque_limit: float | None = None) -> HZDStep:
    """The computed-torque plant: eq. 2 under input-output linearisation of ``y`` from (th, thd)."""
    def unpack(x):
        return x[:5], x[5:]

    torques: list[float] = []
    flight = [False]
    eps = 1e-6

    def control(th, thd):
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
        return u, thdd, (Mxy @ thdd + hxy)[1]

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


def post_impact_rate(bp: Biped, vc: VirtualConstraints, thd_plus: np.ndarray) -> float:
    """``theta_dot`` of a post-impact state (on the constraints: the rates along ``dq``)."""
    th = vc.q(vc.theta_plus)
    return float(thd_plus[0] + thd_plus[1] + vc._phi(th[3], 1) * thd_plus[3])


__all__ = ["HZDStep", "zero_dynamics_step", "io_linearised_step", "on_constraints",
           "post_impact_rate", "impact_direction"]
