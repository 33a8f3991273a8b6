"""A robot's senses and motors between MuJoCo's true state and the controller (``hardware:``, issue 31).

The paper's controller "requires estimates of state ... including acceleration"; here it gets only
what a robot's sensors give, compiled into MuJoCo's timestep loop (``loop.step_kernel``):

- **sensors**, sampled at each control tick: joint encoders (white noise, then quantised to the
  resolution), an IMU on the torso (pitch with white noise; a gyro with white noise and a bias
  that drifts as a random walk);
- **estimator**: each joint's angle and rate from a critically damped observer (an alpha-beta
  filter of bandwidth ``rate_cutoff``) on the joint's model: predicted with the acceleration the
  controller expects (eqs. 7-8: ``v`` on the controlled joints, eq. 8's ``th1dd``), corrected by
  the encoder reading. Raw differences are noise: the rate quantum of a resolution ``r`` at rate
  ``f`` is ``r f`` (0.05 rad/s for 5e-5 rad at 1 kHz), and 2e-4 rad of encoder noise differenced
  at 1 kHz is 0.3 rad/s. The torso's rate is the gyro's, its pitch the IMU's as read or, with
  ``pitch_filter``, a complementary filter's (Mahony et al., IEEE TAC 2008, in one axis: the gyro
  integrated, corrected towards the IMU's pitch below the crossover); the stance leg's absolute
  angle ``th0 + th1`` and its rate follow from torso plus joint (``_labels``).
  Without sensor noise or quantisation the estimate is the true state;
- **delay line**: the controller at a tick reads the estimate of ``latency`` ago (whole ticks),
  with ``predict`` carried forward over the latency and the motors' time constant on the joints'
  model (the accelerations the controller expects: a Smith predictor, Smith 1957);
- **motors**: the commanded torque is clipped at the joint's limit and reaches the joint through
  a first-order lag (``motor_time_constant``), every timestep.

All of it is one state vector (:func:`state_size`), carried from one step to the next
(``StepResult.carry``): a walk's filters, delay line and motors run on across its mid-stances.
The first step of a walk starts with the estimate converged on the true state. The layer works in
MuJoCo's joint order ``[torso, hip0, knee0, hip1, knee1]`` (legs, not stance and swing), so a
foot-strike changes nothing in it; :func:`swap_legs` relabels it for the next step, which starts
with leg 0 in stance.
"""

from __future__ import annotations

import math
import zlib

import numpy as np

from ...config import HardwareConfig, MujocoConfig
from ._jit import _jit, _jit_inline
from .impact import _foot_strike
from .torque import _apply

# ---- layout of the hardware settings vector
(_H_ON, _H_SENSE, _H_ND, _H_RES, _H_ENC, _H_IMU, _H_GYRO, _H_DRIFT, _H_FC, _H_LIM_HIP, _H_LIM_KNEE,
 _H_TAU, _H_PITCH, _H_PRED, _H_FCP, _H_GATE) = range(16)
N_H = 16
# ---- layout of the carried state: valid, time of the last sample (s, in the step's clock), gyro
# bias, the last readings (5), the estimate (angles 5, rates 5), the motors' applied and commanded
# torques (4 each, actuators [hip0, knee0, hip1, knee1]), the delay line's head, the count of
# the walk's steps so far (the sensors' noise stream), the accelerations the controller expects
# (joint order), the walk's own noise stream, then the line
(_S_VALID, _S_TLAST, _S_BIAS) = range(3)
_S_QPREV, _S_EQ, _S_EV, _S_APPLIED, _S_CMD = 3, 8, 13, 18, 22
_S_HEAD = 26
_S_COUNT = 27
_S_ACC = 28
_S_WALK = 33
_S_RING = 34
#: an estimate in the delay line: angles (5) and rates (5), joint order
_RING_W = 10


