"""The controller a robot would run, compiled: the quintic references (paper 4.1) and computed torque
(eqs. 6-7) on the controller's pinned-foot model (eq. 2), at the state MuJoCo measures.

The kernels reuse the compiled simulator's: ``sim.fast.tracking`` for the references (a matched
reference starts at the phase-start rates, ``control.reference_start``) and ``sim.fast.dynamics``
for eq. 8 (the torso row of eq. 2 gives ``th1dd`` once ``thdd_c = v``) and the actuated rows of
eq. 2 (``tau = (M_theta thdd + h_theta)[1:]``), which together are eq. 7.

MuJoCo's own ``mj_step`` is called from compiled code too (:data:`mj_step`, bound by symbol name to
the ``libmujoco`` the bindings ship), so a whole step runs without Python per timestep.
"""

from __future__ import annotations

import glob
import math
import os

import llvmlite.binding as llvm
import mujoco
import numpy as np
from numba import types

from ..fast._jit import _jit, _jit_inline
from ..fast.dynamics import _accel, _joint_torques
from ..fast.tracking import _controlled


def _load_libmujoco() -> str:
    """Make ``libmujoco``'s symbols visible to compiled code (before any kernel is compiled or
    loaded from the cache); returns the library's path."""
    libs = sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco.so*"))
                  + glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco*.dylib")))
    if not libs:
        raise ImportError("the mujoco package ships no libmujoco shared library here")
    llvm.load_library_permanently(libs[0])
    return libs[0]


LIBMUJOCO = _load_libmujoco()
#: ``void mj_step(const mjModel* m, mjData* d)``, the pointers as integers (``MjModel._address``)
mj_step = types.ExternalFunction("mj_step", types.void(types.uintp, types.uintp))


@_jit_inline
def _measure(qpos, qvel, s, th, thd):
    """The project's ``th, thd`` from MuJoCo's ``qpos = [x, z, th0, hip0, knee0, hip1, knee1]`` with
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
    """Torques on ``th1..th4`` to MuJoCo's actuators ``[hip0, knee0, hip1, knee1]``."""
    o = 1 - s
    ctrl[2 * s] = tau[0]
    ctrl[2 * o] = tau[1]
    ctrl[2 * s + 1] = tau[2]
    ctrl[2 * o + 1] = tau[3]


@_jit_inline
def _bezier(alpha, s, order, out):
    """``control.hzd.bezier``: each row of ``alpha`` (n, M+1) as a Bezier polynomial, its
    ``order``-th derivative (0, 1 or 2) in s at ``s``, into ``out`` (n,)."""
    deg = alpha.shape[1] - 1
    m = deg - order
    scale = 1.0
    for j in range(order):
        scale *= deg - j
    for i in range(alpha.shape[0]):
        acc = 0.0
        binom = 1.0
        for k in range(m + 1):
            if order == 0:
                c = alpha[i, k]
            elif order == 1:
                c = alpha[i, k + 1] - alpha[i, k]
            else:
                c = alpha[i, k + 2] - 2.0 * alpha[i, k + 1] + alpha[i, k]
            acc += c * binom * s ** k * (1.0 - s) ** (m - k)
            binom = binom * (m - k) / (k + 1)
        out[i] = scale * acc


@_jit_inline
def _knee_offset(l1, l2, knee, order):
    """``control.hzd.knee_offset``: the hip-to-foot line's angle beyond the thigh's, or its first or
    second derivative in the knee angle."""
    if order == 0:
        return math.atan2(l2 * math.sin(knee), l1 + l2 * math.cos(knee))
    n = l2 * (l1 * math.cos(knee) + l2)
    d = l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * math.cos(knee)
    if order == 1:
        return n / d
    dn = -l1 * l2 * math.sin(knee)
    return (dn * d - n * 2.0 * dn) / (d * d)


@_jit
def hzd_torque(tab, alpha, theta_plus, span, l1, l2, th, thd, kp, kd, tau, y):
    """Input-output linearisation on the virtual constraints ``y = th_c - h(theta)`` (Westervelt et
    al. 2007, eq. 5.37; ``sim.hzd.io_torque``) on the pinned model ``tab``: the torques on th1..th4
    (into ``tau``) that give ``y'' = -kp y - kd y'``; the outputs into ``y``; returns the phase
    variable's rate.

    With ``theta = th0 + th1 + phi(th3)``, ``y'' = thdd_c - h' sigma - h'' theta'^2 - h' phi'' th3'^2``
    (``sigma = th0'' + th1'' + phi' th3''``), so ``thdd_c = w + h' sigma`` with ``w = v + h''
    theta'^2 + h' phi'' th3'^2``; eq. 8 makes ``th1''`` affine in ``thdd_c`` (``_accel``), which
    leaves one scalar equation for ``sigma``; the torques are then eq. 2's (``_joint_torques``)."""
    p0 = _knee_offset(l1, l2, th[3], 0)
    p1 = _knee_offset(l1, l2, th[3], 1)
    p2 = _knee_offset(l1, l2, th[3], 2)
    s = (th[0] + th[1] + p0 - theta_plus) / span
    h = np.empty(4)
    h1 = np.empty(4)
    h2 = np.empty(4)
    _bezier(alpha, s, 0, h)
    _bezier(alpha, s, 1, h1)
    _bezier(alpha, s, 2, h2)
    rate = thd[0] + thd[1] + p1 * thd[3]
    w = np.empty(4)
    for i in range(4):
        j = 0 if i == 0 else i + 1
        h1[i] /= span
        h2[i] /= span * span
        y[i] = th[j] - h[i]
        yd = thd[j] - h1[i] * rate
        w[i] = -kp * y[i] - kd * yd + h2[i] * rate * rate + h1[i] * p2 * thd[3] * thd[3]
    sa = np.empty(5)
    ca = np.empty(5)
    ad = np.empty(5)
    q = np.zeros(5)
    a0 = _accel(tab, th, thd, q, sa, ca, ad)
    q[0], q[2], q[3], q[4] = h1[0], h1[1], h1[2], h1[3]
    ah = _accel(tab, th, thd, q, sa, ca, ad)
    q[0], q[2], q[3], q[4] = w[0], w[1], w[2], w[3]
    aw = _accel(tab, th, thd, q, sa, ca, ad)
    sigma = (w[0] + aw + p1 * w[2]) / (1.0 - h1[0] - (ah - a0) - p1 * h1[2])
    q[0], q[2], q[3], q[4] = w[0] + h1[0] * sigma, w[1] + h1[1] * sigma, w[2] + h1[2] * sigma, \
        w[3] + h1[3] * sigma
    _accel(tab, th, thd, q, sa, ca, ad)
    _joint_torques(tab, q, sa, ca, ad, tau)
    return rate


__all__ = ["computed_torque", "hzd_torque", "mj_step", "LIBMUJOCO"]
