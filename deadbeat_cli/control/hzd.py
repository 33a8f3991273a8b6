"""Hybrid zero dynamics (HZD) of the 5-link biped: virtual constraints as Bezier polynomials of a
phase variable, their invariance through the foot-strike, the zero dynamics in closed form and the
restricted Poincare map (Westervelt, Grizzle and Koditschek, IEEE TAC 48(1), 2003; Westervelt et al.,
*Feedback Control of Dynamic Bipedal Robot Locomotion*, CRC 2007, chapters 5-6).

The phase variable is the stance thigh's absolute angle ``theta = th0 + th1`` (0 at mid-stance,
falling through a step when walking forward). The four controlled coordinates of the paper's
computed torque, ``[th0, th2, th3, th4]``, are held on ``h(theta) = sum_k alpha_k b_k(s)``,
``s = (theta - theta+) / (theta- - theta+)``, degree ``M`` Bezier polynomials (:class:`VirtualConstraints`).
On the constraints the stance dynamics (eq. 2) reduce to the angular momentum about the stance foot
``sigma = I(theta) theta_dot`` (the torso row of the pinned mass matrix times the rates, as in
``model.impact.ideal_tracking_reset``) with ``sigma_dot = -m g x_com(theta)``, so
``zeta = sigma^2 / 2`` falls by ``V(theta) = int m g x_com I dtheta`` over the step
(:func:`zero_dynamics`). The HZD conditions make the impact map the constraint surface into itself:
``alpha_0`` is the relabelled ``alpha_M`` (positions) and ``alpha_1`` follows the post-impact
velocity (:func:`invariant_start`), so ``zeta+ = delta^2 zeta-`` and the Poincare map is 1-D with
eigenvalue ``delta^2``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..model.dynamics import stance_dynamics
from ..model.impact import foot_strike, swap_legs
from ..model.kinematics import Biped, center_of_mass, step_length, swing_foot_height
from .deadbeat import Decision

#: the controlled coordinates' indices in th = [th0..th4] (the paper's th_c)
OUTPUTS = (0, 2, 3, 4)


#: binomial coefficients and exponents of the Bernstein basis, by degree
_BINOMIALS = [np.array([math.comb(m, k) for k in range(m + 1)], dtype=float) for m in range(12)]
_ORDERS = [np.arange(m + 1) for m in range(12)]


def bezier(alpha: np.ndarray, s: float, order: int = 0) -> np.ndarray:
    """A Bezier polynomial's ``order``-th derivative in s (0, 1 or 2) at ``s``: ``alpha`` (n, M+1)."""
    a = np.atleast_2d(alpha)
    for _ in range(order):  # the derivative's coefficients: M (alpha_{k+1} - alpha_k)
        a = (a.shape[1] - 1) * np.diff(a, axis=1)
    m = a.shape[1] - 1
    k = _ORDERS[m]
    return a @ (_BINOMIALS[m] * s ** k * (1 - s) ** (m - k))


def knee_offset(l1: float, l2: float, knee: float, order: int = 0) -> float:
    """``phi``: the hip-to-foot line's angle beyond the thigh's for a knee bent by ``knee`` (rad),
    ``atan2(l2 sin k, l1 + l2 cos k)``, or its first or second derivative in the knee angle."""
    if order == 0:
        return math.atan2(l2 * math.sin(knee), l1 + l2 * math.cos(knee))
    n, d = l2 * (l1 * math.cos(knee) + l2), l1 * l1 + l2 * l2 + 2 * l1 * l2 * math.cos(knee)
    if order == 1:
        return n / d
    dn, dd = -l1 * l2 * math.sin(knee), -2 * l1 * l2 * math.sin(knee)
    return (dn * d - n * dd) / (d * d)


