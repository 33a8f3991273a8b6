"""The whole config tree as frozen dataclasses, loaded from YAML with validation.

Every number of the paper lives in ``configs/paper.yaml``; the defaults below are the same numbers,
so a partial YAML file is completed from them. Validation rejects unknown keys, wrong types and
values outside their range with one line naming the field path (``model.thigh.mass``).
"""

from __future__ import annotations

import copy
import dataclasses
import math
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml

from ..errors import ConfigError
from .urdf import model_from_urdf

#: the largest mid-stance speed magnitude anywhere in a config (rad/s); the paper's box is 0.7-1.5
MAX_SPEED = 5.0
#: the paper's config, shipped inside the package (``configs/paper.yaml`` in a checkout links to it)
PAPER_CONFIG = Path(__file__).resolve().parent.parent / "configs" / "paper.yaml"


def _num(default: float, *, gt: float | None = None, ge: float | None = None,
         le: float | None = None, lt: float | None = None) -> Any:
    return field(default=default, metadata={"gt": gt, "ge": ge, "le": le, "lt": lt})


def _box(default: tuple[float, ...], unit: str = "", **each: float) -> Any:
    """A list field whose every value lies within ``each`` (gt/ge/lt/le), checked after the cross-field
    checks (bounds ordered, ``auto`` filled in); ``unit`` ends the message."""
    return field(default=default, metadata={"each": each, "unit": unit})


#: the bounds of a mid-stance speed (rad/s): walking forward is th1dot < 0
SPEED_BOUNDS = {"ge": -MAX_SPEED, "lt": 0}


@dataclass(frozen=True)
class Link:
    """One rigid link: mass (kg), COM offset from the proximal joint (m), inertia about COM, length."""

    mass: float = _num(1.0, gt=0)
    com: float = _num(0.5, ge=0)
    inertia: float = _num(1.0, gt=0)
    length: float = _num(1.0, gt=0)


@dataclass(frozen=True)
class ModelConfig:
    """Paper section 2: torso, thighs, calves, gravity.

    In YAML, ``model: {urdf: FILE}`` (path relative to the YAML file) reads the links from a URDF of a
    planar 5-link point-foot chain (``model/urdf.py``); only ``g`` may stand beside it.
    """

    g: float = _num(9.81, gt=0)
    torso: Link = Link(mass=50.0, com=0.5, inertia=10.0, length=1.0)
    thigh: Link = Link(mass=7.0, com=0.25, inertia=5.0, length=0.5)
    calf: Link = Link(mass=5.0, com=0.25, inertia=2.0, length=0.5)


@dataclass(frozen=True)
class PhaseA:
    """Mid-stance to foot-strike: quintic to [torso, foot placement, stance knee, swing knee]."""

    duration: float = _num(0.2, gt=0, le=5)
    torso: float = _num(0.0, ge=-math.pi, le=math.pi)
    stance_knee: float = _num(0.0, ge=-math.pi, le=math.pi)
    swing_knee: float = _num(0.0, ge=-math.pi, le=math.pi)


@dataclass(frozen=True)
class PhaseB:
    """Foot-strike to mid-stance: quintic to [torso, swing thigh, stance knee, swing knee]."""

    duration: float = _num(0.2, gt=0, le=5)
    torso: float = _num(0.0, ge=-math.pi, le=math.pi)
    swing_thigh: float = _num(0.0, ge=-math.pi, le=math.pi)
    stance_knee: float = _num(0.0, ge=-math.pi, le=math.pi)
    swing_knee: float = _num(-0.5, ge=-math.pi, le=math.pi)


@dataclass(frozen=True)
class ControlConfig:
    """Computed torque control (eqs. 4-8). ``kd`` None means 2 sqrt(kp) (critical damping)."""

    kp: float = _num(100.0, gt=0)
    kd: float | None = _num(None, gt=0)
    tracking: Literal["ideal", "computed-torque"] = "ideal"
    #: where each phase's quintic starts: ``matched``: at the actuated joints' phase-start positions
    #: and rates (a computed-torque plant then tracks it with zero error and reaches mid-stance on
    #: it, so the map is 1-D; the velocity-matching of the hybrid-zero-dynamics literature);
    #: ``rest``: at the positions with zero rates (the error e'(0) decays under the PD law). Under
    #: ideal tracking the two are the same (the reset leaves the rates at zero).
    reference_start: Literal["matched", "rest"] = "matched"
    #: |torque| each actuator can give (N m, every joint); the computed torques of eq. 7 saturate
    #: there (None: unlimited). Needs computed-torque tracking on the reference simulator.
    torque_limit: float | None = _num(None, gt=0)
    phase_a: PhaseA = PhaseA()
    phase_b: PhaseB = PhaseB()

    @property
    def kd_value(self) -> float:
        return 2.0 * math.sqrt(self.kp) if self.kd is None else float(self.kd)


#: the value of a robot-dependent field that is derived from the robot (robot.py)
AUTO = "auto"
Auto = Literal["auto"]

#: robot-dependent fields: ``auto`` allowed, and ``auto`` when a YAML file that sets ``model:``
#: leaves them out (the defaults below are the paper's numbers, for the paper's robot)
AUTO_FIELDS = ("nominal.foot_placement", "nominal.push_off", "nominal.mid_stance_speed",
               "gait.speed_bracket", "sample.speed", "sample.grid_step", "scenarios.reference_speed",
               "scenarios.perturbation_speeds", "scenarios.tracking_amplitude",
               "scenarios.stone_foot_placement", "simulation.riser", "robustness.walks",
               "robustness.max_steps")


@dataclass(frozen=True)
class NominalConfig:
    """Nominal controls (paper 4.1); push-off as a fraction of M sqrt(g L)."""

    foot_placement: float | Auto = _num(0.375, gt=0, lt=math.pi / 2)
    push_off: float | Auto = _num(0.18, ge=0, le=10)
    mid_stance_speed: float | Auto = _num(-1.0928, ge=-MAX_SPEED, lt=0)