def settings_vector(hw: HardwareConfig, ms: MujocoConfig) -> np.ndarray:
    """The loop's hardware settings from ``hardware:`` (at MuJoCo's timestep and clock)."""
    v = np.zeros(N_H)
    v[_H_ON] = 0.0 if hw.ideal else 1.0
    v[_H_SENSE] = 1.0 if hw.senses else 0.0
    rate = hw.control_rate or ms.control_rate
    v[_H_ND] = round(hw.latency * rate)
    v[_H_RES], v[_H_ENC] = hw.encoder_resolution, hw.encoder_noise
    v[_H_IMU], v[_H_GYRO], v[_H_DRIFT] = hw.imu_noise, hw.gyro_noise, hw.gyro_bias_drift
    v[_H_FC] = hw.rate_cutoff
    v[_H_FCP] = hw.push_cutoff
    v[_H_GATE] = hw.push_gate * math.sqrt(hw.encoder_noise ** 2 + hw.encoder_resolution ** 2 / 12.0)
    v[_H_LIM_HIP], v[_H_LIM_KNEE] = hw.torque_limit if hw.torque_limit is not None else (math.inf, math.inf)
    v[_H_TAU] = hw.motor_time_constant
    v[_H_PITCH] = hw.pitch_filter
    v[_H_PRED] = v[_H_ND] / rate + hw.motor_time_constant if hw.predict else 0.0  # s
    return v


def control_steps(hw: HardwareConfig, ms: MujocoConfig) -> int:
    """Timesteps per control tick: ``hardware.control_rate``, else ``mujoco.control_rate``."""
    return round(1.0 / ((hw.control_rate or ms.control_rate) * ms.timestep))


@_jit
def state_size(hv):
    """Length of the carried state under the settings ``hv`` (its delay line grows with latency)."""
    return _S_RING + _RING_W * (int(hv[_H_ND]) + 1)


def noise_seed(hw: HardwareConfig, hs: np.ndarray) -> int:
    """The sensors' noise seed of a step: ``hardware.seed``, the walk's noise stream
    (:func:`fresh_state`) and the count of the walk's steps before it. Every step of a walk meets
    new noise, and two walks of different streams different noise; every first step of stream 0
    (a sampled row, the gait search's evaluations) the same noise, so the sampled map stays smooth
    in its inputs (common random numbers) instead of drawing new noise for each row."""
    key = int(hs[_S_COUNT]).to_bytes(8, "little")
    if hs[_S_WALK]:
        key += int(hs[_S_WALK]).to_bytes(8, "little")
    return zlib.crc32(key, hw.seed) & 0x7FFFFFFF


def fresh_state(hv: np.ndarray, walk: int = 0) -> np.ndarray:
    """A walk's first state: nothing sensed yet (the first tick initialises on the true state); its
    sensors draw from noise stream ``walk`` (an integer in [0, 2**53))."""
    if not 0 <= walk < 2**53:
        raise ValueError(f"walk: the noise stream must be an integer in [0, 2**53), got {walk}")
    hs = np.zeros(state_size(hv))
    hs[_S_WALK] = float(walk)
    return hs


def carried_state(hv: np.ndarray, carry: np.ndarray | None) -> np.ndarray:
    """A step's layer state: a copy of the last step's ``carry``, or a walk's first state (None);
    a ValueError for a carry of another plant's layout."""
    hs = fresh_state(hv) if carry is None else np.array(carry, dtype=float)
    if len(hs) != state_size(hv):
        raise ValueError(f"carry: {len(hs)} values, this plant's hardware state has "
                         f"{state_size(hv)} (a carry from another plant?)")
    return hs


