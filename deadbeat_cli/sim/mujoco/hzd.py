"""The HZD gait in MuJoCo (issue 32): the virtual constraints tracked by input-output linearisation
on MuJoCo's own steps, the law compiled and the timestep loop in Python.

MuJoCo's model, state layout, strike depth and contact settings are the compiled plant's
(``mjcf``, ``loop.place``, ``plant.STRIKE_DEPTH``). Per control tick the controller measures the
joints of the stance labelling and computes the IO linearisation on the pinned model (the compiled
``sim.fast.hzd.hzd_torque``, ``sim.hzd.io_torque``'s law); the strike
is the swing sphere reaching the floor past mid-swing; the torques are off for
``mujoco.torque_off`` while the impact runs through the contact, then the next step's constraints
start from the measured state (``control.hzd.step_constraints``: velocity matching, with the
event-based update decided at the mid-stance before). A step fails as ``flight`` when the stance
sphere rises more than ``mujoco.lift_off`` above the floor, ``fell_backward`` when the phase rate
turns, ``hip_below_ground``, ``timeout`` past ``t_max``.

Under ``hardware:`` the law runs on the robot's senses and motors of ``sim.fast.hardware``, the
compiled loop's own functions: at each tick of ``hardware.control_rate`` the sensors are read and
the estimate (delayed by ``latency``) is what the law, the next step's constraints and the
mid-stance decision see; the torques go through the motors' limits and lag every timestep; the
estimator predicts with the accelerations the law expects and sees the foot-strike (eq. 3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from ...config import HardwareConfig, MujocoConfig
from ...control.hzd import VirtualConstraints, phase_rate, step_constraints
from ...model.kinematics import Biped
from ..fast.hardware import (
    actuate,
    carried_state,
    command,
    control_steps,
    fresh_state,
    impact,
    motors_off,
    next_clock,
    noise_seed,
    seed_noise,
    sense,
    settings_vector,
)
from ..fast.hzd import hzd_torque
from ..fast.tables import model_table
from ..hzd import hzd_update, on_design
from ..step import Failure, StepResult
from .loop import _push_share, _torso_push, place
from .mjcf import mjcf_from_biped
from .plant import STRIKE_DEPTH


@dataclass(frozen=True)
class MujocoHZDStep:
    """One step (mid-stance to mid-stance): status, time, step length, peak torque, the mid-stance
    speed th1_dot it ends with, the largest output error (rad)."""

    status: str
    step_time: float
    step_length: float
    peak_torque: float
    mid_stance_speed: float
    max_output_error: float


def _measure(qpos: np.ndarray, qvel: np.ndarray, s: int) -> tuple[np.ndarray, np.ndarray]:
    o = 1 - s
    idx = [2, 3 + 2 * s, 3 + 2 * o, 4 + 2 * s, 4 + 2 * o]
    return qpos[idx].copy(), qvel[idx].copy()


def _bottom(qpos: np.ndarray, leg: int, l1: float, l2: float, r: float) -> tuple[float, float]:
    """Leg ``leg``'s sphere bottom (x, height above the floor)."""
    a = qpos[2] + qpos[3 + 2 * leg]
    b = a + qpos[4 + 2 * leg]
    return (qpos[0] + l1 * math.sin(a) + l2 * math.sin(b),
            qpos[1] - l1 * math.cos(a) - l2 * math.cos(b) - r)


