"""The HZD controller compiled (issue 32): input-output linearisation on the virtual constraints
(``control.hzd``; Westervelt et al. 2007, eq. 5.37), the law MuJoCo's HZD plant runs
(``sim.mujoco.hzd``), and the computed-torque plant under it (``sim.hzd.ComputedTorqueHZDPlant``):
eq. 2 of the robot with the torques the law computes on the controller's model.

The law's and the plant's dynamics are the compiled simulator's (``dynamics``: eq. 8's torso row,
the mass matrix, the actuated torques; ``events``: the guards' values; ``pushes``: a push's
impulse), so each piece of physics has one implementation; ``sim.hzd.io_torque`` (matrices of
``model.dynamics``) is the independent reading the tests hold them to.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import _jit, _jit_inline
from .dynamics import _accel, _joint_torques
from .events import _EV_FORCE, _EV_HIP, _EV_MID, _EV_SWING, _N_EV, _events_under
from .tables import _N_PH

#: the guards' values :func:`hzd_rhs` writes: swing-foot height (m), the phase variable's rate
#: (rad/s), hip height (m), the stance foot's vertical force (N), ``th0 + th1`` (rad)
G_SWING, G_RATE, G_HIP, G_FORCE, G_MID = range(5)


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
def hzd_torque(tab, alpha, theta_plus, span, l1, l2, th, thd, kp, kd, tau, y, acc):
    """Input-output linearisation on the virtual constraints ``y = th_c - h(theta)`` (Westervelt et
    al. 2007, eq. 5.37; ``sim.hzd.io_torque``) on the pinned model ``tab``: the torques on th1..th4
    (into ``tau``) that give ``y'' = -kp y - kd y'``; the outputs into ``y``; the accelerations
    ``thdd`` they give on the model into ``acc`` (a robot's estimator predicts with them,
    ``sim.fast.hardware``); returns the phase variable's rate.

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
    for j in range(5):
        acc[j] = q[j]
    return rate



@_jit
def hzd_rhs(tab, mtab, alpha, theta_plus, span, l1, l2, kp, kd, x, xd, tau, y, g):
    """Eq. 2 of the robot ``tab`` (stance foot pinned) under :func:`hzd_torque` computed on the
    model ``mtab``: ``xd = [thd, thdd]`` at ``x = [th, thd]``, the torques into ``tau``, the outputs
    into ``y``, the guards' values into ``g`` (``G_*``); ``thdd`` from ``dynamics.forward_dynamics``."""
    th = x[:5].copy()
    thd = x[5:].copy()
    g[G_RATE] = hzd_torque(mtab, alpha, theta_plus, span, l1, l2, th, thd, kp, kd, tau, y, np.empty(5))
    thdd = np.empty(5)
    gv = np.empty(_N_EV)
    _events_under(tab, np.zeros(_N_PH), th, thd, tau, thdd, gv)  # (flat ground)
    for i in range(5):
        xd[i] = thd[i]
        xd[5 + i] = thdd[i]
    g[G_SWING] = gv[_EV_SWING]
    g[G_HIP] = gv[_EV_HIP]
    g[G_FORCE] = gv[_EV_FORCE]
    g[G_MID] = gv[_EV_MID]
