"""One step, mid-stance to mid-stance (paper 2.3), with foot-strike, push-off and failure detection.

mid-stance (th0 + th1 = 0) -> phase A (quintic to [0, alpha, 0, 0]) -> foot-strike (eq. 3, push-off
at the trailing foot) -> leg swap -> [ideal tracking: impulsive reset of the actuated rates] ->
phase B (quintic to [0, 0, 0, -0.5]) -> next mid-stance.

Two integrations of the stance phases are offered: ``full`` (the 10 states of eq. 2 under the torques
of eq. 7) and ``reduced`` (eq. 8 alone: ``th1`` and its rate, the controlled coordinates read off
their references). The reduced one is exact when the controlled coordinates start on their
references, which ``tracking: ideal`` guarantees after each foot-strike.

Footholds with heights (``dh``, the next foothold's height over the stance foot): the ground under the
swing foot is two treads, the stance foot's (level 0) up to a riser ``StepSettings.riser`` ahead of the
stance foot and the next foothold's (level ``dh``) beyond it (``TERRAIN_EVENTS``). The dynamics do not
depend on the ground; only the strike and the stubbing guards do. ``dh = 0`` keeps the flat-ground
guards of ``PHASE_EVENTS`` exactly.

Events are located by ``solve_ivp``'s sign-change detection, which only sees a sign change at the
integrator's step boundaries; ``simulation.max_step`` caps the step (2 ms by default) so that the
few-millisecond swing-foot dips near the edge of the valid region are not stepped over.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Literal

import numpy as np
from scipy.integrate import solve_ivp

from ..config import AUTO, Config, HardwareConfig, MujocoConfig
from ..control.computed_torque import (
    CONTROLLED,
    closed_loop_acceleration,
    outer_loop,
    prescribed_torques,
    reduced_acceleration,
)
from ..control.reference import QuinticReference, phase_a_target, phase_b_target
from ..model.dynamics import stance_dynamics
from ..model.impact import foot_strike, ideal_tracking_reset, impulsive_work, swap_legs
from ..model.kinematics import Biped, point, swing_foot_height
from ..model.params import BipedParams


class Failure(IntEnum):
    """Outcome codes of one step; 0 is success. Stored as ints in datasets."""

    OK = 0
    STUBBING = 1
    SWING_TOO_SHORT = 2
    FELL_BACKWARD = 3
    HIP_BELOW_GROUND = 4
    FLIGHT = 5
    TIMEOUT = 6
    #: the stance foot slid: on MuJoCo more than ``mujoco.max_slip``; on the rigid plants its ground
    #: force (or the foot-strike's impulse) left the friction cone of ``simulation.friction``
    SLIP = 7

    @property
    def label(self) -> str:
        return self.name.lower()


FAILURE_NAMES = {int(f): f.label for f in Failure}

#: failure conditions checked, in this order, at the first instant of each phase (mid-stance, and
#: right after the foot-strike and leg swap): ``direction * g >= 0`` means the event's condition
#: already holds (th1dot >= 0, hip height <= 0, vertical ground force <= 0). The swing-foot height is
#: not among them: it is zero by construction right after the foot-strike.
START_GUARDS = ("fell_backward", "hip_below_ground", "flight", "slip")

#: the guards of a stance phase (event functions of the state) and the sign change that fires each
#: (scipy's ``direction``: -1 falling through zero, +1 rising): swing-foot height, th1dot, hip
#: height, vertical ground force (eq. 1) and th0 + th1. Both backends evaluate these five.
GUARD_DIRECTIONS = {"swing_foot_height": -1, "stance_rate": +1, "hip_height": -1,
                    "ground_force": -1, "stance_thigh_angle": -1, "friction_cone": -1}
#: each phase's terminal events, outcome -> guard; the first is the phase's goal, any other ends
#: the step as the failure of its name (a swing-foot touchdown in phase B is a stub)
PHASE_EVENTS = {
    "A": {"touchdown": "swing_foot_height", "fell_backward": "stance_rate",
          "hip_below_ground": "hip_height", "flight": "ground_force", "slip": "friction_cone"},
    "B": {"mid_stance": "stance_thigh_angle", "stubbing": "swing_foot_height",
          "fell_backward": "stance_rate", "hip_below_ground": "hip_height", "flight": "ground_force",
          "slip": "friction_cone"},
}
#: the two treads' guards at a foothold height ``dh != 0``: the swing foot entering the solid under
#: the tread behind the riser, ``max(y_C2 - level_behind, x_C2 - riser)``, or ahead of it,
#: ``max(y_C2 - level_ahead, riser - x_C2)``, falls through 0 (either guard is continuous; its kink
#: is the riser's edge). Phase A: treads at 0 and ``dh``, riser at ``StepSettings.riser``; phase B
#: (after the swap, the new stance foot at the origin): treads at ``-dh`` and 0, riser at ``riser -
#: step length``. Entering the tread ahead in phase A from above is the foot-strike, through the
#: riser's face a stub; any other entry is a stub.
TERRAIN_GUARDS = ("tread_behind", "tread_ahead")
GUARD_DIRECTIONS.update({g: -1 for g in TERRAIN_GUARDS})
TERRAIN_EVENTS = {
    "A": {"touchdown": "tread_ahead", "stubbing": "tread_behind", "fell_backward": "stance_rate",
          "hip_below_ground": "hip_height", "flight": "ground_force", "slip": "friction_cone"},
    "B": {"mid_stance": "stance_thigh_angle", "stubbing": "tread_behind", "stubbing_ahead": "tread_ahead",
          "fell_backward": "stance_rate", "hip_below_ground": "hip_height", "flight": "ground_force",
          "slip": "friction_cone"},
}


@dataclass(frozen=True)
class StepSettings:
    """Everything one step needs besides the state and the two controls."""

    kp: float
    kd: float
    tracking: Literal["ideal", "computed-torque"]
    target_a: np.ndarray  # [torso, (alpha), stance knee, swing knee]; index 1 replaced by alpha
    target_b: np.ndarray
    duration_a: float
    duration_b: float
    method: str
    rtol: float
    atol: float
    max_step: float
    max_phase_time: float
    min_swing_time: float
    impulse_scale: float
    simulator: str = "reference"
    #: the ``mujoco:`` section (MuJoCo's contact model and clocks), read by that backend only
    contact: MujocoConfig = MujocoConfig()
    #: the ``hardware:`` section (sensors, latency, motors), read by MuJoCo's loop and the compiled
    #: plant's (``sim.fast.hwloop``)
    hardware: HardwareConfig = HardwareConfig()
    #: ``simulation.friction`` (inf: no friction cone, the pinned stance foot)
    friction: float = math.inf
    #: ``simulation.max_slip`` (m; None: the foot does not slide, a force off the cone is ``slip``)
    max_slip: float | None = None
    matched: bool = True  # control.reference_start: matched (each quintic starts at the rates)
    torque_limit: float = math.inf  # control.torque_limit (N m); the computed torques saturate
    #: the riser between the stance foot's tread and the next foothold's, m ahead of the stance
    #: foot (only a step with ``dh != 0`` sees it); from a config, half the flat-ground step length
    #: ``L sin(alpha)`` of the nominal foot placement (the middle of the sampled box if ``auto``)
    riser: float = 0.5 * 2.0 * math.sin(0.375)

    @classmethod
    def from_config(cls, cfg: Config) -> StepSettings:
        p = BipedParams.from_config(cfg.model)
        s = cfg.simulation
        return cls(
            kp=cfg.control.kp, kd=cfg.control.kd_value, tracking=cfg.control.tracking,
            target_a=phase_a_target(cfg.control, 0.0), target_b=phase_b_target(cfg.control),
            duration_a=cfg.control.phase_a.duration, duration_b=cfg.control.phase_b.duration,
            method=s.method, rtol=s.rtol, atol=s.atol, max_step=s.max_step,
            max_phase_time=s.max_phase_time, min_swing_time=s.min_swing_time,
            impulse_scale=p.impulse_scale, simulator=s.simulator,
            matched=cfg.control.reference_start == "matched",
            torque_limit=math.inf if cfg.control.torque_limit is None else cfg.control.torque_limit,
            contact=cfg.mujoco, hardware=cfg.hardware, riser=_riser(cfg, p),
            friction=math.inf if s.friction is None else s.friction, max_slip=s.max_slip,
        )


def _riser(cfg: Config, p: BipedParams) -> float:
    """``simulation.riser``, or (auto) half the flat-ground step length ``2 L sin(alpha)`` at the
    nominal foot placement (m)."""
    if cfg.simulation.riser != AUTO:
        return float(cfg.simulation.riser)
    alpha = cfg.nominal.foot_placement
    if not isinstance(alpha, (int, float)):
        alpha = 0.5 * sum(cfg.sample.foot_placement)
    return p.leg_length * math.sin(float(alpha))


@dataclass(frozen=True)
class Trajectory:
    """Dense samples of one step: time (s), angles and rates (n, 5), torques (n, 4), phase (0 A, 1 B).

    Angles are in each phase's own labelling (legs swap at foot-strike). ``stance_x`` is the
    horizontal position of the current stance foot in the world (it jumps by the step length).
    """

    t: np.ndarray
    th: np.ndarray
    thd: np.ndarray
    torque: np.ndarray
    phase: np.ndarray
    stance_x: np.ndarray


@dataclass(frozen=True)
class StepResult:
    """What one step gives: its status, the next mid-stance state and the step's metrics."""

    failure: Failure
    th: np.ndarray  # next mid-stance angles (NaN if failed)
    thd: np.ndarray  # next mid-stance rates (NaN if failed)
    step_time: float = math.nan
    swing_time: float = math.nan  # phase A duration, mid-stance to foot-strike
    phase_b_time: float = math.nan
    step_length: float = math.nan
    impact_impulse: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    push_off_impulse: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    failure_time: float = math.nan
    trajectory: Trajectory | None = None
    #: peak |torque| of each actuated joint over the step (N m; the impulsive reset of ideal
    #: tracking has none) and the joints' net work (J, continuous plus that reset's impulses)
    peak_torque: np.ndarray = field(default_factory=lambda: np.full(4, np.nan))
    joint_work: float = math.nan
    #: the joints' positive work and the push-off impulse's work (J): the compiled backend with
    #: ``work=True`` settings only (``sim.fast.PushedSteps``); NaN otherwise
    positive_work: float = math.nan
    push_off_work: float = math.nan
    #: with a robot's sensing (``hardware:``): the controller's estimate of the next mid-stance
    #: state (th 5, thd 5), what it decides the next step on; None where it reads the true state
    sensed: np.ndarray | None = None
    #: the sensing and actuation layer's state at the step's end (its filters, delay line and
    #: motors), which the next step starts from (``scenarios.loop``); None without one
    carry: np.ndarray | None = None

    @property
    def ok(self) -> bool:
        return self.failure == Failure.OK

    @property
    def status(self) -> str:
        return self.failure.label

    @property
    def next_speed(self) -> float:
        """Next mid-stance speed th1dot (rad/s); NaN if the step failed."""
        return float(self.thd[1]) if self.ok else math.nan


