"""The HZD gait in MuJoCo (issue 32): the virtual constraints tracked by input-output linearisation
on MuJoCo's own steps, a timestep loop in Python (the HZD controller is not compiled).

MuJoCo's model, state layout, strike depth and contact settings are the compiled plant's
(``mjcf``, ``loop.place``, ``plant.STRIKE_DEPTH``). Per control tick the controller measures the
joints of the stance labelling and computes ``sim.hzd.io_torque`` on the pinned model; the strike
is the swing sphere reaching the floor past mid-swing; the torques are off for
``mujoco.torque_off`` while the impact runs through the contact, then the next step's constraints
start from the measured state (``control.hzd.step_constraints``: velocity matching, the event-based
update ``update(post-impact rate)``). A step fails as ``flight`` when the stance sphere rises more
than ``mujoco.lift_off`` above the floor, ``fell_backward`` when the phase rate turns, ``timeout``
past ``t_max``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from ...config import MujocoConfig
from ...control.hzd import VirtualConstraints, phase_rate, step_constraints
from ...model.kinematics import Biped
from ..hzd import io_torque, on_constraints
from .loop import place
from .mjcf import mjcf_from_biped
from .plant import STRIKE_DEPTH


@dataclass(frozen=True)
class MujocoHZDStep:
    """One step (strike to strike): status, time, step length, peak torque, the phase rate at the
    strike that ends it, its mid-stance speed th1_dot, the largest output error (rad)."""

    status: str
    step_time: float
    step_length: float
    peak_torque: float
    strike_rate: float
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


def walk_mujoco(bp: Biped, ms: MujocoConfig, design: VirtualConstraints, rate: float, steps: int, *,
                kp: float = 400.0, kd: float = 40.0, t_max: float = 3.0,
                update: Callable[[np.ndarray, np.ndarray], float] | None = None) -> list[MujocoHZDStep]:
    """Walk ``steps`` steps from the start of ``design`` at post-impact phase rate ``rate``; stops
    at the first failure. ``update(th+, thd+)``: the event-based update at each strike (None: 0)."""
    model = mujoco.MjModel.from_xml_string(mjcf_from_biped(bp, ms))
    data = mujoco.MjData(model)
    p = bp.params
    geo = np.array([p.l1, p.l2, p.c2, ms.foot_radius, p.c0])
    th, thd = on_constraints(design, rate)
    place(data.qpos, data.qvel, geo, th, thd, STRIKE_DEPTH)
    mujoco.mj_forward(model, data)
    dt, every = ms.timestep, ms.control_steps
    off = int(round(ms.torque_off / dt))
    vc, s, out = design, 0, []
    t, tau, peak, err, mid, quiet = 0.0, np.zeros(4), 0.0, 0.0, math.nan, 0
    x_stance = _bottom(data.qpos, s, p.l1, p.l2, ms.foot_radius)[0]
    n = 0
    while len(out) < steps:
        if quiet == 0 and n % every == 0:
            th, thd = _measure(data.qpos, data.qvel, s)
            tau = io_torque(bp, vc, th, thd, kp, kd)[0]
            peak, err = max(peak, float(np.max(np.abs(tau)))), max(err, float(np.max(np.abs(vc.outputs(th)))))
        ctrl = np.zeros(4) if quiet else tau
        o = 1 - s
        data.ctrl[[2 * s, 2 * o, 2 * s + 1, 2 * o + 1]] = ctrl
        before = data.qpos[2] + data.qpos[3 + 2 * s]
        mujoco.mj_step(model, data)
        n += 1
        t += dt
        th, thd = _measure(data.qpos, data.qvel, s)
        if before > 0 >= th[0] + th[1]:
            mid = float(thd[1])
        if quiet:
            quiet -= 1
            if quiet == 0:  # the impact has run through the contact: the next step's constraints
                u = update(th, thd) if update is not None else 0.0
                vc = step_constraints(bp, design, th, thd, u)
            continue
        if _bottom(data.qpos, s, p.l1, p.l2, ms.foot_radius)[1] > ms.lift_off:
            out.append(MujocoHZDStep("flight", t, math.nan, peak, math.nan, mid, err))
            break
        if phase_rate(vc, th, thd) >= 0:
            out.append(MujocoHZDStep("fell_backward", t, math.nan, peak, math.nan, mid, err))
            break
        if t > t_max:
            out.append(MujocoHZDStep("timeout", t, math.nan, peak, math.nan, mid, err))
            break
        x_sw, h_sw = _bottom(data.qpos, o, p.l1, p.l2, ms.foot_radius)
        if vc.s(vc.phase(th)) > 0.5 and h_sw <= -STRIKE_DEPTH:
            x_new = x_sw
            out.append(MujocoHZDStep("ok", t, x_new - x_stance, peak, phase_rate(vc, th, thd), mid, err))
            x_stance, s, quiet = x_new, o, max(off, 1)
            t, peak, err, mid = 0.0, 0.0, 0.0, math.nan
    return out