class MujocoHZDPlant:
    """The robot ``bp`` in MuJoCo on HZD constraints, stepped mid-stance to mid-stance as the closed
    loops step a plant (``sim.plant.Plant``): ``foot_placement`` is the final swing-thigh angle the
    step after the next foot-strike aims at (the event-based update), the push-off zero; ``push``
    (impulse N s, height above the hip m, time after mid-stance s) a ``mujoco.push_pulse`` force
    pulse on the torso as the compiled MuJoCo loop applies it. The controller computes on ``model``
    (default ``bp``). MuJoCo's state carries over from one step to the next (the loop hands back
    what the plant returned); :meth:`mid_stance` starts a walk. ``hardware``: the robot's sensing
    and actuation (module docstring; the default is the true state and torques applied at once),
    its state carried from step to step as ``StepResult.carry``."""

    def __init__(self, bp: Biped, ms: MujocoConfig, design: VirtualConstraints, *,
                 model: Biped | None = None, kp: float = 400.0, kd: float = 40.0, t_max: float = 3.0,
                 hardware: HardwareConfig | None = None):
        self.bp, self.ms, self.design, self.model = bp, ms, design, model or bp
        self.kp, self.kd, self.t_max = kp, kd, t_max
        self.hardware = hardware or HardwareConfig()
        self._hw = not self.hardware.ideal
        self._hv = settings_vector(self.hardware, ms)
        self._mj = mujoco.MjModel.from_xml_string(mjcf_from_biped(bp, ms))
        self._data = mujoco.MjData(self._mj)
        p = bp.params
        self._geo = np.array([p.l1, p.l2, p.c2, ms.foot_radius, p.c0])
        self._vc, self._stance, self._x_stance = design, 0, 0.0
        self._tab = model_table(self.model)
        self.max_output_error = 0.0

    def mid_stance(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """The state at mid-stance on the designed constraints with ``th1_dot = speed``, placed."""
        th, thd = on_design(self.design, speed)
        mujoco.mj_resetData(self._mj, self._data)
        place(self._data.qpos, self._data.qvel, self._geo, th, thd, STRIKE_DEPTH)
        mujoco.mj_forward(self._mj, self._data)
        self._vc, self._stance = self.design, 0
        p = self.bp.params
        self._x_stance = _bottom(self._data.qpos, 0, p.l1, p.l2, self.ms.foot_radius)[0]
        return th, thd

    def first_carry(self, walk: int) -> np.ndarray | None:
        """A walk's first ``carry`` with its sensors on noise stream ``walk`` (None without a
        robot's sensing), as ``MujocoPlant.first_carry``."""
        return fresh_state(self._hv, walk) if self._hw else None

    def _fail(self, failure: Failure, t: float) -> StepResult:
        return StepResult(failure, np.full(5, np.nan), np.full(5, np.nan), failure_time=t)

    def step(self, th: np.ndarray, thd: np.ndarray, foot_placement: float, push_off: float, *,
             push: np.ndarray | None = None, carry: np.ndarray | None = None, **within: object) -> StepResult:
        update = hzd_update(self.design, foot_placement, within)
        m, d, ms, p = self._mj, self._data, self.ms, self.bp.params
        dt, every = ms.timestep, control_steps(self.hardware, ms)
        off = max(int(round(ms.torque_off / dt)), 1)
        pushing = push is not None and push[0] != 0.0
        s, vc = self._stance, self._vc
        t, tau, peak, quiet, n, strike_t, length = 0.0, np.zeros(4), np.zeros(4), 0, 0, math.nan, math.nan
        work, y, alpha = 0.0, np.zeros(4), np.ascontiguousarray(vc.alpha, dtype=float)
        hw, hv = self._hw, self._hv
        hs = carried_state(hv, carry)
        eth, ethd, acc, applied = np.empty(5), np.empty(5), np.zeros(5), np.zeros(4)
        if hw:
            seed_noise(noise_seed(self.hardware, hs))
        while True:
            tick = n % every == 0
            if hw and tick:
                sense(hv, hs, d.qpos, d.qvel, t, s, eth, ethd)
            if quiet == 0 and tick:
                th, thd = (eth.copy(), ethd.copy()) if hw else _measure(d.qpos, d.qvel, s)
                hzd_torque(self._tab, alpha, vc.theta_plus, vc.span, vc.l1, vc.l2, th, thd, self.kp,
                           self.kd, tau, y, acc)
                if hw:
                    command(hs, s, tau, acc)
                self.max_output_error = max(self.max_output_error, float(np.max(np.abs(y))))
            o = 1 - s
            if hw:
                actuate(hv, hs, d.ctrl, dt, s, applied)
            else:
                applied[:] = 0.0 if quiet else tau
                d.ctrl[[2 * s, 2 * o, 2 * s + 1, 2 * o + 1]] = applied
            peak = np.maximum(peak, np.abs(applied))
            d.xfrc_applied[:] = 0.0
            if pushing:
                share = _push_share(t, dt, push[2], ms.push_pulse)
                if share > 0:
                    _torso_push(d.qpos, d.xfrc_applied, self._geo, share * push[0] / ms.push_pulse, push[1])
            before = d.qpos[2] + d.qpos[3 + 2 * s]
            mujoco.mj_step(m, d)
            n += 1
            t += dt
            th, thd = _measure(d.qpos, d.qvel, s)
            work += dt * max(float(applied @ thd[1:]), 0.0)
            if quiet:
                quiet -= 1
                if quiet == 0:  # the impact has run through the contact: this step's constraints
                    if hw:  # from the estimate of the window's end
                        sense(hv, hs, d.qpos, d.qvel, t, s, eth, ethd)
                    seen, seen_d = (eth.copy(), ethd.copy()) if hw else (th, thd)
                    vc = step_constraints(self.model, self.design, seen, seen_d, update)
                    alpha = np.ascontiguousarray(vc.alpha, dtype=float)
                continue
            if math.isfinite(strike_t) and before > 0 >= th[0] + th[1]:  # the next mid-stance
                self._vc, self._stance = vc, s
                sensed = None
                if hw:  # what the controller knows at mid-stance: its estimate of the last tick
                    sensed = np.concatenate([eth, ethd])
                    next_clock(hs, t)
                return StepResult(Failure.OK, th, thd, step_time=t, swing_time=strike_t,
                                  phase_b_time=t - strike_t, step_length=length, peak_torque=peak,
                                  positive_work=work, push_off_work=0.0, sensed=sensed,
                                  carry=hs if hw else None)
            if _bottom(d.qpos, s, p.l1, p.l2, ms.foot_radius)[1] > ms.lift_off:
                return self._fail(Failure.FLIGHT, t)
            if phase_rate(vc, th, thd) >= 0:
                return self._fail(Failure.FELL_BACKWARD, t)
            if d.qpos[1] <= 0:
                return self._fail(Failure.HIP_BELOW_GROUND, t)
            if t > self.t_max:
                return self._fail(Failure.TIMEOUT, t)
            x_sw, h_sw = _bottom(d.qpos, o, p.l1, p.l2, ms.foot_radius)
            if not math.isfinite(strike_t) and vc.s(vc.phase(th)) > 0.5 and h_sw <= -STRIKE_DEPTH:
                length, self._x_stance = x_sw - self._x_stance, x_sw
                if hw:  # the estimator sees the strike (no push-off here); the motors go quiet
                    impact(hv, hs, self._tab, s, 0.0)
                    motors_off(hs)
                strike_t, s, quiet = t, o, off


def walk_mujoco(bp: Biped, ms: MujocoConfig, design: VirtualConstraints, speed: float, steps: int, *,
                kp: float = 400.0, kd: float = 40.0) -> list[MujocoHZDStep]:
    """``steps`` undisturbed steps from mid-stance at ``th1_dot = speed`` on the designed
    constraints (no update); stops at the first failure."""
    plant = MujocoHZDPlant(bp, ms, design, kp=kp, kd=kd)
    th, thd = plant.mid_stance(speed)
    a = float(design.alpha[1, -1])
    out = []
    for _ in range(steps):
        plant.max_output_error = 0.0
        r = plant.step(th, thd, a, 0.0)
        out.append(MujocoHZDStep(r.status, r.step_time, r.step_length, float(np.nanmax(r.peak_torque)),
                                 r.next_speed, plant.max_output_error))
        if not r.ok:
            break
        th, thd = r.th, r.thd
    return out
