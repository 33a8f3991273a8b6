"""The field's step-to-step foot-placement laws, on this robot's mid-stance section (issue 32).

Both treat the robot as a linear inverted pendulum (LIP) of constant height ``z0``,
``xdd = lambda^2 x`` with ``lambda = sqrt(g / z0)``, ``x`` the centre of mass ahead of the stance foot:

- **H-LIP stepping** (Xiong and Ames, IEEE T-RO 2022, arXiv 2101.09588): the pre-impact state
  ``x = [p, v]`` steps as ``x_{k+1} = A x_k + B u_k`` (:func:`hlip_matrices`, single-support time
  ``T_S``, double-support ``T_D``), and the step length ``u = u* + K (x - x*)`` with the deadbeat
  gain ``K = [1, T_D + coth(lambda T_S) / lambda]`` (:func:`hlip_deadbeat_gain`) puts both
  eigenvalues of ``A + B K`` at zero.
- **Raibert's neutral point** (Raibert, *Legged Robots That Balance*, MIT Press 1986, ch. 2): the
  foot ``v T_S / 2`` ahead of the centre of mass at the strike, the speed-feedback term ``k (v -
  v_d)`` at zero (:func:`raibert_gain`): on the LIP it steps as H-LIP with ``K = [1, T_S / 2]``,
  whose nonzero eigenvalue is ``cosh(lambda T_S) - (lambda T_S / 2) sinh(lambda T_S)``
  (:func:`neutral_point_eigenvalue`), so it converges over steps rather than in one.
- **Capture point** (Pratt et al., Humanoids 2006; Koolen et al., IJRR 2012): the foot at the
  instantaneous capture point ``xi = p + v / omega`` predicted for the strike, minus the offset
  ``b = L* / (e^{omega T} - 1)`` that walks on with step length ``L*`` (:func:`capture_offset`;
  here ``b`` is set so that the gait's own strike gives the gait's step length, the robot not
  being a LIP).

On this robot a decision is made at mid-stance from the speed ``s`` alone, where the posture is the
gait's (``sim.step.mid_stance_state``): the centre of mass is ``p0`` ahead of the foot (fixed) and
moves at ``v0 = J |s|``. The LIP carries that to the strike, ``x = E(T1) [p0, v0]``
(:func:`lip_flow`, ``T1`` the gait's mid-stance-to-strike time), so both laws are
``u = u*(r) + k J (|s| - |r|)`` with a law's own gain ``k`` (:data:`LAWS`), ``u*(r)`` the
gait's step length scaled with the reference speed ``r`` as on the LIP's period-one orbits; ``u``
is turned into a foot placement by the landing geometry (``control.footholds``) and the push-off
stays nominal. What the robot does that a LIP does not is the disturbance both methods accept.

Where the foot placement is not theirs to choose (stepping stones) neither law has a control left;
there both take the push-off from the LIP with an impulsive transition (:func:`stone_push_off`:
the simplest walking model's push-off and collision, Kuo, J. Biomech. Eng. 124, 2002, eq. 2, on
the LIP's orbital energy ``v^2 - lambda^2 p^2``, Kajita et al., IROS 2001), the one law of the
field that regulates speed with a push-off at a given step length.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..config import ControlConfig
from ..model.kinematics import Biped, center_of_mass, coeff_jacobian
from .deadbeat import ControlBounds, Decision
from .footholds import foot_placement_for, step_length_for


def lip_flow(lam: float, t: float) -> np.ndarray:
    """The LIP's state transition ``[p, v](t) = E [p, v](0)`` over ``t`` s (``pdd = lam^2 p``)."""
    c, s = math.cosh(lam * t), math.sinh(lam * t)
    return np.array([[c, s / lam], [lam * s, c]])


def hlip_matrices(lam: float, single_support: float, double_support: float = 0.0
                  ) -> tuple[np.ndarray, np.ndarray]:
    """H-LIP's step-to-step ``x_{k+1} = A x_k + B u_k`` on the pre-impact state ``[p, v]`` (Xiong and
    Ames 2022, eq. 9): the double support moves the centre of mass at constant velocity for
    ``T_D``, the step moves the stance foot ``u`` ahead, the single support flows for ``T_S``."""
    E = lip_flow(lam, single_support)
    A = E @ np.array([[1.0, double_support], [0.0, 1.0]])
    B = E @ np.array([[-1.0], [0.0]])
    return A, B