def warm_rows(run, mid_stance, x: np.ndarray, warm: bool, fail: int, th: int, thd: int,
              width: int) -> np.ndarray:
    """Raw output rows (N, ``width``) of one step per (speed, foot placement, push-off[, foothold
    height]) row of ``x`` by a plant's ``run(th, thd, row of x, carry) -> (output row, layer
    state)``; with
    ``warm`` (``hardware.warm_start``) each from where a walking step with the row's controls ends,
    its speed set to the row's (a row whose first step fails starts fresh). ``fail``, ``th``,
    ``thd``: the row's columns of the failure code and the next mid-stance state."""
    out = np.empty((len(x), width))
    for i, row in enumerate(x):
        s = row[0]
        q, qd = mid_stance(s)
        carry = None
        if warm:
            first, hs = run(q, qd, row, None)
            if first[fail] == 0:
                q = first[th:th + 5].copy()
                qd = first[thd:thd + 5].copy()
                qd[1] = s
                carry = hs
        out[i] = run(q, qd, row, carry)[0]
    return out


@_jit_inline
def _joints(s):
    """The joint-order index (``[torso, hip0, knee0, hip1, knee1]``) of each of the project's
    ``th0..th4`` with leg ``s`` in stance (``controller._measure``'s relabelling)."""
    o = 1 - s
    return (0, 1 + 2 * s, 1 + 2 * o, 2 + 2 * s, 2 + 2 * o)


@_jit_inline
def joint_order(th, thd, s, qpos, qvel):
    """The project's ``th, thd`` (leg ``s`` in stance) in joint order, at ``qpos[2:7]`` and
    ``qvel[2:7]`` (MuJoCo's and the layer's; the inverse of ``torque._measure``)."""
    idx = _joints(s)
    for i in range(5):
        qpos[2 + idx[i]] = th[i]
        qvel[2 + idx[i]] = thd[i]


@_jit_inline
def _labels(e, s, th, thd):
    """An estimate in joint order (angles ``e[0:5]``, rates ``e[5:10]``) as the project's ``th, thd``
    with leg ``s`` in stance."""
    idx = _joints(s)
    for i in range(5):
        th[i] = e[idx[i]]
        thd[i] = e[5 + idx[i]]