@dataclass(frozen=True)
class SimulationConfig:
    """Integrator and failure-detection settings for one step (paper 2.3, 4.2)."""

    #: reference (scipy, the ground truth) | fast (compiled, default) | mujoco (MuJoCo's contacts; needs
    #: control.tracking: computed-torque and the mujoco extra)
    simulator: Literal["reference", "fast", "mujoco"] = "fast"
    method: Literal["DOP853", "RK45", "Radau", "LSODA", "BDF"] = "DOP853"
    rtol: float = _num(1e-10, gt=0, lt=1e-2)
    atol: float = _num(1e-10, gt=0, lt=1e-2)
    max_step: float = _num(0.002, gt=0, le=0.003)  # a 6 ms swing-foot dip needs >= 2 samples
    max_phase_time: float = _num(2.0, gt=0, le=60)
    min_swing_time: float = _num(0.2, ge=0, le=5)
    #: uneven ground (a step onto a foothold of height dh != 0): the riser between the stance foot's
    #: tread and the next foothold's, m ahead of the stance foot; auto: half the flat-ground step
    #: 2 L sin(alpha) at the nominal foot placement (docs/footholds.md)
    riser: float | Auto = _num(AUTO, gt=0, le=5)
    #: Coulomb friction of the stance foot on the rigid plants (reference, fast): a ground force
    #: outside the cone ``|F_x| <= friction F_y`` (or a foot-strike impulse outside it) is ``slip``;
    #: None: the pinned foot of the paper, no cone (MuJoCo's floor: ``mujoco.friction``)
    friction: float | None = _num(None, gt=0, le=100)
    #: a stance foot that slides (m; with ``friction``, on the compiled plant, not in the paper):
    #: where its ground force leaves the cone the foot slides under Coulomb friction, and a step on
    #: which it slid more than this within a phase is ``slip`` (MuJoCo's plant's rule, its
    #: ``mujoco.max_slip``); None: the first instant off the cone is ``slip``
    max_slip: float | None = _num(None, gt=0, le=0.1)


#: the relative tolerance within which a duration counts as a whole number of MuJoCo timesteps
_WHOLE = 1e-9


def whole_steps(duration: float, dt: float) -> float:
    """``duration / dt`` when it is a whole number (within :data:`_WHOLE`), else NaN."""
    n = duration / dt
    return float(round(n)) if abs(n - round(n)) <= _WHOLE * max(1.0, n) else math.nan


@dataclass(frozen=True)
class MujocoConfig:
    """MuJoCo's contact model and clocks (``simulation.simulator: mujoco``; SI units), with the
    defaults measured for the paper's robot (docs/mujoco.md).

    ``solref = (time constant, damping ratio)`` and ``solimp = (dmin, dmax, width, midpoint, power)``
    are MuJoCo's soft-constraint parameters, the same on the feet and the floor.
    """

    timestep: float = _num(0.00025, ge=1e-6, le=0.002)
    #: contact stiffness (time constant s, damping ratio): 1 ms, damping ratio 2 is near-rigid and
    #: plastic like eq. 3; critically damped, the new stance foot rebounds up to 0.3 mm after a large
    #: push-off and slides while unloaded; MuJoCo's 0.02 lets the stance foot slip 15 mm
    solref: tuple[float, float] = (0.001, 2.0)
    #: impedance (dmin, dmax, width, midpoint, power): dmin 0.95 makes the stance contact chatter
    solimp: tuple[float, float, float, float, float] = (0.5, 0.95, 0.001, 0.5, 2.0)
    #: Coulomb friction of foot and floor: 10 makes the cone wide enough that a stance foot slides
    #: only where its load nearly vanishes (the rigid plants pin it; at 2, 41 of their valid grid steps
    #: lift or slide in MuJoCo)
    friction: float = _num(10.0, gt=0, le=100)
    cone: Literal["elliptic", "pyramidal"] = "elliptic"
    iterations: int = _num(100, ge=1, le=10_000)
    tolerance: float = _num(1e-12, gt=0, le=1e-3)
    #: MuJoCo's no-slip post-solve (iterations; 0: off), against the creep a soft friction cone
    #: allows a lightly loaded foot; off here: 20 iterations did not remove the rebound's slides
    noslip_iterations: int = _num(0, ge=0, le=10_000)
    #: frictional-to-normal impedance of the elliptic cone (MuJoCo's ``impratio``): above 1 the
    #: friction constraint is stiffer than the normal one, so a loaded foot creeps less
    impratio: float = _num(10.0, ge=1.0, le=1000.0)
    #: the controller's rate (Hz; zero-order hold between updates), a whole divisor of 1 / timestep
    control_rate: float = _num(4000.0, gt=0)
    #: the push-off as a force pulse of this length (s) from the strike: 5 ms outlasts the impact
    push_off_pulse: float = _num(0.001, gt=0, le=0.1)
    #: zero joint torques for this long after the strike (s), while the impact runs through the contact
    torque_off: float = _num(0.003, ge=0, le=0.1)
    #: the stance foot sliding more than this (m) over a phase is ``slip`` (judged at the phase's end,
    #: so a foot that lifts off while sliding is ``flight``); a foot sliding away unloaded is ``flight``
    max_slip: float = _num(0.005, gt=0, le=1)
    #: the stance foot more than this above the floor (m) is ``flight`` (a geometric lift-off)
    lift_off: float = _num(0.001, gt=0, le=0.1)
    foot_radius: float = _num(0.002, gt=0, le=0.05)
    #: after the strike the trailing foot may still touch the floor for this long (s)
    impact_window: float = _num(0.02, ge=0, le=0.5)
    #: an external push (the robustness study) as a force pulse of this length (s)
    push_pulse: float = _num(0.001, gt=0, le=1)

    def check(self, path: str = "mujoco") -> MujocoConfig:
        """The settings MuJoCo cannot simulate stably, or this plant cannot honour: one line naming
        ``mujoco.<field>`` and what is allowed; returns ``self``."""
        dt = self.timestep

        def bad(name: str, why: str) -> None:
            value = getattr(self, name)
            shown = list(value) if isinstance(value, tuple) else value
            raise ConfigError(f"{path}.{name}: {shown}; allowed: {why}")

        tau, zeta = self.solref
        if not (math.isfinite(tau) and tau >= 2.0 * dt):
            bad("solref", f"a time constant of at least two timesteps (>= {2 * dt:g} s; a stiffer "
                "contact is unstable)")
        if not 0.1 <= zeta <= 10.0:
            bad("solref", "a damping ratio in [0.1, 10] (1: critically damped)")
        dmin, dmax, width, mid, power = self.solimp
        if not 0.0 < dmin <= dmax < 1.0:
            bad("solimp", "0 < dmin <= dmax < 1")
        if not (width > 0.0 and 0.0 < mid < 1.0 and power >= 1.0):
            bad("solimp", "width > 0, midpoint in (0, 1) and power >= 1")
        if not whole_steps(1.0 / self.control_rate, dt) >= 1:
            bad("control_rate", f"a whole divisor of the timestep rate {1 / dt:g} Hz")
        if not whole_steps(self.push_off_pulse, dt) >= 1:
            bad("push_off_pulse", f"a positive whole number of timesteps ({dt:g} s)")
        if not math.isfinite(whole_steps(self.torque_off, dt)):
            bad("torque_off", f"zero or a whole number of timesteps ({dt:g} s)")
        if self.impact_window < self.torque_off:
            bad("impact_window", f">= torque_off ({self.torque_off:g} s)")
        return self

    @property
    def control_steps(self) -> int:
        """Timesteps per control period."""
        return int(whole_steps(1.0 / self.control_rate, self.timestep))

    @property
    def pulse_steps(self) -> int:
        return int(whole_steps(self.push_off_pulse, self.timestep))

    @property
    def torque_off_steps(self) -> int:
        return int(whole_steps(self.torque_off, self.timestep))