def mid_stance_state(settings: StepSettings, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """The mid-stance state of the 1-D map: controlled coordinates on target, ``th1 = -th0``."""
    tb = settings.target_b
    th = np.array([tb[0], -tb[0], tb[1], tb[2], tb[3]], dtype=float)
    thd = np.array([0.0, speed, 0.0, 0.0, 0.0])
    return th, thd


# ----------------------------------------------------------------------------------------------
# one stance phase

@dataclass(frozen=True)
class _PhaseOutcome:
    event: str  # name of the terminal event, or "timeout"
    t: float
    th: np.ndarray
    thd: np.ndarray
    sol: object
    peak_torque: np.ndarray = field(default_factory=lambda: np.full(4, np.nan))
    work: float = math.nan


def _check_finite(name: str, x: np.ndarray | float) -> None:
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} must be finite, got {x!r}")


def _run_phase(bp: Biped, st: StepSettings, th0: np.ndarray, thd0: np.ndarray, target: np.ndarray,
               duration: float, integration: str, events: dict[str, tuple[Callable, int]],
               dense: bool) -> _PhaseOutcome:
    """Integrate one stance phase from (th0, thd0) until a terminal event or the time limit.

    ``events`` maps a name to ``(g(th, thd, thdd) -> float, direction)``.
    """
    ref = QuinticReference(start=th0[CONTROLLED].copy(), end=np.asarray(target, float),
                           duration=duration,
                           start_rate=thd0[CONTROLLED].copy() if st.matched else None)
    kp, kd = st.kp, st.kd

    if integration == "reduced":
        def unpack(t: float, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            r, rd, rdd = ref(t)
            th = np.empty(5)
            thd = np.empty(5)
            th[CONTROLLED], thd[CONTROLLED] = r, rd
            th[1], thd[1] = y[0], y[1]
            Mth, h, Mxy, hxy = stance_dynamics(bp, th, thd)
            thdd = np.empty(5)
            thdd[CONTROLLED] = rdd
            thdd[1] = reduced_acceleration(Mth, h, rdd)
            return th, thd, thdd

        def rhs(t: float, y: np.ndarray) -> np.ndarray:
            return np.array([y[1], unpack(t, y)[2][1]])

        y0 = np.array([th0[1], thd0[1]])
    else:
        def unpack(t: float, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            th, thd = y[:5], y[5:]
            v = outer_loop(ref(t), th, thd, kp, kd)
            thdd, _ = closed_loop_acceleration(bp, th, thd, v, st.torque_limit)
            return th, thd, thdd

        def rhs(t: float, y: np.ndarray) -> np.ndarray:
            return np.concatenate([y[5:], unpack(t, y)[2]])

        y0 = np.concatenate([th0, thd0])

    names = list(events)

    def make_event(name: str) -> Callable:
        g, direction = events[name]

        def ev(t: float, y: np.ndarray) -> float:
            return g(*unpack(t, y))

        ev.terminal = True
        ev.direction = direction
        return ev

    # a failure condition that already holds at the phase start is a failure (no sign change to see)
    start = unpack(0.0, y0)
    for name in START_GUARDS:
        if name in events:
            g, direction = events[name]
            if direction * g(*start) >= 0.0:
                return _PhaseOutcome(name, 0.0, start[0].copy(), start[1].copy(), None)
    ev_funcs = [make_event(n) for n in names]
    sol = solve_ivp(rhs, (0.0, st.max_phase_time), y0, method=st.method, rtol=st.rtol,
                    atol=st.atol, max_step=st.max_step, events=ev_funcs, dense_output=dense)
    hit = [(sol.t_events[i][0], i) for i in range(len(names)) if len(sol.t_events[i])]
    peak, work = _torque_profile(bp, unpack, sol.t, sol.y)
    if hit:
        t_ev, i = min(hit)
        y_ev = sol.y_events[i][0]
        th, thd, _ = unpack(t_ev, y_ev)
        return _PhaseOutcome(names[i], float(t_ev), th.copy(), thd.copy(), (sol, unpack), peak, work)
    th, thd, _ = unpack(sol.t[-1], sol.y[:, -1])
    return _PhaseOutcome("timeout", float(sol.t[-1]), th.copy(), thd.copy(), (sol, unpack), peak,
                         work)


def _torque_profile(bp: Biped, unpack: Callable, ts: np.ndarray, ys: np.ndarray
                    ) -> tuple[np.ndarray, float]:
    """Peak |torque| of each actuated joint (N m) and the joints' work (J, trapezoid) over the
    integrator's points of one phase (eq. 2 rows 1-4)."""
    tau = np.empty((len(ts), 4))
    rates = np.empty((len(ts), 4))
    for k, t in enumerate(ts):
        th, thd, thdd = unpack(t, ys[:, k])
        Mth, h, _, _ = stance_dynamics(bp, th, thd)
        tau[k] = prescribed_torques(Mth, h, thdd)
        rates[k] = thd[1:]
    power = np.sum(tau * rates, axis=1)
    return np.max(np.abs(tau), axis=0), float(np.sum(0.5 * np.diff(ts) * (power[1:] + power[:-1])))


def _ground_force_y(bp: Biped) -> Callable:
    def g(th: np.ndarray, thd: np.ndarray, thdd: np.ndarray) -> float:
        _, _, Mxy, hxy = stance_dynamics(bp, th, thd)
        return float(Mxy[1] @ thdd + hxy[1])
    return g


def _friction_cone(bp: Biped, friction: float) -> Callable:
    """``mu F_y - |F_x|`` of the stance foot's ground force (eq. 1): below zero it slides; a
    constant 1 without a cone (``friction`` inf, the pinned foot)."""
    if friction == math.inf:
        return lambda th, thd, thdd: 1.0

    def g(th: np.ndarray, thd: np.ndarray, thdd: np.ndarray) -> float:
        _, _, Mxy, hxy = stance_dynamics(bp, th, thd)
        f = Mxy @ thdd + hxy
        return float(friction * f[1] - abs(f[0]))
    return g


def _hip_height(bp: Biped) -> Callable:
    def g(th: np.ndarray, thd: np.ndarray, thdd: np.ndarray) -> float:
        return float(point(bp, np.concatenate([[0.0, 0.0], th]), "hip")[1])
    return g


def _swing_height(bp: Biped) -> Callable:
    def g(th: np.ndarray, thd: np.ndarray, thdd: np.ndarray) -> float:
        return swing_foot_height(bp, th)
    return g


def _tread(bp: Biped, level: float, riser: float, ahead: bool) -> Callable:
    """The guard of the solid under one tread (``TERRAIN_EVENTS``): <= 0 inside."""
    def g(th: np.ndarray, thd: np.ndarray, thdd: np.ndarray) -> float:
        x, y = point(bp, np.concatenate([[0.0, 0.0], th]), "swing_foot")
        return float(max(y - level, riser - x) if ahead else max(y - level, x - riser))
    return g


def _stance_rate(th: np.ndarray, thd: np.ndarray, thdd: np.ndarray) -> float:
    return float(thd[1])


def _stance_thigh_angle(th: np.ndarray, thd: np.ndarray, thdd: np.ndarray) -> float:
    return float(th[0] + th[1])


def _sample_phase(bp: Biped, outcome: _PhaseOutcome, t_offset: float, stance_x: float,
                  phase: int, n: int) -> dict[str, np.ndarray]:
    sol, unpack = outcome.sol
    ts = np.linspace(0.0, outcome.t, max(n, 2))
    ths, thds, us = [], [], []
    for t in ts:
        th, thd, thdd = unpack(t, sol.sol(t))
        Mth, h, _, _ = stance_dynamics(bp, th, thd)
        ths.append(th)
        thds.append(thd)
        us.append(prescribed_torques(Mth, h, thdd))
    return {"t": ts + t_offset, "th": np.array(ths), "thd": np.array(thds),
            "torque": np.array(us), "phase": np.full(len(ts), phase),
            "stance_x": np.full(len(ts), stance_x)}


def _fail(failure: Failure, t: float, **kw: object) -> StepResult:
    nan5 = np.full(5, np.nan)
    return StepResult(failure=failure, th=nan5, thd=nan5.copy(), failure_time=t, **kw)


#: the failure that each terminal event other than a phase's goal stands for (both backends)
EVENT_FAILURE = {
    "fell_backward": Failure.FELL_BACKWARD,
    "hip_below_ground": Failure.HIP_BELOW_GROUND,
    "flight": Failure.FLIGHT,
    "slip": Failure.SLIP,
    "stubbing": Failure.STUBBING,
    "stubbing_ahead": Failure.STUBBING,
    "timeout": Failure.TIMEOUT,
}


def simulate_step(bp: Biped, st: StepSettings, th: np.ndarray, thd: np.ndarray,
                  foot_placement: float, push_off: float, *,
                  integration: Literal["auto", "full", "reduced"] = "auto",
                  dense: bool = False, samples_per_phase: int = 120, dh: float = 0.0) -> StepResult:
    """One step of the Poincare map (eq. 9) from the mid-stance state (th, thd).

    ``foot_placement`` is alpha (rad), ``push_off`` the fraction of M sqrt(g L), ``dh`` the next
    foothold's height over the stance foot (m; the treads of ``TERRAIN_EVENTS``). ``integration``
    ``auto`` picks ``reduced`` under ideal tracking when the actuated rates start on their
    references (zero), else ``full``.
    """
    th = np.asarray(th, dtype=float)
    thd = np.asarray(thd, dtype=float)
    _check_finite("mid-stance angles", th)
    _check_finite("mid-stance rates", thd)
    _check_finite("foot_placement", foot_placement)
    _check_finite("push_off", push_off)
    _check_finite("dh", dh)
    dh = float(dh)

    def on_reference(rates: np.ndarray) -> bool:
        """Eq. 8 alone is exact: ideal tracking, unlimited torques, actuated rates at zero."""
        return (st.tracking == "ideal" and st.torque_limit == math.inf
                and not np.any(rates[CONTROLLED] != 0.0))

    if integration == "reduced" and not on_reference(thd):
        raise ValueError("reduced integration (eq. 8 alone) needs tracking: ideal, unlimited "
                         "torques and the actuated rates on their references (zero) at mid-stance")

    def pick(rates: np.ndarray) -> str:
        if integration != "auto":
            return integration
        return "reduced" if on_reference(rates) else "full"

    guards = {"swing_foot_height": _swing_height(bp), "stance_rate": _stance_rate,
              "hip_height": _hip_height(bp), "ground_force": _ground_force_y(bp),
              "stance_thigh_angle": _stance_thigh_angle, "friction_cone": _friction_cone(bp, st.friction)}

    def events(phase: str) -> dict[str, tuple[Callable, int]]:
        table = PHASE_EVENTS if dh == 0.0 else TERRAIN_EVENTS
        return {name: (guards[g], GUARD_DIRECTIONS[g]) for name, g in table[phase].items()}

    # ---- phase A: mid-stance -> foot-strike
    tgt_a = st.target_a.copy()
    tgt_a[1] = foot_placement
    guards["tread_behind"] = _tread(bp, 0.0, st.riser, False)
    guards["tread_ahead"] = _tread(bp, dh, st.riser, True)
    a = _run_phase(bp, st, th, thd, tgt_a, st.duration_a, pick(thd), events("A"), dense)
    if a.event != "touchdown":
        return _fail(EVENT_FAILURE[a.event], a.t)
    foot = point(bp, np.concatenate([[0.0, 0.0], a.th]), "swing_foot")
    if dh != 0.0 and foot[1] - dh < st.riser - foot[0]:  # into the riser's face, not onto the tread
        return _fail(Failure.STUBBING, a.t)
    if foot[0] <= 0.0:
        return _fail(Failure.STUBBING, a.t)
    if a.t < st.min_swing_time:
        return _fail(Failure.SWING_TOO_SHORT, a.t, swing_time=a.t)
    # ---- foot-strike with push-off (eq. 3), then leg swap
    imp = foot_strike(bp, a.th, a.thd, push_off * st.impulse_scale)
    if imp.contact_impulse[1] <= 0.0:  # the ground would have to pull the new stance foot
        return _fail(Failure.FLIGHT, a.t, swing_time=a.t)
    if abs(imp.contact_impulse[0]) > st.friction * imp.contact_impulse[1]:  # the landing foot slides
        return _fail(Failure.SLIP, a.t, swing_time=a.t)
    th_b, thd_b = swap_legs(a.th, imp.qd_plus[2:])
    reset_work = 0.0
    if st.tracking == "ideal":
        before = thd_b
        thd_b = ideal_tracking_reset(bp, th_b, thd_b, np.zeros(4))
        reset_work = impulsive_work(stance_dynamics(bp, th_b, thd_b)[0], before, thd_b)
    # ---- phase B: foot-strike -> next mid-stance
    guards["tread_behind"] = _tread(bp, -dh, st.riser - float(foot[0]), False)
    guards["tread_ahead"] = _tread(bp, 0.0, st.riser - float(foot[0]), True)
    b = _run_phase(bp, st, th_b, thd_b, st.target_b, st.duration_b, pick(thd_b), events("B"), dense)
    common = dict(swing_time=a.t, step_length=float(foot[0]), impact_impulse=imp.contact_impulse,
                  push_off_impulse=imp.push_off_impulse)
    if b.event != "mid_stance":
        return _fail(EVENT_FAILURE[b.event], a.t + b.t, **common)
    traj = None
    if dense:
        pa = _sample_phase(bp, a, 0.0, 0.0, 0, samples_per_phase)
        pb = _sample_phase(bp, b, a.t, float(foot[0]), 1, samples_per_phase)
        traj = Trajectory(**{k: np.concatenate([pa[k], pb[k]]) for k in pa})
    return StepResult(failure=Failure.OK, th=b.th, thd=b.thd, step_time=a.t + b.t,
                      phase_b_time=b.t, trajectory=traj,
                      peak_torque=np.maximum(a.peak_torque, b.peak_torque),
                      joint_work=a.work + reset_work + b.work, **common)


def step_from_speed(bp: Biped, st: StepSettings, speed: float, foot_placement: float,
                    push_off: float, **kw: object) -> StepResult:
    """The 1-D step-to-step map (eq. 10) from mid-stance speed ``speed`` (rad/s); ``kw`` as
    :func:`simulate_step` (``dh``: the next foothold's height)."""
    _check_finite("mid_stance_speed", speed)
    th, thd = mid_stance_state(st, speed)
    return simulate_step(bp, st, th, thd, foot_placement, push_off, **kw)


__all__ = ["Failure", "FAILURE_NAMES", "EVENT_FAILURE", "START_GUARDS", "GUARD_DIRECTIONS", "PHASE_EVENTS",
           "TERRAIN_GUARDS", "TERRAIN_EVENTS",
           "StepSettings", "StepResult", "Trajectory",
           "simulate_step", "step_from_speed", "mid_stance_state"]
