"""Dormand-Prince 8(5,3) on ``(th1, th1d)``: the tableau of scipy's DOP853, one step, its error
norm, and the quintic Hermite interpolant of a step that the event checks read.

The adaptive step that uses them (a step boundary forced at the end of each quintic, where its jerk
jumps, and an upper step of ``hmax``) is the phase loop of ``phase``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate._ivp import dop853_coefficients as _dop

from ._jit import _jit, _jit_inline
from .dynamics import _accel
from .tracking import _controlled

# ---- Butcher tableau of DOP853 (Hairer, Norsett, Wanner), as in scipy -------------------------
_NS = _dop.N_STAGES  # 12
_A = np.ascontiguousarray(_dop.A[:_NS, :_NS], dtype=np.float64)
_B = np.ascontiguousarray(_dop.B, dtype=np.float64)
_C = np.ascontiguousarray(_dop.C[:_NS], dtype=np.float64)
_E3 = np.ascontiguousarray(_dop.E3, dtype=np.float64)
_E5 = np.ascontiguousarray(_dop.E5, dtype=np.float64)
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0
_ERR_EXP = -1.0 / 8.0


@_jit
def _rk_step(tab, ph, t, y, f, h, K, ynew, th, thd, thdd, sa, ca, ad):
    """One DOP853 step of size h from (t, y) with f = y'(t); K (13, 2) receives the stages.

    The last pass of the loop is the step's end (``ynew``) and f there: one call site of the
    right-hand side, which is inlined (compiled) once."""
    K[0, 0] = f[0]
    K[0, 1] = f[1]
    for s in range(1, _NS + 1):
        d0 = 0.0
        d1 = 0.0
        if s < _NS:
            for j in range(s):
                a = _A[s, j]
                if a != 0.0:
                    d0 += a * K[j, 0]
                    d1 += a * K[j, 1]
            ts = t + _C[s] * h
        else:
            for j in range(_NS):
                d0 += _B[j] * K[j, 0]
                d1 += _B[j] * K[j, 1]
            ts = t + h
        y0 = y[0] + h * d0
        y1 = y[1] + h * d1
        if s == _NS:
            ynew[0] = y0
            ynew[1] = y1
        K[s, 0] = y1
        # dynamics._eval written out, its two kernels inlined here (numba's IR inlining copies
        # the inlined IR once more at each level of nesting)
        _controlled(ts, ph, th, thd, thdd)
        th[1] = y0
        thd[1] = y1
        K[s, 1] = _accel(tab, th, thd, thdd, sa, ca, ad)


@_jit
def _err_norm(K, h, y, ynew, rtol, atol):
    """scipy's DOP853 error norm (the 5th- and 3rd-order estimates combined)."""
    e5n = 0.0
    e3n = 0.0
    for i in range(2):
        sc = atol + max(abs(y[i]), abs(ynew[i])) * rtol
        e5 = 0.0
        e3 = 0.0
        for s in range(_NS + 1):
            e5 += K[s, i] * _E5[s]
            e3 += K[s, i] * _E3[s]
        e5n += (e5 / sc) ** 2
        e3n += (e3 / sc) ** 2
    if e5n == 0.0 and e3n == 0.0:
        return 0.0
    return abs(h) * e5n / math.sqrt((e5n + 0.01 * e3n) * 2.0)


@_jit_inline
def _hermite(t0, h, y0, f0, y1, f1, t):
    """Quintic Hermite interpolant of th1 from (th1, th1d, th1dd) at both ends; (th1, th1d) at t."""
    u = (t - t0) / h
    u2 = u * u
    u3 = u2 * u
    u4 = u3 * u
    u5 = u4 * u
    H0 = 1.0 - 10.0 * u3 + 15.0 * u4 - 6.0 * u5
    H1 = u - 6.0 * u3 + 8.0 * u4 - 3.0 * u5
    H2 = 0.5 * (u2 - 3.0 * u3 + 3.0 * u4 - u5)
    H3 = 10.0 * u3 - 15.0 * u4 + 6.0 * u5
    H4 = -4.0 * u3 + 7.0 * u4 - 3.0 * u5
    H5 = 0.5 * (u3 - 2.0 * u4 + u5)
    D0 = -30.0 * u2 + 60.0 * u3 - 30.0 * u4
    D1 = 1.0 - 18.0 * u2 + 32.0 * u3 - 15.0 * u4
    D2 = 0.5 * (2.0 * u - 9.0 * u2 + 12.0 * u3 - 5.0 * u4)
    D4 = -12.0 * u2 + 28.0 * u3 - 15.0 * u4
    D5 = 0.5 * (3.0 * u2 - 8.0 * u3 + 5.0 * u4)
    hh = h * h
    p = H0 * y0[0] + H1 * h * y0[1] + H2 * hh * f0[1] + H3 * y1[0] + H4 * h * y1[1] + H5 * hh * f1[1]
    v = (D0 * (y0[0] - y1[0]) + D1 * h * y0[1] + D2 * hh * f0[1] + D4 * h * y1[1]
         + D5 * hh * f1[1]) / h
    return p, v