@dataclass(frozen=True)
class VirtualConstraints:
    """``[th0, th2, th3, th4] = h(theta)`` on ``theta`` in [theta-, theta+] (rad), ``alpha`` (4, M+1);
    ``theta`` the stance leg's absolute angle (its hip-to-foot line's, ``a1 + phi(th3)``), so
    ``th1 = theta - phi(th3) - th0``; ``l1``, ``l2`` the thigh's and calf's lengths (m)."""

    alpha: np.ndarray
    theta_plus: float
    theta_minus: float
    l1: float
    l2: float

    @property
    def span(self) -> float:
        return self.theta_minus - self.theta_plus

    def s(self, theta: float) -> float:
        return (theta - self.theta_plus) / self.span

    def _phi(self, knee: float, order: int = 0) -> float:
        return knee_offset(self.l1, self.l2, knee, order)

    def q(self, theta: float) -> np.ndarray:
        """The angles th (5,) on the constraints at ``theta``."""
        h = bezier(self.alpha, self.s(theta))
        return np.array([h[0], theta - self._phi(h[2]) - h[0], h[1], h[2], h[3]])

    def dq(self, theta: float) -> np.ndarray:
        """dth/dtheta (5,)."""
        h = bezier(self.alpha, self.s(theta))
        h1 = bezier(self.alpha, self.s(theta), 1) / self.span
        return np.array([h1[0], 1.0 - self._phi(h[2], 1) * h1[2] - h1[0], h1[1], h1[2], h1[3]])

    def ddq(self, theta: float) -> np.ndarray:
        """d2th/dtheta2 (5,)."""
        s = self.s(theta)
        h = bezier(self.alpha, s)
        h1 = bezier(self.alpha, s, 1) / self.span
        h2 = bezier(self.alpha, s, 2) / self.span ** 2
        th1 = -self._phi(h[2], 2) * h1[2] ** 2 - self._phi(h[2], 1) * h2[2] - h2[0]
        return np.array([h2[0], th1, h2[1], h2[2], h2[3]])

    def phase(self, th: np.ndarray) -> float:
        """``theta`` at angles th: the stance leg's absolute angle."""
        return float(th[0] + th[1] + self._phi(th[3]))

    def outputs(self, th: np.ndarray) -> np.ndarray:
        """``y = th_c - h(theta)`` (4,) at angles th: zero on the constraints."""
        th = np.asarray(th, dtype=float)
        return th[list(OUTPUTS)] - bezier(self.alpha, self.s(self.phase(th)))


def foot_momentum(bp: Biped, th: np.ndarray, thd: np.ndarray) -> float:
    """The angular momentum about the stance foot: the torso row of the pinned mass matrix (eq. 2)
    times the rates, as in ``model.impact.ideal_tracking_reset``."""
    return float(stance_dynamics(bp, th, np.zeros(5))[0][0] @ thd)