@_jit
def sense(hv, hs, qpos, qvel, t, s, th, thd):
    """One control tick at time ``t``: sample the sensors on MuJoCo's state, update the estimate,
    push it into the delay line and write the delayed estimate into ``th, thd`` (the project's
    labels, leg ``s`` in stance)."""
    nd = int(hv[_H_ND])
    ring_n = nd + 1
    noisy = hv[_H_SENSE] != 0.0
    if hs[_S_VALID] == 0.0:  # a walk's first tick: converged on the true state
        for c in range(5):
            hs[_S_QPREV + c] = qpos[2 + c]
            hs[_S_EQ + c] = qpos[2 + c]
            hs[_S_EV + c] = qvel[2 + c]
        for j in range(ring_n):
            base = _S_RING + _RING_W * j
            for c in range(5):
                hs[base + c] = qpos[2 + c]
                hs[base + 5 + c] = qvel[2 + c]
        hs[_S_BIAS] = 0.0
        hs[_S_HEAD] = 0.0
        hs[_S_VALID] = 1.0
        hs[_S_TLAST] = t
    elif t > hs[_S_TLAST]:
        if noisy:
            ts = t - hs[_S_TLAST]
            hs[_S_BIAS] += hv[_H_DRIFT] * math.sqrt(ts) * np.random.standard_normal()
            pitch = qpos[2] + hv[_H_IMU] * np.random.standard_normal()
            rate = qvel[2] + hs[_S_BIAS] + hv[_H_GYRO] * np.random.standard_normal()
            if hv[_H_PITCH] > 0.0:  # complementary: the gyro integrated (trapezoid), the pitch
                kc = min(2.0 * math.pi * hv[_H_PITCH] * ts, 1.0)  # trusted below the crossover
                hs[_S_EQ] = (1.0 - kc) * (hs[_S_EQ] + 0.5 * ts * (hs[_S_EV] + rate)) + kc * pitch
            else:
                hs[_S_EQ] = pitch
            hs[_S_EV] = rate
            wt = 2.0 * math.pi * hv[_H_FC] * ts
            gain_q = min(2.0 * wt, 1.0)  # a critically damped observer of bandwidth rate_cutoff
            gain_v = wt * wt / ts
            wp = 2.0 * math.pi * hv[_H_FCP] * ts  # and of push_cutoff, past the gate
            push_q, push_v = min(2.0 * wp, 1.0), wp * wp / ts
            res = hv[_H_RES]
            for c in range(1, 5):
                q = qpos[2 + c] + hv[_H_ENC] * np.random.standard_normal()
                if res > 0.0:
                    q = res * math.floor(q / res + 0.5)
                a = hs[_S_ACC + c]  # predicted on the joint's model, corrected by the reading
                qh = hs[_S_EQ + c] + ts * (hs[_S_EV + c] + 0.5 * a * ts)
                vh = hs[_S_EV + c] + a * ts
                gq, gv = gain_q, gain_v
                if wp > 0.0 and abs(q - qh) > hv[_H_GATE]:
                    gq, gv = push_q, push_v
                hs[_S_EQ + c] = qh + gq * (q - qh)
                hs[_S_EV + c] = vh + gv * (q - qh)
                hs[_S_QPREV + c] = q
        else:
            for c in range(5):
                hs[_S_EQ + c] = qpos[2 + c]
                hs[_S_EV + c] = qvel[2 + c]
        hs[_S_TLAST] = t
        head = int(hs[_S_HEAD])
        base = _S_RING + _RING_W * head
        for c in range(5):
            hs[base + c] = hs[_S_EQ + c]
            hs[base + 5 + c] = hs[_S_EV + c]
        hs[_S_HEAD] = float((head + 1) % ring_n)
    # the estimate of nd ticks ago: the slot after the newest
    old = (int(hs[_S_HEAD]) + ring_n - 1 - nd) % ring_n
    e = hs[_S_RING + _RING_W * old:_S_RING + _RING_W * (old + 1)]
    d = hv[_H_PRED]
    if d > 0.0:  # predicted to when the torque acts, on the joints' model (Smith 1957)
        e = e.copy()
        for c in range(5):
            a = hs[_S_ACC + c]
            e[c] += d * (e[5 + c] + 0.5 * a * d)
            e[5 + c] += a * d
    _labels(e, s, th, thd)


@_jit
def impact(hv, hs, tab, s, push):
    """The foot-strike as the estimator sees it (the swing foot's contact switch): its rates jump as
    the model's impact with the push-off (eq. 3, ``sim.fast.impact``) says they do from its
    estimate (leg ``s`` in stance until the strike), instead of the observer learning the jump over
    its time constant; the readings correct what the soft contact does otherwise."""
    if hv[_H_SENSE] == 0.0:
        return
    th = np.empty(5)
    thd = np.empty(5)
    _labels(hs[_S_EQ:_S_EV + 5], s, th, thd)
    qd = np.empty(7)
    _foot_strike(tab, th, thd, push, qd, np.empty(2), np.empty(2))
    idx = _joints(s)
    for i in range(5):
        hs[_S_EV + idx[i]] = qd[2 + i]
        hs[_S_ACC + i] = 0.0  # no torques in the torque-off window: no model acceleration known


@_jit_inline
def command(hs, s, tau, acc):
    """The controller's torques on ``th1..th4`` (leg ``s`` in stance) as the motors' commands, and
    the accelerations they should give (``th`` labels) as the estimator's model input."""
    idx = _joints(s)
    for i in range(5):
        hs[_S_ACC + idx[i]] = acc[i]
    _apply(hs[_S_CMD:_S_CMD + 4], s, tau)  # the actuators' order, as the torques go to MuJoCo


