"""Eq. 8 and the pinned dynamics at a full state: accelerations, mass matrix, joint torques, power.

Only the unactuated stance-thigh angle ``th1`` is integrated: the torso row of the pinned dynamics
(eq. 2, ``B_theta = [0; I4]``) gives the scalar eq. 8,
``M_theta[0, 1] th1dd = -(h_theta[0] + sum_{j in c} M_theta[0, j] thdd_j)``.
The torso row and bias term are written with the coefficient tables of ``model.kinematics``
(every COM is ``sum_k c_bk u(a_k)``), so for ``W = C^T diag(m) C`` and ``mc = C^T m``:

    M_theta = A^T [W_kl cos(a_k - a_l)] A + R^T diag(J) R,
    h_theta = A^T hv,  hv_k = sum_l W_kl sin(a_k - a_l) ad_l^2 + g mc_k sin a_k,
    P_C1,y  = sum_k mc_k (sin a_k add_k + cos a_k ad_k^2) + M g     (ground force, eq. 1 rows 1-2).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import _jit, _jit_inline
from .lapack import _solve
from .tables import _R_A, _R_MC, _R_RJR, _R_SCAL, _R_W
from .tracking import _controlled_at


@_jit_inline
def _trig(tab, th, thd, sa, ca, ad):
    """Sines and cosines of the absolute angles a = A th (kinematics.ANGLE_MATRIX), rates ad = A thd.

    ``a = [th0, th0+th1, th0+th2, th0+th1+th3, th0+th2+th4]``.
    """
    a1 = th[0] + th[1]
    a2 = th[0] + th[2]
    a3 = a1 + th[3]
    a4 = a2 + th[4]
    sa[0] = math.sin(th[0])
    ca[0] = math.cos(th[0])
    sa[1] = math.sin(a1)
    ca[1] = math.cos(a1)
    sa[2] = math.sin(a2)
    ca[2] = math.cos(a2)
    sa[3] = math.sin(a3)
    ca[3] = math.cos(a3)
    sa[4] = math.sin(a4)
    ca[4] = math.cos(a4)
    ad[0] = thd[0]
    ad[1] = thd[0] + thd[1]
    ad[2] = thd[0] + thd[2]
    ad[3] = ad[1] + thd[3]
    ad[4] = ad[2] + thd[4]


@_jit_inline
def _accel(tab, th, thd, thdd, sa, ca, ad):
    """Eq. 8: th1dd from the torso row of eq. 2 with thdd_c prescribed; sets thdd[1], returns it.

    Every absolute angle contains th0 (column 0 of A is ones), so
    ``M_theta[0, j] = RJR[0, j] + sum_k w_k A[k, j]`` with ``w_k = c_k (W c)_k + s_k (W s)_k`` and
    ``h_theta[0] = sum_k hv_k``, ``hv_k = s_k (W (c ad^2))_k - c_k (W (s ad^2))_k + g mc_k s_k``.
    """
    _trig(tab, th, thd, sa, ca, ad)
    g = tab[_R_SCAL, 1]
    # accelerations of the absolute angles without the th1dd contribution
    q0 = thdd[0]
    q2 = thdd[0] + thdd[2]
    num = (tab[_R_RJR, 0] * thdd[0] + tab[_R_RJR, 2] * thdd[2] + tab[_R_RJR, 3] * thdd[3]
           + tab[_R_RJR, 4] * thdd[4])
    m01 = tab[_R_RJR, 1]
    for k in range(5):
        wc = 0.0
        ws = 0.0
        wc2 = 0.0
        ws2 = 0.0
        for m in range(5):
            Wkm = tab[_R_W + k, m]
            a2 = ad[m] * ad[m]
            wc += Wkm * ca[m]
            ws += Wkm * sa[m]
            wc2 += Wkm * ca[m] * a2
            ws2 += Wkm * sa[m] * a2
        w = ca[k] * wc + sa[k] * ws
        hv = sa[k] * wc2 - ca[k] * ws2 + g * tab[_R_MC, k] * sa[k]
        if k == 0 or k == 1:
            acc = q0
        elif k == 2:
            acc = q2
        elif k == 3:
            acc = q0 + thdd[3]
        else:
            acc = q2 + thdd[4]
        num += hv + w * acc
        if k == 1 or k == 3:
            m01 += w
    thdd[1] = -num / m01
    return thdd[1]


@_jit
def _full_dynamics(tab, th, Mth, Mxy):
    """M_theta (5, 5) and M_xy_theta (2, 5) of eqs. 1-2 at ``th``."""
    sa = np.empty(5)
    ca = np.empty(5)
    ad = np.empty(5)
    _trig(tab, th, th, sa, ca, ad)
    D = np.empty((5, 5))
    for k in range(5):
        for m in range(5):
            D[k, m] = tab[_R_W + k, m] * (ca[k] * ca[m] + sa[k] * sa[m])
    for i in range(5):
        for j in range(5):
            s = tab[_R_RJR + i, j]
            for k in range(5):
                aki = tab[_R_A + k, i]
                if aki != 0.0:
                    for m in range(5):
                        s += aki * D[k, m] * tab[_R_A + m, j]
            Mth[i, j] = s
        Mxy[0, i] = 0.0
        Mxy[1, i] = 0.0
        for k in range(5):
            Mxy[0, i] += tab[_R_MC, k] * ca[k] * tab[_R_A + k, i]
            Mxy[1, i] += tab[_R_MC, k] * sa[k] * tab[_R_A + k, i]


@_jit_inline
def _joint_torques(tab, thdd, sa, ca, ad, tau):
    """Eq. 2's actuated torques ``tau = (M_theta thdd + h_theta)[1:]`` (``B_theta = [0; I4]``), N m.

    With the tables of the module docstring, ``tau = A^T z + R^T diag(J) R thdd``, ``z_k = sum_l
    W_kl (cos(a_k - a_l) add_l + sin(a_k - a_l) ad_l^2) + g mc_k sin a_k``, ``add = A thdd``.
    ``sa, ca, ad`` must be those of the state (``_eval`` leaves them so).
    """
    g = tab[_R_SCAL, 1]
    z = np.empty(5)
    for k in range(5):
        zk = g * tab[_R_MC, k] * sa[k]
        for m in range(5):
            add = 0.0
            for j in range(5):
                add += tab[_R_A + m, j] * thdd[j]
            cos_km = ca[k] * ca[m] + sa[k] * sa[m]
            sin_km = sa[k] * ca[m] - ca[k] * sa[m]
            zk += tab[_R_W + k, m] * (cos_km * add + sin_km * ad[m] * ad[m])
        z[k] = zk
    for i in range(1, 5):
        t = 0.0
        for j in range(5):
            t += tab[_R_A + j, i] * z[j] + tab[_R_RJR + i, j] * thdd[j]
        tau[i - 1] = t


@_jit
def _pinned_system(tab, th, thd, tau, Mth, Mxy, b, sa, ca, ad):
    """Eq. 2 with the stance foot pinned as ``M_theta thdd = b``, ``b = B_theta tau - h_theta``
    (``B_theta = [0; I4]``): fills ``Mth`` (5, 5), ``Mxy`` (2, 5), ``b`` (5) and the absolute
    angles' sines, cosines and rates. ``h_theta`` is the torso row of eq. 8 (``h_0 = -M_01 th1dd`` at
    ``thdd_c = 0``) and the actuated rows of the inverse dynamics at zero acceleration
    (:func:`_joint_torques`)."""
    _full_dynamics(tab, th, Mth, Mxy)
    z = np.zeros(5)
    h0 = -Mth[0, 1] * _accel(tab, th, thd, z, sa, ca, ad)  # eq. 8 at thdd_c = 0: M01 th1dd = -h0
    z[1] = 0.0
    hb = np.empty(4)
    _joint_torques(tab, z, sa, ca, ad, hb)
    b[0] = -h0
    for i in range(4):
        b[1 + i] = tau[i] - hb[i]


@_jit
def forward_dynamics(tab, th, thd, tau, thdd):
    """Eq. 2 with the stance foot pinned, solved for ``thdd`` under the joint torques ``tau`` on
    th1..th4: ``M_theta thdd = B_theta tau - h_theta`` (:func:`_pinned_system`)."""
    Mth = np.empty((5, 5))
    Mxy = np.empty((2, 5))
    b = np.empty(5)
    _pinned_system(tab, th, thd, tau, Mth, Mxy, b, np.empty(5), np.empty(5), np.empty(5))
    x = _solve(Mth, b)
    for i in range(5):
        thdd[i] = x[i]


@_jit
def sliding_dynamics(tab, th, thd, tau, ms, thdd):
    """Eqs. 1-2 with the stance foot sliding on the floor under Coulomb friction; returns the foot's
    acceleration ``xdd``, ``thdd`` into ``thdd``.

    The foot is the floating base ``(x, y)`` with ``y = 0``: the base rows are the ground force,
    ``F = M (xdd, 0) + M_xy_theta thdd + c + (0, M g)`` (``c``: the COM's centripetal terms, eq. 1),
    the friction is ``F_x = -ms F_y`` (``ms = mu sign(xd)``, against the slide), and the joint rows
    gain the base's inertial coupling only (a translating base adds no velocity terms there),
    ``M_theta thdd + M_x^T xdd = B_theta tau - h_theta``. Eliminating ``xdd`` leaves one 5x5
    solve, ``(M_theta - M_x^T (M_x + ms M_y) / M) thdd = b + M_x^T (c_x + ms (c_y + M g)) / M``.
    """
    Mth = np.empty((5, 5))
    Mxy = np.empty((2, 5))
    b = np.empty(5)
    sa = np.empty(5)
    ca = np.empty(5)
    ad = np.empty(5)
    _pinned_system(tab, th, thd, tau, Mth, Mxy, b, sa, ca, ad)
    mt = tab[_R_SCAL, 0]
    cx = 0.0
    cy = 0.0
    for k in range(5):
        w2 = tab[_R_MC, k] * ad[k] * ad[k]
        cx -= w2 * sa[k]
        cy += w2 * ca[k]
    rest = (cx + ms * (cy + mt * tab[_R_SCAL, 1])) / mt
    A = np.empty((5, 5))
    for i in range(5):
        for j in range(5):
            A[i, j] = Mth[i, j] - Mxy[0, i] * (Mxy[0, j] + ms * Mxy[1, j]) / mt
        b[i] += Mxy[0, i] * rest
    x = _solve(A, b)
    xdd = -rest
    for i in range(5):
        thdd[i] = x[i]
        xdd -= (Mxy[0, i] + ms * Mxy[1, i]) * x[i] / mt
    return xdd


@_jit_inline
def _power(tab, th, thd, thdd, sa, ca, ad, work):
    """Joint power at the full state: (sum tau_i thd_i, sum max(tau_i thd_i, 0)) over the four
    actuated joints (:func:`_joint_torques`); ``work[2:6]`` keep the peak |tau_i| seen so far."""
    tau = np.empty(4)
    _joint_torques(tab, thdd, sa, ca, ad, tau)
    net = 0.0
    pos = 0.0
    for i in range(4):
        p = tau[i] * thd[i + 1]
        net += p
        if p > 0.0:
            pos += p
        if abs(tau[i]) > work[2 + i]:
            work[2 + i] = abs(tau[i])
    return net, pos


@_jit
def _eval(tab, ph, t, th1, th1d, th, thd, thdd, sa, ca, ad):
    """Full state at phase time t from (th1, th1d); returns th1dd (eq. 8).

    A call, for the evaluations once a phase, an event or a dense sample. The hot loops (the
    integrator's stages, the phase loop's event checks) write its two lines out,
    ``tracking._controlled`` then :func:`_accel`, both inlined there."""
    _controlled_at(t, ph, th, thd, thdd)
    th[1] = th1
    thd[1] = th1d
    return _accel(tab, th, thd, thdd, sa, ca, ad)


@_jit
def _power_at(tab, th, thd, thdd, sa, ca, ad, work):
    """:func:`_power` as a call (the phase loop's event checks inline it), for the phase's start and
    its event."""
    return _power(tab, th, thd, thdd, sa, ca, ad, work)


@_jit
def _dense_row(tab, ph, t, th1, th1d, row, q, qd, qdd, sa, ca, ad, tau):
    """One dense trajectory sample at phase time t under reference ``ph``: ``row`` (15,) =
    (t, th 5, thd 5, tau 4); ``q`` ... ``tau`` are scratch."""
    _eval(tab, ph, t, th1, th1d, q, qd, qdd, sa, ca, ad)
    _joint_torques(tab, qdd, sa, ca, ad, tau)
    write_row(row, t, q, qd, tau)


@_jit_inline
def write_row(row, t, th, thd, tau):
    """A dense trajectory row's first 15 columns: (t, th 5, thd 5, tau 4), every plant's layout."""
    row[0] = t
    for i in range(5):  # (loops, not slice assignments: no shape-mismatch error path to compile)
        row[1 + i] = th[i]
        row[6 + i] = thd[i]
    for i in range(4):
        row[11 + i] = tau[i]