def impact_direction(bp: Biped, th_minus: np.ndarray, dq_minus: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """The foot-strike (eq. 3, no push-off) and the leg swap from ``th-`` with rates ``dq-`` per unit
    ``theta_dot-``: (th+, thd+ per unit theta_dot-); linear in the rates, so one direction does."""
    imp = foot_strike(bp, th_minus, dq_minus, 0.0)
    return swap_legs(th_minus, imp.qd_plus[2:])


def invariant_start(bp: Biped, alpha_tail: np.ndarray, theta_minus: float) -> VirtualConstraints:
    """The constraints with ``alpha_0``, ``alpha_1`` set by the HZD invariance conditions from the
    rest (``alpha_tail`` (4, M-1): alpha_2..alpha_M) and the strike angle ``theta_minus``
    (Westervelt et al. 2007, Theorem 6.2): the relabelled strike posture is the start posture, and
    the post-impact rates are tangent to the constraints there."""
    tail = np.asarray(alpha_tail, dtype=float)
    M = tail.shape[1] + 1
    p = bp.params
    probe = VirtualConstraints(np.column_stack([tail[:, :1], tail[:, :1], tail]), 0.0, 1.0, p.l1, p.l2)
    end = tail[:, -1]
    th_minus = np.array([end[0], theta_minus - probe._phi(end[2]) - end[0], end[1], end[2], end[3]])
    th_plus = swap_legs(th_minus, np.zeros(5))[0]
    theta_plus = probe.phase(th_plus)
    a0 = th_plus[list(OUTPUTS)]
    span = theta_minus - theta_plus
    h1 = M * (tail[:, -1] - tail[:, -2]) / span  # dh/dtheta at theta-
    dq_minus = np.array([h1[0], 1.0 - probe._phi(end[2], 1) * h1[2] - h1[0], h1[1], h1[2], h1[3]])
    _, w = impact_direction(bp, th_minus, dq_minus)
    dtheta = phase_rate(probe, th_plus, w)  # theta_dot+ per theta_dot-
    a1 = a0 + w[list(OUTPUTS)] / dtheta * span / M
    return VirtualConstraints(np.column_stack([a0, a1, tail]), float(theta_plus), float(theta_minus),
                              p.l1, p.l2)


@dataclass(frozen=True)
class ZeroDynamics:
    """The zero dynamics over one step at nodes ``theta`` (from theta+ to theta-): ``inertia``
    I(theta) (sigma = I theta_dot), ``drop`` V(theta) (zeta = zeta+ - V), and the impact's
    ``delta`` (sigma+ = delta sigma-)."""

    theta: np.ndarray
    inertia: np.ndarray
    drop: np.ndarray
    delta: float

    @property
    def eigenvalue(self) -> float:
        """The restricted Poincare map's slope in zeta (and in any section's zeta): ``delta^2``."""
        return self.delta ** 2

    def fixed_point(self) -> float:
        """``zeta-`` of the periodic orbit: ``zeta- = delta^2 zeta- - V(theta-)`` (nan if none)."""
        z = -self.drop[-1] / (1.0 - self.delta ** 2)
        return z if z > 0 else math.nan

    def zeta(self, zeta_minus: float) -> np.ndarray:
        """zeta along the step of the orbit through ``zeta_minus`` at the previous strike."""
        return self.delta ** 2 * zeta_minus - self.drop

    def rate(self, zeta: np.ndarray) -> np.ndarray:
        """theta_dot at the nodes (walking forward: negative)."""
        return -np.sqrt(np.maximum(2 * zeta, 0.0)) / self.inertia


def zero_dynamics(bp: Biped, vc: VirtualConstraints, nodes: int = 61) -> ZeroDynamics:
    """I(theta), V(theta) by the trapezoid rule on Chebyshev-spaced nodes, and delta (push-off 0)."""
    k = np.arange(nodes)
    theta = vc.theta_plus + vc.span * 0.5 * (1 - np.cos(np.pi * k / (nodes - 1)))
    inertia = np.empty(nodes)
    force = np.empty(nodes)
    m = bp.masses.sum()
    for i, t in enumerate(theta):
        th = vc.q(t)
        Mth = stance_dynamics(bp, th, np.zeros(5))[0]
        inertia[i] = Mth[0] @ vc.dq(t)
        force[i] = m * bp.params.g * center_of_mass(bp, np.concatenate([[0.0, 0.0], th]))[0] * inertia[i]
    drop = np.concatenate([[0.0], np.cumsum(0.5 * (force[1:] + force[:-1]) * np.diff(theta))])
    th_minus, dq_minus = vc.q(vc.theta_minus), vc.dq(vc.theta_minus)
    th_plus, w = impact_direction(bp, th_minus, dq_minus)
    sigma_plus = foot_momentum(bp, th_plus, w)  # per unit theta_dot-
    delta = sigma_plus / inertia[-1]
    return ZeroDynamics(theta, inertia, drop, float(delta))


def mid_stance_phase(vc: VirtualConstraints) -> float:
    """``theta`` at mid-stance (``th0 + th1 = 0``: the stance thigh vertical), by bisection."""
    def g(t: float) -> float:
        th = vc.q(t)
        return th[0] + th[1]

    lo, hi = vc.theta_minus, vc.theta_plus
    if g(lo) * g(hi) > 0:
        raise ValueError("the stance thigh is never vertical on these constraints")
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if g(mid) * g(lo) > 0 else (lo, mid)
    return 0.5 * (lo + hi)


@dataclass(frozen=True)
class Orbit:
    """The periodic orbit of the constraints: per node the rates, the joints' torques (4,) and the
    stance foot's ground force (2,); the step's time, length and mid-stance speed."""

    zd: ZeroDynamics
    theta_dot: np.ndarray
    torque: np.ndarray
    ground_force: np.ndarray
    swing_height: np.ndarray
    step_time: float
    step_length: float
    mid_stance_speed: float

    @property
    def speed(self) -> float:
        """Average forward speed (m/s)."""
        return self.step_length / self.step_time


def orbit(bp: Biped, vc: VirtualConstraints, nodes: int = 61) -> Orbit | None:
    """The periodic orbit on ``vc`` (None where the zero dynamics have no fixed point)."""
    zd = zero_dynamics(bp, vc, nodes)
    zm = zd.fixed_point()
    if not math.isfinite(zm) or np.any(zd.zeta(zm) <= 0):
        return None
    td = zd.rate(zd.zeta(zm))
    torque = np.empty((nodes, 4))
    force = np.empty((nodes, 2))
    height = np.empty(nodes)
    for i, t in enumerate(zd.theta):
        th, dq, ddq = vc.q(t), vc.dq(t), vc.ddq(t)
        thd = dq * td[i]
        Mth, hth, Mxy, hxy = stance_dynamics(bp, th, thd)
        # the unactuated torso row fixes theta_ddot; then the four torques (eq. 2, B = [0; I4])
        tdd = -(hth[0] + Mth[0] @ ddq * td[i] ** 2) / (Mth[0] @ dq)
        thdd = ddq * td[i] ** 2 + dq * tdd
        torque[i] = (Mth @ thdd + hth)[1:]
        force[i] = Mxy @ thdd + hxy
        height[i] = swing_foot_height(bp, th)
    dt = np.abs(np.diff(zd.theta)) * 0.5 * (1 / np.abs(td[1:]) + 1 / np.abs(td[:-1]))
    # mid-stance (th0 + th1 = 0, the map's section): th1_dot = theta_dot dth1/dtheta there
    tm = mid_stance_phase(vc)
    zeta0 = float(np.interp(tm, zd.theta[::-1], zd.zeta(zm)[::-1]))
    inertia0 = foot_momentum(bp, vc.q(tm), vc.dq(tm))
    mid = -math.sqrt(2 * zeta0) / inertia0 * vc.dq(tm)[1]
    return Orbit(zd, td, torque, force, height, float(dt.sum()), step_length(bp, vc.q(vc.theta_minus)),
                 float(mid))


def landing_phase(bp: Biped, end: np.ndarray, guess: float, tol: float = 1e-12) -> float:
    """``theta-`` at which the final posture ``end`` ([th0, th2, th3, th4] = alpha_M) puts the swing
    foot on the ground (Newton's method on the swing foot's height, from ``guess``)."""
    p = bp.params
    phi = knee_offset(p.l1, p.l2, end[2])

    def height(t: float) -> float:
        return swing_foot_height(bp, np.array([end[0], t - phi - end[0], end[1], end[2], end[3]]))

    t = guess
    for _ in range(50):
        f, df = height(t), (height(t + 1e-7) - height(t - 1e-7)) / 2e-7
        t -= f / df
        if abs(f) < tol:
            return float(t)
    raise ValueError("no strike angle lands the swing foot for this final posture")


def step_constraints(bp: Biped, design: VirtualConstraints, th_plus: np.ndarray, thd_plus: np.ndarray,
                     update: float = 0.0) -> VirtualConstraints:
    """The constraints of the step starting at (th+, thd+): ``alpha_0``, ``alpha_1`` from that
    state (its posture and the direction of its rates, so ``y = y_dot = 0`` there: the velocity
    matching of the HZD literature, exact invariance on the designed orbit), the designed
    ``alpha_2..alpha_M`` with the final swing-thigh angle (the step length's coefficient, and the
    one before it) moved by ``update``, and ``theta-`` where that final posture lands the foot."""
    alpha = np.array(design.alpha, dtype=float)
    alpha[1, -2:] += update
    M = alpha.shape[1] - 1
    p = bp.params
    probe = VirtualConstraints(alpha, design.theta_plus, design.theta_minus, p.l1, p.l2)
    theta_plus = probe.phase(th_plus)
    theta_minus = landing_phase(bp, alpha[:, -1], design.theta_minus) if update else design.theta_minus
    rate = phase_rate(probe, th_plus, thd_plus)
    alpha[:, 0] = np.asarray(th_plus)[list(OUTPUTS)]
    alpha[:, 1] = alpha[:, 0] + np.asarray(thd_plus)[list(OUTPUTS)] / rate * (theta_minus - theta_plus) / M
    return VirtualConstraints(alpha, float(theta_plus), float(theta_minus), p.l1, p.l2)


def restricted_map(bp: Biped, vc: VirtualConstraints, rate: float, nodes: int = 61
                   ) -> tuple[np.ndarray, np.ndarray] | None:
    """The ideal plant's step in closed form from the start of ``vc`` at phase rate ``rate``: the
    next post-impact (th+, thd+), or None where the zero dynamics stop short of the strike."""
    zd = zero_dynamics(bp, vc, nodes)
    zeta = 0.5 * (zd.inertia[0] * rate) ** 2 - zd.drop
    if np.any(zeta <= 0):
        return None
    rate_minus = -math.sqrt(2 * zeta[-1]) / zd.inertia[-1]
    th_plus, w = impact_direction(bp, vc.q(vc.theta_minus), vc.dq(vc.theta_minus))
    return th_plus, w * rate_minus


def phase_rate(vc: VirtualConstraints, th: np.ndarray, thd: np.ndarray) -> float:
    """The phase variable's rate at (th, thd)."""
    return float(thd[0] + thd[1] + vc._phi(th[3], 1) * thd[3])


def event_update(bp: Biped, design: VirtualConstraints, th_plus: np.ndarray, thd_plus: np.ndarray,
                 target: float, limit: float = 0.2, h: float = 1e-4) -> float:
    """The event-based update at a post-impact state (Hamed and Grizzle, IEEE T-RO 2014:
    ``alpha = alpha* + K (x - x*)``, here with ``K`` deadbeat): the change of the final swing-thigh
    angle that brings the next post-impact phase rate to ``target`` on the restricted Poincare map
    linearised in the update at this state (one Newton step, ``|update| <= limit``). A gain fixed
    about the orbit would not do: the previous step's update sets this step's start posture, a
    second state the 1-D map about the orbit does not see."""
    x = phase_rate(design, th_plus, thd_plus)

    def P(u: float) -> float:
        out = restricted_map(bp, step_constraints(bp, design, th_plus, thd_plus, u), x)
        return math.nan if out is None else phase_rate(design, *out)

    p0, slope = P(0.0), (P(h) - P(-h)) / (2 * h)
    if not (math.isfinite(p0) and math.isfinite(slope)) or slope == 0:
        return 0.0
    return float(np.clip((target - p0) / slope, -limit, limit))


def event_deadbeat_gains(f_s: float, f_u: float, f_v: float) -> tuple[float, float]:
    """Deadbeat gains of the update on the mid-stance map linearised about the orbit,
    ``e' = F_s e + F_u u + F_v u_prev``: an update decided at mid-stance moves the next step's
    final posture, so it acts mostly one step later (``F_v``, the step length at the strike after
    next) and a little on the next mid-stance (``F_u``, through the first half of that step). On
    the state ``x = [e, u_prev]``, ``A = [[F_s, F_v], [0, 0]]``, ``B = [F_u, 1]``; Ackermann's
    formula for both eigenvalues at zero, ``K = -[0 1] [B AB]^-1 A^2``: back on the orbit in two
    steps at first order."""
    A = np.array([[f_s, f_v], [0.0, 0.0]])
    B = np.array([f_u, 1.0])
    K = -np.array([0.0, 1.0]) @ np.linalg.solve(np.column_stack([B, A @ B]), A @ A)
    return float(K[0]), float(K[1])


@dataclass
class EventUpdate:
    """The ``hzd`` controller: the event-based update decided at mid-stance from the measured speed
    (Hamed and Grizzle 2014, ``alpha = alpha* + K (x - x*)``), aimed at the reference ``r`` (on the
    HZD orbit's own speeds: ``speed`` is its mid-stance speed). The decision is the final
    swing-thigh angle of the step after the next foot-strike (``foot_placement``), the push-off
    zero: ``u = u_r + k_speed (s - r) + k_previous (u_prev - u_r)`` within ``limit`` rad, the
    gains of :func:`event_deadbeat_gains` about the update ``u_r = hold (r - s*)`` that makes ``r``
    periodic on the linearised map (:meth:`from_slopes`)."""

    speed: float
    final_swing_thigh: float
    k_speed: float
    k_previous: float
    hold: float = 0.0
    limit: float = 0.2
    previous: float = 0.0

    @classmethod
    def from_slopes(cls, speed: float, final_swing_thigh: float, f_s: float, f_u: float, f_v: float,
                    limit: float = 0.2) -> EventUpdate:
        """From the mid-stance map's slopes about the orbit (``sim.hzd.event_gains``): the deadbeat
        gains, and ``hold = (1 - F_s) / (F_u + F_v)``, the fixed point's shift per update."""
        ks, kp = event_deadbeat_gains(f_s, f_u, f_v)
        return cls(speed, final_swing_thigh, ks, kp, (1.0 - f_s) / (f_u + f_v), limit)

    def reset(self) -> None:
        self.previous = 0.0

    def __call__(self, speed: float, ref: float, fixed: float | None = None, height: float = 0.0):
        if fixed is not None or height != 0.0:
            raise ValueError("hzd: no foothold law (its foot placement is its final swing-thigh "
                             "angle, not a landing point); walk it on flat ground without stones")
        t0 = time.perf_counter()
        hold = self.hold * (ref - self.speed)
        want = hold + self.k_speed * (speed - ref) + self.k_previous * (self.previous - hold)
        u = float(np.clip(want, -self.limit, self.limit))
        self.previous = u
        a = self.final_swing_thigh + u
        return Decision(foot_placement=a, push_off=0.0, mode="hzd", iterations=0,
                        predicted_next_speed=float("nan"),
                        analytic_foot_placement=self.final_swing_thigh + want,
                        analytic_push_off=0.0, converged=True, saturated=u != want,
                        hit_iteration_cap=False, microseconds=(time.perf_counter() - t0) * 1e6)
