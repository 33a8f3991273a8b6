"""Foot-strike: eq. 3, a 9x9 KKT solve for the post-impact rates and the impulses on both feet.

The leg swap and, under ideal tracking, the momentum-conserving reset of the actuated rates
(model-notes) that follow it are done by the step (``step``).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import _jit
from .dynamics import _full_dynamics, _trig
from .lapack import _solve
from .tables import _R_A, _R_SCAL, _R_SW


@_jit
def _strike_system(tab, th, thd, xd, push, Kk, rhs, imp_c1):
    """Eq. 3's KKT system ``[[M, -J2^T], [J2, 0]] [qd+; I_C2] = [M qd- + J1^T I_C1; 0]`` into
    ``Kk`` (9, 9) and ``rhs`` (9) (stance foot at the origin, ``qd- = (xd, 0, thd)``: ``xd`` the
    stance foot's slide, 0 when pinned). ``push`` (N s) acts at the trailing foot C1 along the
    stance calf, ``[-sin a13, cos a13]``, into ``imp_c1``."""
    Mth = np.empty((5, 5))
    Mxy = np.empty((2, 5))
    _full_dynamics(tab, th, Mth, Mxy)
    mt = tab[_R_SCAL, 0]
    sa = np.empty(5)
    ca = np.empty(5)
    ad = np.empty(5)
    _trig(tab, th, th, sa, ca, ad)
    J2 = np.zeros((2, 7))
    J2[0, 0] = 1.0
    J2[1, 1] = 1.0
    for j in range(5):
        for k in range(5):
            akj = tab[_R_A + k, j]
            J2[0, 2 + j] += tab[_R_SW, k] * ca[k] * akj
            J2[1, 2 + j] += tab[_R_SW, k] * sa[k] * akj
    M = np.zeros((7, 7))
    M[0, 0] = mt
    M[1, 1] = mt
    for j in range(5):
        for d in range(2):
            M[d, 2 + j] = Mxy[d, j]
            M[2 + j, d] = Mxy[d, j]
        for i in range(5):
            M[2 + i, 2 + j] = Mth[i, j]
    a13 = 0.0
    for j in range(5):
        a13 += tab[_R_A + 3, j] * th[j]
    imp_c1[0] = -push * math.sin(a13)
    imp_c1[1] = push * math.cos(a13)
    for i in range(9):
        rhs[i] = 0.0
        for j in range(9):
            Kk[i, j] = 0.0
    for i in range(7):
        s = 0.0
        for j in range(7):
            Kk[i, j] = M[i, j]
            if j >= 2:
                s += M[i, j] * thd[j - 2]
        if xd != 0.0:
            s += M[i, 0] * xd
        rhs[i] = s
        for d in range(2):
            Kk[i, 7 + d] = -J2[d, i]
            Kk[7 + d, i] = J2[d, i]
    rhs[0] += imp_c1[0]  # J1 = [I2, 0]: the push-off enters the base rows only
    rhs[1] += imp_c1[1]


@_jit
def _foot_strike(tab, th, thd, push, qd_plus, imp_c2, imp_c1):
    """Eq. 3 with the stance foot pinned (:func:`_strike_system`): the post-impact rates ``qd_plus``
    (7: the trailing foot's x, y, then th) and the impulses on the landing and trailing feet."""
    Kk = np.empty((9, 9))
    rhs = np.empty(9)
    _strike_system(tab, th, thd, 0.0, push, Kk, rhs, imp_c1)
    sol = _solve(Kk, rhs)
    for i in range(7):
        qd_plus[i] = sol[i]
    imp_c2[0] = sol[7]
    imp_c2[1] = sol[8]


@_jit
def sliding_strike(tab, th, thd, xd, push, mu, qd_plus, imp_c2, imp_c1):
    """Eq. 3 for a foot that slides, under Coulomb friction ``mu``: the old stance foot sliding at
    ``xd`` before, the landing foot held in the cone. Returns the landing foot's slide rate after.

    If the sticking impulse (the landing foot brought to rest) is within the cone, that is the
    impact and the rate is 0. Otherwise the landing foot slides through the impact (Stronge,
    *Impact Mechanics*, 2000, the sliding-throughout case): its tangential constraint row
    ``J2x qd+ = 0`` is replaced by ``I_x = sigma mu I_y`` (``sigma`` the sticking impulse's
    direction), and its slide rate is ``J2x qd+``. Where that rate is along ``sigma`` no
    consistent slide exists (the impact's form of Painlevé's paradox) and the foot jams: it lands
    stuck, the sticking impulse (``hwloop._slide_start``)."""
    Kk = np.empty((9, 9))
    rhs = np.empty(9)
    _strike_system(tab, th, thd, xd, push, Kk, rhs, imp_c1)
    sol = _solve(Kk, rhs)
    slide = 0.0
    if abs(sol[7]) > mu * sol[8] and sol[8] > 0.0:
        sigma = 1.0 if sol[7] > 0.0 else -1.0
        j2x = Kk[7, :7].copy()
        for i in range(9):
            Kk[7, i] = 0.0
        Kk[7, 7] = 1.0
        Kk[7, 8] = -sigma * mu
        rhs[7] = 0.0
        slid = _solve(Kk, rhs)
        for i in range(7):
            slide += j2x[i] * slid[i]
        if slide * sigma < 0.0:
            sol = slid
        else:
            slide = 0.0
    for i in range(7):
        qd_plus[i] = sol[i]
    imp_c2[0] = sol[7]
    imp_c2[1] = sol[8]
    return slide