@dataclass(frozen=True)
class HardwareConfig:
    """A robot's sensors, clock and motors between the plant's true state and the controller
    (issue 31; ``sim.fast.hardware``). The defaults are ideal, today's loop bit for bit: the
    controller reads MuJoCo's exact joint angles and rates at ``mujoco.control_rate`` and its torques
    act at once, unbounded (but for ``control.torque_limit``).

    Sensing (any field above zero switches the estimator on): joint encoders quantised to
    ``encoder_resolution`` after white noise ``encoder_noise``, angles and rates from an observer
    of bandwidth ``rate_cutoff`` on the joint's model (``push_cutoff`` on a tick whose reading is
    past a gate: a push); the torso's pitch and rate from an IMU with white
    noise ``imu_noise`` / ``gyro_noise`` and a gyro bias drifting as a random walk of
    ``gyro_bias_drift`` rad/s per sqrt(s), the pitch either as read or from a complementary filter
    of crossover ``pitch_filter`` (Hz). Timing: ``control_rate`` (Hz, zero-order hold; None:
    ``mujoco.control_rate``) and ``latency`` (s from the measurement to the torque, whole control
    periods). Actuation: ``torque_limit`` (N m at each hip and knee: saturation) and a first-order
    motor lag ``motor_time_constant`` (s). ``predict``: the controller predicts its delayed
    estimate forward to when its torque acts (a Smith predictor: Smith 1957, "Closer control of
    loops with dead time").
    """

    control_rate: float | None = _num(None, gt=0.0, le=100_000.0)
    latency: float = _num(0.0, ge=0.0, le=0.1)
    encoder_resolution: float = _num(0.0, ge=0.0, le=0.1)
    encoder_noise: float = _num(0.0, ge=0.0, le=0.1)
    rate_cutoff: float = _num(10.0, gt=0.0, le=10_000.0)
    #: the observer's bandwidth (Hz) on a tick where a joint's reading is more than ``push_gate``
    #: standard deviations of the encoder's noise off the prediction (an acceleration the
    #: controller did not expect: a push; a maneuver detector, Bar-Shalom, Li and Kirubarajan 2001,
    #: section 11.2); the noise is white and quantisation, ``sqrt(noise^2 + resolution^2 / 12)``;
    #: 0: ``rate_cutoff`` always
    push_cutoff: float = _num(0.0, ge=0.0, le=10_000.0)
    push_gate: float = _num(6.0, gt=0.0, le=1_000.0)
    imu_noise: float = _num(0.0, ge=0.0, le=0.1)
    gyro_noise: float = _num(0.0, ge=0.0, le=1.0)
    gyro_bias_drift: float = _num(0.0, ge=0.0, le=1.0)
    #: the torso's pitch from a complementary filter (Hz, its crossover): the gyro integrated, the
    #: IMU's pitch trusted below the crossover; 0: the IMU's pitch as read
    pitch_filter: float = _num(0.0, ge=0.0, le=1_000.0)
    torque_limit: tuple[float, float] | None = _box(None, "N m", gt=0.0)
    motor_time_constant: float = _num(0.0, ge=0.0, le=0.1)
    seed: int = _num(0, ge=0, le=2**31 - 1)
    #: a sampled row (the map, the gait search) starts where a walking step ends: one step with the
    #: row's controls first, then the row's step from its end state with the speed set to the row's
    #: (the joints' tracking errors and the layer's filters, delay line and motors as a walk leaves
    #: them); false: from the 1-D map's mid-stance state with the layer fresh
    warm_start: bool = True
    #: the estimate the controller reads, ``latency + motor_time_constant`` old, predicted forward
    #: over that horizon with the accelerations the controller expects (the joints' model)
    predict: bool = False

    @property
    def senses(self) -> bool:
        """Whether the controller reads sensors (an estimate) instead of the true state."""
        return any(v > 0.0 for v in (self.encoder_resolution, self.encoder_noise, self.imu_noise,
                                     self.gyro_noise, self.gyro_bias_drift))

    @property
    def ideal(self) -> bool:
        """Today's loop: exact state, no delay, torques as commanded, the plant's own rate."""
        return (not self.senses and self.control_rate is None and self.latency == 0.0
                and self.torque_limit is None and self.motor_time_constant == 0.0)

    def describe(self) -> str:
        """The hardware model in a few words, as summaries name it."""
        if self.ideal:
            return "ideal sensing and actuation"
        parts = [f"{self.control_rate:g} Hz" if self.control_rate else "the plant's control rate"]
        if self.latency:
            parts.append(f"{self.latency * 1e3:g} ms latency")
        if self.senses:
            parts.append(f"encoders {self.encoder_resolution:g} rad (noise {self.encoder_noise:g}), IMU "
                         f"{self.imu_noise:g} rad, gyro {self.gyro_noise:g} rad/s (drift "
                         f"{self.gyro_bias_drift:g}), observer {self.rate_cutoff:g} Hz"
                         + (f" ({self.push_cutoff:g} Hz past {self.push_gate:g} std)"
                            if self.push_cutoff else "")
                         + (f", pitch filter {self.pitch_filter:g} Hz" if self.pitch_filter else ""))
        if self.torque_limit is not None:
            parts.append(f"torque limits {self.torque_limit[0]:g} / {self.torque_limit[1]:g} N m")
        if self.motor_time_constant:
            parts.append(f"motor lag {self.motor_time_constant * 1e3:g} ms")
        if self.predict and (self.latency or self.motor_time_constant):
            parts.append("the delay predicted")
        return ", ".join(parts)

    def check(self, timestep: float, default_rate: float, path: str = "hardware") -> HardwareConfig:
        """The settings the loop cannot honour at MuJoCo's ``timestep`` (``default_rate``: the
        plant's own control rate): one line naming the field."""
        if self.control_rate is not None:
            if not (math.isfinite(self.control_rate) and self.control_rate > 0
                    and whole_steps(1.0 / self.control_rate, timestep) >= 1):
                raise ConfigError(f"{path}.control_rate: {self.control_rate:g}; allowed: a whole divisor "
                                  f"of the timestep rate {1 / timestep:g} Hz (mujoco.timestep), or null")
        rate = self.control_rate or default_rate
        if not math.isfinite(whole_steps(self.latency * rate, 1.0)):
            raise ConfigError(f"{path}.latency: {self.latency:g}; allowed: zero or a whole number of "
                              f"control periods ({1 / rate:g} s)")
        if self.torque_limit is not None and not all(math.isfinite(x) and x > 0 for x in self.torque_limit):
            raise ConfigError(f"{path}.torque_limit: {list(self.torque_limit)}; allowed: [hip, knee] N m, "
                              "each > 0, or null")
        return self


