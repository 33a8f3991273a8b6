"""The controller a robot runs, compiled: the quintic references (paper 4.1) and computed torque
(eqs. 6-7) on the controller's pinned-foot model (eq. 2) at the state it reads, for the plants that
integrate the torques (MuJoCo's loop, ``sim.mujoco.loop``, and the rigid plant's, ``hwloop``).

The kernels reuse the compiled simulator's: ``tracking`` for the references (a matched reference
starts at the phase-start rates, ``control.reference_start``) and ``dynamics`` for eq. 8 (the torso
row of eq. 2 gives ``th1dd`` once ``thdd_c = v``) and the actuated rows of eq. 2 (``tau = (M_theta
thdd + h_theta)[1:]``), which together are eq. 7. The joint order ``[torso, hip0, knee0, hip1,
knee1]`` (legs, not stance and swing) is MuJoCo's and the hardware layer's (``hardware``).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import _jit, _jit_inline
from .dynamics import _accel, _joint_torques
from .tracking import _controlled


@_jit_inline
def _measure(qpos, qvel, s, th, thd):
    """The project's ``th, thd`` from the joint-order ``qpos = [x, z, th0, hip0, knee0, hip1, knee1]`` with
    leg ``s`` in stance: ``th = [th0, hip_s, hip_o, knee_s, knee_o]``."""
    o = 1 - s
    th[0] = qpos[2]
    th[1] = qpos[3 + 2 * s]
    th[2] = qpos[3 + 2 * o]
    th[3] = qpos[4 + 2 * s]
    th[4] = qpos[4 + 2 * o]
    thd[0] = qvel[2]
    thd[1] = qvel[3 + 2 * s]
    thd[2] = qvel[3 + 2 * o]
    thd[3] = qvel[4 + 2 * s]
    thd[4] = qvel[4 + 2 * o]


@_jit
def computed_torque(tab, ph, t, th, thd, kp, kd, limit, tau, acc):
    """Eqs. 6-7 at the measured ``(th, thd)``: ``v = r'' + Kd (r' - thd_c) + Kp (r - th_c)`` about the
    phase's reference ``ph`` at phase time ``t``, then the torques on th1..th4 (N m, each clipped at
    ``+-limit``) that give ``thdd_c = v`` on the pinned model ``tab`` (``sim.fast.tables``); the
    accelerations they give on the model (``thdd_c = v`` and eq. 8's ``th1dd``) into ``acc``.

    ``_controlled`` writes the reference plus the closed-form tracking error of a reference started at
    rest; that error solves the PD law's error equation, so ``v`` is the same as about the bare
    reference.
    """
    r = np.empty(5)
    rd = np.empty(5)
    rdd = np.zeros(5)
    _controlled(t, ph, r, rd, rdd)
    for j in (0, 2, 3, 4):
        rdd[j] += kd * (rd[j] - thd[j]) + kp * (r[j] - th[j])
    sa = np.empty(5)
    ca = np.empty(5)
    ad = np.empty(5)
    _accel(tab, th, thd, rdd, sa, ca, ad)  # eq. 8: th1dd with thdd_c = v
    _joint_torques(tab, rdd, sa, ca, ad, tau)
    for j in range(5):  # the accelerations the controller expects (the estimator's model input)
        acc[j] = rdd[j]
    if limit < math.inf:
        for i in range(4):
            tau[i] = min(max(tau[i], -limit), limit)


@_jit_inline
def _apply(ctrl, s, tau):
    """Torques on ``th1..th4`` to the actuators (MuJoCo's order) ``[hip0, knee0, hip1, knee1]``."""
    o = 1 - s
    ctrl[2 * s] = tau[0]
    ctrl[2 * o] = tau[1]
    ctrl[2 * s + 1] = tau[2]
    ctrl[2 * o + 1] = tau[3]


__all__ = ["computed_torque"]