def hlip_deadbeat_gain(lam: float, single_support: float, double_support: float = 0.0) -> np.ndarray:
    """The deadbeat gain of H-LIP stepping, ``K = [1, T_D + coth(lam T_S) / lam]`` (Xiong and Ames
    2022, section IV): ``A + B K`` nilpotent, so the LIP reaches its orbit in two steps."""
    return np.array([1.0, double_support + 1.0 / (math.tanh(lam * single_support) * lam)])


def capture_point(p: float, v: float, omega: float) -> float:
    """The instantaneous capture point ``xi = p + v / omega`` (Pratt et al. 2006, eq. 8)."""
    return p + v / omega


def capture_offset(step_length: float, omega: float, step_time: float) -> float:
    """The offset ``b`` behind the capture point that walks on with ``step_length`` every
    ``step_time`` s (Koolen et al. 2012; ``b = 0`` stops in one step)."""
    return step_length / math.expm1(omega * step_time)


@dataclass(frozen=True)
class Pendulum:
    """The LIP fitted to the robot's gait: ``height`` z0 (the centre of mass at mid-stance, m),
    ``step_time`` T_S and ``swing_time`` T1 (mid-stance to foot-strike, s) of the gait step,
    ``com_rate`` J (the centre of mass's forward velocity per rad/s of mid-stance speed, m), the
    gait's mid-stance ``speed`` (|rad/s|) and ``step_length`` (m); ``offset`` p0, the centre of
    mass ahead of the stance foot at mid-stance (m)."""

    height: float
    step_time: float
    swing_time: float
    com_rate: float
    speed: float
    step_length: float
    gravity: float = 9.81
    offset: float = 0.0

    @property
    def lam(self) -> float:
        return math.sqrt(self.gravity / self.height)


def pendulum_of(bp: Biped, step, mid_stance: tuple[np.ndarray, np.ndarray]) -> Pendulum:
    """The LIP of a gait step ``step`` (``sim.step.StepResult``, ok) that starts from
    ``mid_stance`` = (angles, rates) of the gait's mid-stance state."""
    if not step.ok:
        raise ValueError(f"the gait step fails ({step.status}); no pendulum to fit")
    th, thd = mid_stance
    q = np.concatenate([[0.0, 0.0], th])
    com_jac = np.tensordot(bp.masses / bp.masses.sum(), coeff_jacobian(bp.com_coeffs, th), axes=1)
    speed = abs(float(thd[1]))
    com = center_of_mass(bp, q)
    return Pendulum(height=float(com[1]), step_time=float(step.step_time),
                    swing_time=float(step.swing_time), com_rate=abs(float(com_jac[0] @ thd)) / speed,
                    speed=speed, step_length=float(step.step_length), gravity=bp.params.g,
                    offset=float(com[0]))


def hlip_gain(pend: Pendulum) -> float:
    """H-LIP's step length per m/s of mid-stance centre-of-mass velocity: ``K E(T1) [0, 1]``."""
    K = hlip_deadbeat_gain(pend.lam, pend.step_time)
    return float(K @ lip_flow(pend.lam, pend.swing_time)[:, 1])


def capture_gain(pend: Pendulum) -> float:
    """The capture point's: ``[1, 1/omega] E(T1) [0, 1] = e^{omega T1} / omega``."""
    return float(np.array([1.0, 1.0 / pend.lam]) @ lip_flow(pend.lam, pend.swing_time)[:, 1])


def raibert_gain(pend: Pendulum) -> float:
    """Raibert's neutral point, the foot ``v T_S / 2`` ahead at the strike: ``[1, T_S / 2] E(T1) [0, 1]``."""
    return float(np.array([1.0, pend.step_time / 2]) @ lip_flow(pend.lam, pend.swing_time)[:, 1])


def neutral_point_eigenvalue(lam: float, step_time: float) -> float:
    """The LIP's step-to-step eigenvalue under the neutral point (the other is zero): the trace of
    H-LIP's ``A + B K`` with ``K = [1, T_S / 2]``."""
    x = lam * step_time
    return math.cosh(x) - 0.5 * x * math.sinh(x)


#: law name -> its gain (m of step length per m/s of mid-stance centre-of-mass velocity)
LAWS: dict[str, Callable[[Pendulum], float]] = {"hlip": hlip_gain, "capture-point": capture_gain,
                                                "raibert": raibert_gain}


def step_length_law(pend: Pendulum, gain: float, speed: float, ref: float) -> float:
    """``u = u*(r) + k J (|s| - |r|)`` (m): the gait's step length scaled to the reference's orbit
    (a LIP's period-one step length is proportional to its mid-stance velocity) plus the law's
    correction of the mid-stance error."""
    return pend.step_length * abs(ref) / pend.speed + gain * pend.com_rate * (abs(speed) - abs(ref))