@dataclass(frozen=True)
class GaitConfig:
    """Fixed point search (eq. 16) and the Poincare Jacobian."""

    speed_bracket: tuple[float, float] | Auto = _box((-1.5, -0.7), "rad/s", **SPEED_BOUNDS)
    push_off_bracket: tuple[float, float] = (0.0, 1.0)
    jacobian_step: float = _num(1e-5, gt=0, lt=0.1)
    xtol: float = _num(1e-12, gt=0, lt=1e-3)
    animation_steps: int = _num(4, ge=1, le=50)


@dataclass(frozen=True)
class SampleConfig:
    """Sampling box and design of the step-to-step map (paper 4.2)."""

    design: Literal["grid", "random", "lhs", "sobol", "points", "adaptive"] = "grid"
    speed: tuple[float, float] | Auto = _box((-1.5, -0.7), "rad/s (walking forward is th1dot < 0)",
                                             **SPEED_BOUNDS)
    foot_placement: tuple[float, float] = _box((0.2, 0.6), "rad", gt=0, lt=math.pi / 2)
    push_off: tuple[float, float] = _box((0.0, 1.0), "(fractions of M sqrt(g L))", ge=0, le=10)
    grid_step: tuple[float, float, float] | Auto = _box((0.1, 0.05, 0.1), gt=0)
    n: int = _num(1000, ge=1, le=10_000_000)
    seed: int = _num(0, ge=0, le=2**32 - 1)
    chunk_size: int = _num(32, ge=1, le=100_000)
    # design "adaptive" (learn/adaptive.py): total simulations, Sobol seed, rows per batch, GP
    # hyperparameters re-optimised every refit_every batches, candidates per batch, share of a batch
    # spent on the valid-region classifier's boundary
    budget: int = _num(200, ge=1, le=100_000)
    seed_points: int = _num(16, ge=2, le=100_000)
    batch_size: int = _num(16, ge=1, le=10_000)
    refit_every: int = _num(2, ge=1, le=1000)
    candidates: int = _num(2048, ge=16, le=8192)
    boundary_fraction: float = _num(0.25, ge=0, le=1)
    # what the adaptive design's valid-region model learns from (learn/viability.py): each step's
    # failure margins (the compiled simulator's ground forces, swing time, impact impulse) or its
    # pass/fail outcome alone
    valid_region: Literal["margins", "svm"] = "margins"
    # the next foothold's height over the stance foot (m), the map's fourth input (sim.step's
    # treads); none: flat ground only, the 3-D box
    height_range: tuple[float, float] | None = _box(None, "m", ge=-0.25, le=0.25)


@dataclass(frozen=True)
class FitConfig:
    """Affine + Gaussian-process fit (paper 3.4, eq. 11)."""

    test_fraction: float = _num(0.25, ge=0, lt=1)  # 0: train on every row (needs --test-data)
    seed: int = _num(0, ge=0, le=2**32 - 1)
    kernel: Literal["rbf", "matern52"] = "matern52"
    gp_target: Literal["energy", "speed"] = "energy"  # what the GP learns; see learn/gp.py
    restarts: int = _num(10, ge=0, le=1000)
    classifier: Literal["svm", "none"] = "svm"  # valid-region classifier on all samples (learn/viability)


@dataclass(frozen=True)
class Rescue:
    """Decisions after the foot-strike (not in the paper): at each of ``sections`` (s after the
    foot-strike) the controller may replace the rest of phase B's reference by a recovery from a
    backward push: a quintic from the actual state to ``posture`` ([torso, swing thigh, stance knee,
    swing knee]) in ``duration`` s, then back to phase B's target in ``back`` s (0: stay there);
    ``deadbeat fit`` fits each section's maps of the outcome with and without it."""

    sections: tuple[float, ...] | None = field(default=None, metadata={"gt": 0, "le": 2})
    torso: float = _num(0.0, ge=-math.pi, le=math.pi)
    swing_thigh: float = _num(0.0, ge=-math.pi, le=math.pi)
    stance_knee: float = _num(0.0, ge=-math.pi, le=math.pi)
    swing_knee: float = _num(-0.5, ge=-math.pi, le=math.pi)
    duration: float = _num(0.2, gt=0, le=5)
    back: float = _num(0.0, ge=0, le=5)
    #: sampled steps per section for its maps (deadbeat fit)
    samples: int = _num(1500, ge=50, le=1_000_000)
    #: sample the maps' steps on robots whose masses and COM offsets are scaled by U(1 - m, 1 + m)
    #: (the robustness study's mismatch), so that they hold on a robot unlike the model; 0: the
    #: model's own robot
    mismatch: float = _num(0.0, ge=0, lt=1)

    @property
    def posture(self) -> tuple[float, float, float, float]:
        return (self.torso, self.swing_thigh, self.stance_knee, self.swing_knee)


@dataclass(frozen=True)
class ControllerConfig:
    """One-step deadbeat controller (paper 3.5-3.6, eqs. 12-15)."""

    #: fit: the paper's controller on the fitted map; exact: root finding on the simulator, no fit;
    #: hlip | capture-point | raibert: the field's foot-placement laws (control/peers.py), no fit; hzd: the
    #: package's HZD gait with its event-based update on its own plant (control/hzd.py; deadbeat
    #: scenario perturbation | tracking on the ideal plant)
    kind: Literal["fit", "exact", "hlip", "capture-point", "raibert", "hzd"] = "fit"
    #: learn from the robot's own steps: an online GP correction of the fitted map over the last
    #: ``adapt_window`` steps, prior std ``adapt_sigma`` and noise ``adapt_noise`` (rad/s)
    #: (learn/online.py)
    adapt: bool = False
    adapt_window: int = _num(30, ge=1, le=10_000)
    adapt_sigma: float = _num(0.05, gt=0, le=10)
    adapt_noise: float = _num(1e-4, gt=0, le=10)
    refinement: Literal["fixed-gain", "secant", "none"] = "fixed-gain"
    one_sided_rule: Literal["predicted", "measured"] = "predicted"
    gain: float = _num(0.5, gt=0)
    tolerance: float = _num(0.001, gt=0)
    max_iterations: int = _num(50, ge=1, le=100_000)
    #: margins on the valid-region classifier's P(valid), strictest first: the answer must pass the
    #: first; looser ones only where the target is out of reach inside it ([0]: classifier off)
    valid_probability: tuple[float, ...] = field(default=(0.9, 0.5), metadata={"ge": 0, "lt": 1})
    #: decisions within the step: times after mid-stance (s) at which the controller reads the state
    #: and may re-plan the swing and the push-off on that section's own map (scenarios/sections.py);
    #: none: once per step (the paper's)
    sections: tuple[float, ...] | None = field(default=None, metadata={"gt": 0, "le": 1})
    #: keep the plan while th1dot at a section is within this of its undisturbed value (rad/s)
    section_tolerance: float = _num(0.01, gt=0)
    #: the shortest re-planned swing reference (s)
    section_min_remaining: float = _num(0.05, gt=0, le=1)
    #: decide on a Kalman estimate of the mid-stance speed (control/filter.py): the map's prediction
    #: from the previous step fused with the measurement of std ``sensor_noise`` (rad/s); the
    #: prediction's variance is the GP's plus ``process_noise``^2 (rad/s) plus the propagated one's
    filter: Literal["none", "kalman"] = "none"
    sensor_noise: float = _num(0.1, ge=0, le=5)
    process_noise: float = _num(0.1, ge=0, le=5)
    #: the filter's validation gate (standard deviations of the innovation): a measurement further
    #: than this from the prediction means a disturbance the map did not predict (a push), and the
    #: estimate is the measurement alone; null: no gate
    filter_gate: float | None = _num(None, gt=0, le=100)
    #: a speed outside the fit's speed range: decided on the fit as it extrapolates, or by root
    #: finding on the model's simulator (scenarios/exact.py), as controller.kind: exact does
    outside_fit: Literal["extrapolate", "exact"] = "extrapolate"
    #: the recovery from a backward push after the foot-strike (phase-B sections)
    rescue: Rescue = Rescue()
    #: which member of the 1-D family of controls that reach the target: one-sided (eqs. 12-13) or
    #: the one with the largest failure margins (control/maxmargin.py; needs the fit's margin model)
    choose: Literal["one-sided", "max-margin"] = "one-sided"
    #: where one step cannot reach the reference, aim this step at an intermediate speed from which
    #: the next step can (control/twostep.py)
    two_step: bool = False
    #: check each decision from the mid-stance state the robot reads, off the 1-D map's section, on
    #: the model's compiled plant; where that step touches down before simulation.min_swing_time
    #: (the swing foot scuffs after a push left the joints off their posture), place the foot
    #: further, to where the model's step walks (not in the paper; docs/hardware.md)
    swing_guard: bool = False


