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
def _foot_strike(tab, th, thd, push, qd_plus, imp_c2, imp_c1):
    """Eq. 3: ``[[M, -J2^T], [J2, 0]] [qd+; I_C2] = [M qd- + J1^T I_C1; 0]`` (stance foot at the origin).

    ``push`` (N s) acts at the trailing foot C1 along the stance calf, ``[-sin a13, cos a13]``.
    """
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
    Kk = np.zeros((9, 9))
    rhs = np.zeros(9)
    for i in range(7):
        s = 0.0
        for j in range(7):
            Kk[i, j] = M[i, j]
            if j >= 2:
                s += M[i, j] * thd[j - 2]
        rhs[i] = s
        for d in range(2):
            Kk[i, 7 + d] = -J2[d, i]
            Kk[7 + d, i] = J2[d, i]
    rhs[0] += imp_c1[0]  # J1 = [I2, 0]: the push-off enters the base rows only
    rhs[1] += imp_c1[1]
    sol = _solve(Kk, rhs)
    for i in range(7):
        qd_plus[i] = sol[i]
    imp_c2[0] = sol[7]
    imp_c2[1] = sol[8]