@_jit_inline
def actuate(hv, hs, ctrl, dt, s, tau):
    """One timestep of the motors: each command clipped at its joint's limit, through the lag, to
    MuJoCo's ``ctrl``; the applied torques on ``th1..th4`` into ``tau`` (leg ``s`` in stance)."""
    tm = hv[_H_TAU]
    a = 1.0 - math.exp(-dt / tm) if tm > 0.0 else 1.0
    first = hs[_S_VALID] == 1.0  # a walk's first command: the motors already give it (walking on)
    hs[_S_VALID] = 2.0
    for i in range(4):
        lim = hv[_H_LIM_HIP] if i % 2 == 0 else hv[_H_LIM_KNEE]
        cmd = min(max(hs[_S_CMD + i], -lim), lim)
        if tm > 0.0 and not first:
            hs[_S_APPLIED + i] += a * (cmd - hs[_S_APPLIED + i])
        else:
            hs[_S_APPLIED + i] = cmd
        ctrl[i] = hs[_S_APPLIED + i]
    o = 1 - s
    tau[0] = ctrl[2 * s]
    tau[1] = ctrl[2 * o]
    tau[2] = ctrl[2 * s + 1]
    tau[3] = ctrl[2 * o + 1]


@_jit
def actuate_sequence(hv, commands, dt):
    """The motors' applied torques (n, 4) for commanded ones (n, 4, actuator order), one row a
    timestep, from rest (for tests: the saturation and the lag alone)."""
    hs = np.zeros(state_size(hv))
    out = np.empty_like(commands)
    ctrl = np.empty(4)
    tau = np.empty(4)
    for k in range(commands.shape[0]):
        for i in range(4):
            hs[_S_CMD + i] = commands[k, i]
        actuate(hv, hs, ctrl, dt, 0, tau)
        out[k] = ctrl
    return out


@_jit
def end_of_step(hs, t_end):
    """The state for the next step, whose clock starts at this one's mid-stance ``t_end`` with the
    other leg (this step's leg 1) in stance as leg 0."""
    next_clock(hs, t_end)
    swap_legs(hs)


@_jit
def next_clock(hs, t_end):
    """The next step's clock starts at this one's mid-stance ``t_end``; the walk's step count (its
    noise) moves on. The legs keep their labels (a loop that carries MuJoCo's state over)."""
    hs[_S_TLAST] -= t_end
    hs[_S_COUNT] += 1.0


@_jit
def seed_noise(seed):
    """Seed the compiled sensors' noise (numba's generator, apart from numpy's) for a loop that
    calls :func:`sense` from Python."""
    np.random.seed(seed)


@_jit_inline
def motors_off(hs):
    """Command zero torque (the torque-off window after a foot-strike); the motors' lag runs on."""
    for i in range(4):
        hs[_S_CMD + i] = 0.0


@_jit
def swap_legs(hs):
    """Exchange legs 0 and 1 in every joint-order block of the state."""
    for base in (_S_QPREV, _S_EQ, _S_EV, _S_ACC):
        _swap5(hs, base)
    for base in (_S_APPLIED, _S_CMD):
        for k in range(2):
            x = hs[base + k]
            hs[base + k] = hs[base + 2 + k]
            hs[base + 2 + k] = x
    n = (hs.shape[0] - _S_RING) // _RING_W
    for j in range(n):
        _swap5(hs, _S_RING + _RING_W * j)
        _swap5(hs, _S_RING + _RING_W * j + 5)


@_jit_inline
def _swap5(hs, base):
    for k in range(2):
        x = hs[base + 1 + k]
        hs[base + 1 + k] = hs[base + 3 + k]
        hs[base + 3 + k] = x


__all__ = ["N_H", "settings_vector", "control_steps", "state_size", "fresh_state", "carried_state",
           "noise_seed", "sense", "joint_order",
           "impact", "command", "actuate", "actuate_sequence", "end_of_step", "next_clock", "seed_noise",
           "motors_off", "swap_legs", "warm_rows"]