@dataclass(frozen=True)
class ScenarioConfig:
    """Closed-loop scenarios (paper 4.3-4.5)."""

    reference_speed: float | Auto = _num(-1.092, ge=-MAX_SPEED, lt=0)
    perturbation_speeds: tuple[float, ...] | Auto = _box((-0.9, -1.3), "rad/s (walking forward)",
                                                         **SPEED_BOUNDS)
    perturbation_steps: int = _num(10, ge=1, le=10_000)
    tracking_steps: int = _num(25, ge=1, le=10_000)
    tracking_amplitude: float | Auto = _num(0.08, ge=0)
    tracking_period: float = _num(10.0, gt=0)
    stones: int = _num(25, ge=1, le=10_000)
    stone_foot_placement: tuple[float, float] | Auto = (0.375, 0.575)
    seed: int = _num(0, ge=0, le=2**32 - 1)
    #: stairs (uneven ground, needs a fit with sample.height_range): ``stair_count`` steps up by
    #: ``stair_rise`` m, then as many down, treads at the gait's step length
    stair_rise: float = _num(0.05, ge=0, le=0.25)
    stair_count: int = _num(10, ge=1, le=1000)
    #: rough: ``stones`` footholds at the gait's step length, each ``N(0, roughness)`` m above the
    #: last (seeded by ``seed``)
    roughness: float = _num(0.02, ge=0, le=0.25)


CONTROLLER_NAMES = ("deadbeat", "partial", "exact", "linear", "nominal")
#: controller.kind's peers (control/peers.py): foot-placement laws without the paper controller's parts
#: the simulators whose step stops at sections within it for a policy: phase A's
#: (``controller.sections``; MuJoCo runs the step again from a re-plan, ``sim.mujoco.plant``) and
#: phase B's recovery (``controller.rescue.sections``; MuJoCo decides it inside its compiled loop,
#: ``sim.mujoco.loop``)
SECTION_SIMULATORS = frozenset({"fast", "mujoco"})
RESCUE_SIMULATORS = frozenset({"fast", "mujoco"})
#: the simulators whose loop puts ``hardware:`` (sensors, latency, motors) between plant and controller
HARDWARE_SIMULATORS = frozenset({"mujoco", "fast"})


def closed_form(simulator: str, hardware: HardwareConfig, max_slip: float | None) -> bool:
    """Whether the plant is the compiled closed form of eq. 8 (``sim.fast.CompiledPlant``: its
    batches, sections and margins): ``simulation.simulator: fast`` with ideal ``hardware:`` and a
    foot that does not slide (``simulation.max_slip`` None). Under a robot's hardware, or on a
    sliding foot, the same backend integrates all of eq. 2 instead (``sim.fast.hwplant``)."""
    return simulator == "fast" and hardware.ideal and max_slip is None
PEER_KINDS = ("hlip", "capture-point", "raibert", "hzd")
#: the paper controller's parts, each off: what a peer controller decides with
PEER_OFF: dict[str, Any] = {"controller.adapt": False, "controller.filter": "none",
                            "controller.two_step": False, "controller.sections": None,
                            "controller.rescue.sections": None, "controller.choose": "one-sided",
                            "controller.outside_fit": "extrapolate"}
DISTURBANCE_NAMES = ("push", "sensor", "mismatch", "terrain", "terrain_blind")


@dataclass(frozen=True)
class RobustnessConfig:
    """``deadbeat robustness``: walks under pushes, sensor noise and model error (robustness/).

    Each disturbance's magnitudes: ``push`` the standard deviation of a horizontal impulse on the
    torso (N s) at ``push_height`` above the hip, once per step at a uniform time in the nominal
    step; ``sensor`` that of Gaussian noise on the measured mid-stance speed (rad/s); ``mismatch``
    the half-width of uniform scale factors 1 +- m on the plant's segment masses and COM offsets,
    with pushes of ``mismatch_push`` N s so that a walk can fall; ``terrain`` (uneven ground, needs
    a fit with ``sample.height_range``) that of each foothold's height over the last (m), walked by
    controllers told the next foothold (``terrain``) and by the same controllers assuming flat
    ground (``terrain_blind``).
    """

    #: the default leaves out ``robust`` (issue 22), which is asked for by name
    controllers: tuple[Literal["deadbeat", "partial", "exact", "linear", "nominal", "robust", "hlip",
                               "capture-point", "raibert", "hzd"], ...] = \
        CONTROLLER_NAMES
    #: each disturbance's magnitudes; null leaves its rows out of the study
    push: tuple[float, ...] | None = field(default=(4.0, 8.0, 12.0, 16.0), metadata={"ge": 0, "le": 1000})
    push_height: float = _num(0.5, ge=0, le=10)
    sensor: tuple[float, ...] | None = field(default=(0.05, 0.1, 0.2, 0.3), metadata={"ge": 0, "le": 5})
    mismatch: tuple[float, ...] | None = field(default=(0.05, 0.1, 0.2, 0.3), metadata={"ge": 0, "lt": 1})
    mismatch_push: float = _num(4.0, ge=0, le=1000)
    #: m, std of each foothold's height over the last (none: flat ground only)
    terrain: tuple[float, ...] | None = field(default=None, metadata={"ge": 0, "le": 0.25})
    #: walks per cell and steps per walk; ``auto``: 20 x 100 on the project's plant, 4 x 20 on MuJoCo
    #: and under ``hardware:`` (a step there costs about 40 compiled ones: the default study takes
    #: about 2 minutes)
    walks: int | Auto = _num(AUTO, ge=1, le=100_000)
    max_steps: int | Auto = _num(AUTO, ge=1, le=1_000_000)
    partial_gain: float = _num(0.5, gt=0, lt=1)
    #: the ``robust`` controller: deadbeat with these parts (each switchable; the filter's noises
    #: are controller.sensor_noise and controller.process_noise)
    robust_filter: Literal["none", "kalman"] = "kalman"
    robust_choose: Literal["one-sided", "max-margin"] = "max-margin"
    robust_two_step: bool = True
    robust_outside_fit: Literal["extrapolate", "exact"] = "exact"
    markov_speed: tuple[float, float] = _box((-2.4, -0.3), "rad/s (walking forward)", **SPEED_BOUNDS)
    markov_bins: int = _num(84, ge=2, le=10_000)
    markov_samples: int = _num(6, ge=1, le=100_000)
    markov_budget: int = _num(1500, ge=0, le=10_000_000)
    basin_speed: tuple[float, float] = _box((-2.5, -0.3), "rad/s (walking forward)", **SPEED_BOUNDS)
    basin_points: int = _num(45, ge=2, le=100_000)
    basin_steps: int = _num(5, ge=1, le=1000)
    seed: int = _num(0, ge=0, le=2**32 - 1)