def impulsive_transition(v_minus: float, push: float, half_angle: float) -> float:
    """The centre of mass's speed after a push-off impulse ``push`` (per unit mass, m/s, along the
    trailing leg) and the plastic collision of the leading leg, legs ``2 half_angle`` apart: ``v+ =
    v- cos 2a + P sin 2a`` (Kuo 2002, eq. 2)."""
    return v_minus * math.cos(2 * half_angle) + push * math.sin(2 * half_angle)


def stone_push_off(pend: Pendulum, speed: float, ref: float, step_length: float) -> float:
    """The push-off impulse per unit mass (m/s) that brings the LIP from mid-stance speed ``speed``
    over a step of ``step_length`` m to the mid-stance speed ``ref`` (both rad/s of the robot, as
    ``J |s|`` m/s of the centre of mass at ``p0``). The strike comes with the centre of mass half
    the step length ahead (shifted by the gait's own offset), on the orbital energy ``v^2 -
    lambda^2 p^2`` of the old stance; the transition is :func:`impulsive_transition` with
    ``tan a = (L/2) / z0``; the new stance's orbital energy carries ``v+`` back to mid-stance."""
    lam2, p0 = pend.lam ** 2, pend.offset
    gait_strike = float(lip_flow(pend.lam, pend.swing_time)[0] @ [p0, pend.com_rate * pend.speed])
    p_minus = step_length / 2 + (gait_strike - pend.step_length / 2)
    v_minus = math.sqrt((pend.com_rate * speed) ** 2 + lam2 * (p_minus ** 2 - p0 ** 2))
    p_plus = p_minus - step_length
    v_plus = math.sqrt((pend.com_rate * ref) ** 2 + lam2 * max(p_plus ** 2 - p0 ** 2, 0.0))
    a = math.atan2(step_length / 2, pend.height)
    return (v_plus - v_minus * math.cos(2 * a)) / math.sin(2 * a)


@dataclass(frozen=True, eq=False)
class PeerController:
    """A foot-placement law as a closed-loop controller: ``(s, r, fixed, h) -> Decision``. The step
    length is landed by ``control.footholds.foot_placement_for`` (on a foothold ``h`` m up) and
    held in ``bounds``; the push-off is the nominal one. A fixed foot placement (stepping stones)
    is taken as it is, and the push-off is then :func:`stone_push_off`'s change from the gait's
    step, in units of ``M sqrt(g L)`` (``impulse_scale``), held in ``bounds``."""

    name: str
    pendulum: Pendulum
    gain: float
    bp: Biped
    control: ControlConfig
    bounds: ControlBounds
    push_off: float

    def __call__(self, speed: float, ref: float, fixed: float | None = None,
                 height: float = 0.0) -> Decision:
        t0 = time.perf_counter()
        lo, hi = self.bounds.foot_placement
        push_off = self.push_off
        if fixed is not None:
            a = wanted = float(fixed)
            push_off = self.stone_push_off(speed, ref, a, height)
        else:
            u = step_length_law(self.pendulum, self.gain, speed, ref)
            reach = 2 * self.bp.params.leg_length
            try:
                wanted = foot_placement_for(self.bp, self.control, min(max(u, 1e-3), 0.999 * reach), height)
            except ValueError:
                wanted = hi if u > 0 else lo
            a = min(max(wanted, lo), hi)
        return Decision(foot_placement=a, push_off=push_off, mode=self.name, iterations=0,
                        predicted_next_speed=float("nan"), analytic_foot_placement=wanted,
                        analytic_push_off=push_off, converged=True, saturated=a != wanted,
                        hit_iteration_cap=False, microseconds=(time.perf_counter() - t0) * 1e6)

    def stone_push_off(self, speed: float, ref: float, foot_placement: float, height: float = 0.0) -> float:
        """The push-off (fraction of ``M sqrt(g L)``) on a stone at ``foot_placement``: the nominal
        one plus :func:`stone_push_off`'s change from the gait's step, held in ``bounds``."""
        pend, p = self.pendulum, self.bp.params
        length = step_length_for(self.bp, self.control, foot_placement, height)
        change = (stone_push_off(pend, abs(speed), abs(ref), length)
                  - stone_push_off(pend, pend.speed, pend.speed, pend.step_length))
        lo, hi = self.bounds.push_off
        return min(max(self.push_off + change * p.total_mass / p.impulse_scale, lo), hi)

