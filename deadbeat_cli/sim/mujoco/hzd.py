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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from ...config import MujocoConfig
from ...control.hzd import VirtualConstraints, phase_rate, step_constraints
from ...model.kinematics import Biped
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
    what the plant returned); :meth:`mid_stance` starts a walk."""

    def __init__(self, bp: Biped, ms: MujocoConfig, design: VirtualConstraints, *,
                 model: Biped | None = None, kp: float = 400.0, kd: float = 40.0, t_max: float = 3.0):
        self.bp, self.ms, self.design, self.model = bp, ms, design, model or bp
        self.kp, self.kd, self.t_max = kp, kd, t_max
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

    def _fail(self, failure: Failure, t: float) -> StepResult:
        return StepResult(failure, np.full(5, np.nan), np.full(5, np.nan), failure_time=t)

    def step(self, th: np.ndarray, thd: np.ndarray, foot_placement: float, push_off: float, *,
             push: np.ndarray | None = None, **within: object) -> StepResult:
        update = hzd_update(self.design, foot_placement, within)
        m, d, ms, p = self._mj, self._data, self.ms, self.bp.params
        dt, every = ms.timestep, ms.control_steps
        off = max(int(round(ms.torque_off / dt)), 1)
        pushing = push is not None and push[0] != 0.0
        s, vc = self._stance, self._vc
        t, tau, peak, quiet, n, strike_t, length = 0.0, np.zeros(4), np.zeros(4), 0, 0, math.nan, math.nan
        work, y, alpha = 0.0, np.zeros(4), np.ascontiguousarray(vc.alpha, dtype=float)
        while True:
            if quiet == 0 and n % every == 0:
                th, thd = _measure(d.qpos, d.qvel, s)
                hzd_torque(self._tab, alpha, vc.theta_plus, vc.span, vc.l1, vc.l2, th, thd, self.kp,
                           self.kd, tau, y)
                peak = np.maximum(peak, np.abs(tau))
                self.max_output_error = max(self.max_output_error, float(np.max(np.abs(y))))
            o = 1 - s
            d.ctrl[[2 * s, 2 * o, 2 * s + 1, 2 * o + 1]] = 0.0 if quiet else tau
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
            if not quiet:
                work += dt * max(float(tau @ thd[1:]), 0.0)
            if quiet:
                quiet -= 1
                if quiet == 0:  # the impact has run through the contact: this step's constraints
                    vc = step_constraints(self.model, self.design, th, thd, update)
                    alpha = np.ascontiguousarray(vc.alpha, dtype=float)
                continue
            if math.isfinite(strike_t) and before > 0 >= th[0] + th[1]:  # the next mid-stance
                self._vc, self._stance = vc, s
                return StepResult(Failure.OK, th, thd, step_time=t, swing_time=strike_t,
                                  phase_b_time=t - strike_t, step_length=length, peak_torque=peak,
                                  positive_work=work, push_off_work=0.0)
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