@dataclass(frozen=True)
class Config:
    """The root of the config tree."""

    model: ModelConfig = ModelConfig()
    #: the robot that is simulated, when it differs from the model the controller is fitted on:
    #: the keys of ``model`` (any subset), the rest taken from ``model`` (None: the model itself)
    plant: ModelConfig | None = None
    control: ControlConfig = ControlConfig()
    nominal: NominalConfig = NominalConfig()
    simulation: SimulationConfig = SimulationConfig()
    gait: GaitConfig = GaitConfig()
    sample: SampleConfig = SampleConfig()
    fit: FitConfig = FitConfig()
    controller: ControllerConfig = ControllerConfig()
    scenarios: ScenarioConfig = ScenarioConfig()
    robustness: RobustnessConfig = RobustnessConfig()
    mujoco: MujocoConfig = MujocoConfig()
    hardware: HardwareConfig = HardwareConfig()


# ----------------------------------------------------------------------------------------------
# building and validating

def _range_text(meta: dict[str, Any]) -> str:
    parts = []
    for key, sym in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
        if meta.get(key) is not None:
            parts.append(f"{sym} {meta[key]:g}")
    return " and ".join(parts)


def _within(value: float, meta: dict[str, Any]) -> bool:
    """``value`` satisfies the bounds gt/ge/lt/le of ``meta`` (those given)."""
    return ((meta.get("gt") is None or value > meta["gt"]) and (meta.get("ge") is None or value >= meta["ge"])
            and (meta.get("lt") is None or value < meta["lt"])
            and (meta.get("le") is None or value <= meta["le"]))


def _check_range(value: float, meta: dict[str, Any], path: str, kind: str) -> None:
    try:
        value = float(value)
    except OverflowError:
        raise ConfigError(f"{path}: an integer of {len(str(abs(value)))} digits is out of range; "
                          f"allowed: a finite {kind}"
                          + (f" {_range_text(meta)}" if _range_text(meta) else "")) from None
    if not (math.isfinite(value) and _within(value, meta)):
        rng = _range_text(meta)
        raise ConfigError(f"{path}: {value!r} is out of range; allowed: a finite {kind}"
                          + (f" {rng}" if rng else ""))


def _coerce_scalar(tp: Any, value: Any, path: str, meta: dict[str, Any]) -> Any:
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{path}: expected a number, got {value!r}")
        _check_range(value, meta, path, "number")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{path}: expected an integer, got {value!r}")
        _check_range(value, meta, path, "integer")
        return int(value)
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{path}: expected true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{path}: expected a string, got {value!r}")
        return value
    raise TypeError(f"unsupported config type {tp!r} at {path}")  # programming error


def _coerce(tp: Any, value: Any, path: str, meta: dict[str, Any]) -> Any:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if dataclasses.is_dataclass(tp):
        return _build(tp, value, path)
    if origin is Literal:
        if value not in args:
            allowed = ", ".join(repr(a) for a in args)
            raise ConfigError(f"{path}: {value!r} is not allowed; choose one of {allowed}")
        return value
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        if value == AUTO and Auto in args:
            return AUTO
        inner = [a for a in args if a is not type(None) and a is not Auto]
        return _coerce(inner[0], value, path, meta)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{path}: expected a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            items = tuple(_coerce(args[0], v, f"{path}[{i}]", meta) for i, v in enumerate(value))
            if not items:
                raise ConfigError(f"{path}: expected a non-empty list")
            return items
        if len(value) != len(args):
            raise ConfigError(f"{path}: expected a list of {len(args)} numbers, got {value!r}")
        pairs = enumerate(zip(args, value, strict=True))
        return tuple(_coerce(a, v, f"{path}[{i}]", meta) for i, (a, v) in pairs)
    return _coerce_scalar(tp, value, path, meta)


def _build(cls: type, data: Any, path: str) -> Any:
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path or 'config'}: expected a mapping, got {data!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key in data:
        if key not in fields:
            allowed = ", ".join(fields)
            name = key if isinstance(key, str) and key.isidentifier() else repr(key)
            where = f"{path}.{name}" if path else name
            raise ConfigError(f"{where}: unknown key; allowed keys here: {allowed}")
    defaults = cls()
    kwargs = {}
    for name, f in fields.items():
        sub = f"{path}.{name}" if path else name
        if name in data:
            tp = hints[name]
            if dataclasses.is_dataclass(tp):
                kwargs[name] = _build(tp, _merge(getattr(defaults, name), data[name], sub), sub)
            else:
                kwargs[name] = _coerce(tp, data[name], sub, dict(f.metadata))
        else:
            kwargs[name] = getattr(defaults, name)
    obj = cls(**kwargs)
    _check_semantics(obj, path)
    return obj


def _merge(default: Any, data: Any, path: str) -> Any:
    """Complete a partial mapping from a dataclass default."""
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping, got {data!r}")
    base = {f.name: getattr(default, f.name) for f in dataclasses.fields(default)}
    out = {}
    for k, v in base.items():
        if k in data:
            continue
        out[k] = dataclasses.asdict(v) if dataclasses.is_dataclass(v) else (
            list(v) if isinstance(v, tuple) else v)
    out.update(data)
    return out


def _ordered(pair: tuple[float, float], path: str) -> None:
    if not pair[0] < pair[1]:
        raise ConfigError(f"{path}: bounds must be ordered (low < high), got {list(pair)}")


def _bound_text(each: dict[str, float], middle: str) -> str:
    """``-5 <= low < high < 0`` from ``{"ge": -5, "lt": 0}`` and ``middle`` = ``low < high``."""

    def num(x: float) -> str:
        return "pi/2" if x == math.pi / 2 else f"{x:g}"

    lower = [f"{num(each[k])} {sym}" for k, sym in (("gt", "<"), ("ge", "<=")) if each.get(k) is not None]
    upper = [f"{sym} {num(each[k])}" for k, sym in (("lt", "<"), ("le", "<=")) if each.get(k) is not None]
    return " ".join([*lower, middle, *upper])


def _check_box(obj: Any, name: str, path: str) -> None:
    """``obj.name`` (an ordered pair) lies within the ``each`` bounds of its field."""
    pair = getattr(obj, name)
    meta = {f.name: f for f in dataclasses.fields(obj)}[name].metadata
    if not all(_within(v, meta["each"]) for v in pair):
        raise ConfigError(f"{path}.{name}: allowed: {_bound_text(meta['each'], 'low < high')} "
                          f"{meta['unit']}, got {list(pair)}")


def _check_semantics(obj: Any, path: str) -> None:
    """Cross-field checks: COM within its link, ordered boxes, grid steps that divide ranges."""
    if isinstance(obj, Link):
        if obj.com > obj.length:
            raise ConfigError(f"{path}.com: {obj.com:g} lies outside the link; allowed: "
                              f"0 <= com <= length ({obj.length:g})")
    elif isinstance(obj, SampleConfig):
        if AUTO in (obj.speed, obj.grid_step):
            return  # checked once robot.resolve has filled them in
        for name in ("speed", "foot_placement", "push_off"):
            _ordered(getattr(obj, name), f"{path}.{name}")
        for name in ("speed", "push_off", "foot_placement"):
            _check_box(obj, name, path)
        if obj.height_range is not None:
            _ordered(obj.height_range, f"{path}.height_range")
            _check_box(obj, "height_range", path)
        step_bounds = {f.name: f for f in dataclasses.fields(obj)}["grid_step"].metadata["each"]
        for i, name in enumerate(("speed", "foot_placement", "push_off")):
            lo, hi = getattr(obj, name)
            step = obj.grid_step[i]
            if not _within(step, step_bounds):
                raise ConfigError(f"{path}.grid_step[{i}]: {step!r} is out of range; allowed: "
                                  f"{_range_text(step_bounds)}")
            k = (hi - lo) / step
            if not math.isfinite(k) or k > 1e6:
                raise ConfigError(f"{path}.grid_step[{i}]: {step:g} over [{lo:g}, {hi:g}] gives "
                                  f"{k:.3g} grid values; allowed: at most 1e6 per input")
            if abs(k - round(k)) > 1e-9 * max(1.0, k):
                raise ConfigError(f"{path}.grid_step[{i}]: {step:g} does not divide the {name} "
                                  f"range [{lo:g}, {hi:g}]; allowed: (high - low) / step an integer")
    elif isinstance(obj, GaitConfig):
        _ordered(obj.push_off_bracket, f"{path}.push_off_bracket")
        if obj.speed_bracket == AUTO:
            return
        _ordered(obj.speed_bracket, f"{path}.speed_bracket")
        _check_box(obj, "speed_bracket", path)
    elif isinstance(obj, ScenarioConfig):
        if obj.stone_foot_placement != AUTO:
            _ordered(obj.stone_foot_placement, f"{path}.stone_foot_placement")
        meta = {f.name: f for f in dataclasses.fields(obj)}["perturbation_speeds"].metadata
        for i, s in enumerate(() if obj.perturbation_speeds == AUTO else obj.perturbation_speeds):
            if not _within(s, meta["each"]):
                raise ConfigError(f"{path}.perturbation_speeds[{i}]: {s:g} is out of range; "
                                  f"allowed: {_bound_text(meta['each'], 'speed')} {meta['unit']}")
    elif isinstance(obj, RobustnessConfig):
        for name in ("markov_speed", "basin_speed"):
            _ordered(getattr(obj, name), f"{path}.{name}")
            _check_box(obj, name, path)
        if len(set(obj.controllers)) != len(obj.controllers):
            raise ConfigError(f"{path}.controllers: each controller at most once, got "
                              f"{list(obj.controllers)}")
    elif isinstance(obj, MujocoConfig):
        obj.check(path)


def _expand_urdf(model: dict[str, Any], base_dir: Path) -> dict[str, Any]:
    """``model: {urdf: FILE[, g]}`` -> the link values read from the URDF (config/urdf.py)."""
    urdf = model["urdf"]
    if not isinstance(urdf, str) or not urdf.strip():
        raise ConfigError(f"model.urdf: expected a file path, got {urdf!r}")
    extra = [k for k in model if k not in ("urdf", "g")]
    if extra:
        raise ConfigError(f"model.{extra[0]}: not allowed beside model.urdf (the URDF gives the "
                          "links); allowed keys beside it: g")
    path = Path(urdf) if Path(urdf).is_absolute() else base_dir / urdf
    links = model_from_urdf(path)
    if "g" in model:
        links["g"] = model["g"]
    return links


def config_from_dict(data: Any, base_dir: str | Path | None = None) -> Config:
    """Build and validate a :class:`Config` from a (possibly partial) mapping.

    Where the mapping sets ``model:`` (a robot of the user's), the robot-dependent fields of
    :data:`AUTO_FIELDS` it leaves out are ``auto``: derived from that robot by ``robot.resolve``.
    ``base_dir`` is where a relative ``model.urdf`` path is looked up (default: the working folder).
    """
    if isinstance(data, dict) and isinstance(data.get("model"), dict):
        data = dict(data)
        if "urdf" in data["model"]:
            data["model"] = _expand_urdf(data["model"], Path(base_dir or "."))
        for dotted in AUTO_FIELDS:
            section, name = dotted.split(".")
            sub = data.get(section, {})
            if isinstance(sub, dict) and name not in sub:
                data[section] = {**sub, name: AUTO}
    if isinstance(data, dict) and data.get("plant") is not None:
        data = {**data, "plant": _plant_over_model(data.get("model"), data["plant"])}
    return _check_combinations(_build(Config, data, ""))


def _check_combinations(cfg: Config) -> Config:
    """Settings that are valid one by one but not together."""
    if cfg.simulation.simulator == "fast" and cfg.simulation.method != "DOP853":
        raise ConfigError(f"simulation.method: {cfg.simulation.method} needs simulation.simulator: "
                          "reference; the fast simulator integrates with DOP853 only")
    if cfg.control.torque_limit is not None:
        if cfg.control.tracking != "computed-torque":
            raise ConfigError("control.torque_limit: needs control.tracking: computed-torque (ideal "
                              "tracking resets the joints by impulsive torques, which no limit bounds)")
        if cfg.simulation.simulator == "fast":
            raise ConfigError("control.torque_limit: the fast simulator does not saturate torques; "
                              "set simulation.simulator: reference (or mujoco)")
    if not cfg.hardware.ideal:
        cfg.hardware.check(cfg.mujoco.timestep, cfg.mujoco.control_rate)
        field = next(f.name for f in dataclasses.fields(HardwareConfig)
                     if getattr(cfg.hardware, f.name) != getattr(HardwareConfig(), f.name))
        if cfg.simulation.simulator not in HARDWARE_SIMULATORS:
            raise ConfigError(f"hardware.{field}: allowed: its ideal default here (a robot's sensing and "
                              f"actuation is modelled on simulation.simulator: "
                              f"{' or '.join(sorted(HARDWARE_SIMULATORS))} only; here "
                              f"{cfg.simulation.simulator})")
        if cfg.control.tracking != "computed-torque":
            raise ConfigError(f"hardware.{field}: allowed: its ideal default under control.tracking: "
                              f"{cfg.control.tracking} (ideal tracking resets the joints by impulsive "
                              "torques, which no motor gives); or set control.tracking: computed-torque")
    slip = cfg.simulation.max_slip
    if slip is not None:
        if cfg.simulation.friction is None:
            raise ConfigError(f"simulation.max_slip: {slip:g}; allowed: null without simulation.friction "
                              "(the cone the stance foot slides on); or set simulation.friction")
        if cfg.simulation.simulator != "fast":
            raise ConfigError(f"simulation.max_slip: {slip:g}; allowed: null on simulation.simulator: "
                              f"{cfg.simulation.simulator} (the sliding foot is the compiled plant's, "
                              "simulator fast; MuJoCo's floor: mujoco.max_slip)")
        if cfg.control.tracking != "computed-torque":
            raise ConfigError(f"simulation.max_slip: {slip:g}; allowed: null under control.tracking: "
                              f"{cfg.control.tracking} (the sliding foot's plant integrates eq. 2 under "
                              "eq. 7's torques); or set control.tracking: computed-torque")
    if cfg.simulation.simulator == "mujoco" and cfg.simulation.friction is not None:
        raise ConfigError(f"simulation.friction: {cfg.simulation.friction:g}; allowed: null on "
                          "simulation.simulator: mujoco (the rigid plants' cone; MuJoCo's floor is "
                          "mujoco.friction)")
    if cfg.simulation.simulator == "mujoco" and cfg.control.tracking != "computed-torque":
        raise ConfigError("simulation.simulator: mujoco needs control.tracking: computed-torque (ideal "
                          "tracking cannot be reproduced with finite torques)")
    if cfg.controller.kind in PEER_KINDS:
        data = config_to_dict(cfg)
        for key, off in PEER_OFF.items():
            value = _at(data, key)
            if (list(value) if isinstance(value, tuple) else value) != off:
                raise ConfigError(f"{key}: {value!r}: controller.kind: {cfg.controller.kind} has no such "
                                  f"part (a foot-placement law, control/peers.py); allowed: {off!r}")
    sim = cfg.simulation.simulator
    # the compiled plant under a robot's hardware (all of eq. 2 at a fixed timestep) does not stop
    # within the step: it takes no sections, as a simulator of neither set
    here = (sim if sim != "fast" or closed_form(sim, cfg.hardware, slip)
            else "fast under hardware: or simulation.max_slip, whose eq.-2 loop does not stop within the "
                 "step")
    for name, times, where in (("controller.sections", cfg.controller.sections, SECTION_SIMULATORS),
                               ("controller.rescue.sections", cfg.controller.rescue.sections,
                                RESCUE_SIMULATORS)):
        if times and here not in where:
            raise ConfigError(f"{name}: allowed: null on this plant (decisions within the step are "
                              f"sampled and taken on simulation.simulator: {' or '.join(sorted(where))} "
                              f"only; here {here})")
    return cfg


def _at(data: dict[str, Any], key: str) -> Any:
    """The value at a dotted ``key`` of a config's mapping."""
    for part in key.split("."):
        data = data[part]
    return data


def _plant_over_model(model: Any, plant: Any) -> dict[str, Any]:
    """``plant:`` completed from ``model:`` key by key; a key ``model:`` does not have is an error."""
    base = config_to_dict(Config(model=_build(ModelConfig, model, "model") if model is not None
                                 else ModelConfig()))["model"]
    if not isinstance(plant, dict):
        raise ConfigError(f"plant: expected a mapping with keys of model: ({', '.join(base)}), got {plant!r}")
    out = {}
    for key, value in plant.items():
        if key not in base:
            name = key if isinstance(key, str) and key.isidentifier() else repr(key)
            raise ConfigError(f"plant.{name}: not a key of model:; allowed keys here: {', '.join(base)} "
                              "(the keys of model:; a URDF is not read here)")
        if isinstance(base[key], dict):
            if not isinstance(value, dict):
                raise ConfigError(f"plant.{key}: expected a mapping, got {value!r}")
            for sub in value:
                if sub not in base[key]:
                    raise ConfigError(f"plant.{key}.{sub}: not a key of model.{key}; allowed: "
                                      f"{', '.join(base[key])}")
            out[key] = {**base[key], **value}
        else:
            out[key] = value
    return {**base, **out}


def load_config(path: str | Path) -> Config:
    """Load ``path`` (YAML) into a validated :class:`Config`; raise ConfigError on any problem.

    Paths inside it (``model.urdf``) are relative to the file's folder.
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"config file not found: {p}")
    try:
        data = yaml.safe_load(p.read_text())
    except RecursionError:
        raise ConfigError(f"{p}: not valid YAML (nested too deeply)") from None
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        line = getattr(getattr(exc, "problem_mark", None), "line", None)
        where = f" (line {line + 1})" if line is not None else ""
        raise ConfigError(f"{p}: not valid YAML{where}") from None
    return config_from_dict(data, p.parent)


def config_to_dict(cfg: Config) -> dict[str, Any]:
    """Plain nested dict (lists for tuples), suitable for YAML."""

    def conv(v: Any) -> Any:
        if dataclasses.is_dataclass(v):
            return {f.name: conv(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, tuple):
            return [conv(x) for x in v]
        return v

    return conv(cfg)


def config_to_yaml(cfg: Config) -> str:
    """The full config as a YAML string (stored as provenance in every artifact)."""
    return yaml.safe_dump(config_to_dict(cfg), sort_keys=False)


def replace(cfg: Any, **changes: Any) -> Any:
    """``dataclasses.replace`` with validation of the result (dotted keys allowed)."""
    data = config_to_dict(cfg)
    for key, value in changes.items():
        node = data
        parts = key.split(".")
        for p in parts[:-1]:
            if node is data and p == "plant" and data.get("plant") is None:
                data["plant"] = copy.deepcopy(data["model"])  # a plant starts as the model
            node = node[p]
        node[parts[-1]] = list(value) if isinstance(value, tuple) else value
    out = _build(type(cfg), data, "")
    return _check_combinations(out) if isinstance(out, Config) else out
