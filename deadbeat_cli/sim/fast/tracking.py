"""The controlled coordinates in closed form: quintic references plus the tracking error (paper 4.1).

Under computed torque control (eqs. 4-7) the controlled coordinates ``th_c = [th0, th2, th3, th4]``
obey the closed-loop error dynamics ``e'' + Kd e' + Kp e = 0`` about their quintic references
(paper 4.1), so they are known in closed form:

- ``tracking: ideal``: ``e = 0``; ``th_c`` are the references exactly (positions, rates and
  accelerations of the quintic);
- ``tracking: computed-torque``: ``e(0) = 0`` (each reference starts at the phase-start position) and
  ``e'(0)`` is the phase-start rate of ``th_c`` (the rates left by the impact of eq. 3), so
  ``e(t) = e'(0) exp(-s t) S(t)`` with ``s = Kd / 2`` and ``S(t) = sinh(r t) / r``, ``t`` or
  ``sin(r t) / r`` for the over-, critically and under-damped cases (``r^2 = |s^2 - Kp|``).

A reference re-planned at a section within the phase (:func:`_replan_vector`, the paper's
"multiple step-to-step maps along the trajectory") starts on the actual position, rate and
acceleration of ``th_c`` there (under computed torque the measured ones, so the error is zero from
then on) and is a quintic to the new target at rest: continuous in position, rate and acceleration.
"""

from __future__ import annotations

import math

from ._jit import _jit, _jit_force, _jit_inline
from .tables import (
    _CTRL,
    _P_A0,
    _P_HASV,
    _P_HIGH,
    _P_LOW,
    _P_MATCH,
    _P_Q,
    _P_R0,
    _P_R1,
    _P_RISER,
    _P_RP,
    _P_SIG,
    _P_T,
    _P_T0,
    _P_TP,
    _P_V0,
    _P_V1,
)


@_jit_inline
def _damped(t, sig, q):
    """``E, E', E''`` of ``e = e'(0) E(t)``, the solution of e'' + Kd e' + Kp e = 0, e(0) = 0, e'(0) = 1.

    ``E = exp(-sig t) S(t)`` with ``S'' = q S``, ``S(0) = 0``, ``S'(0) = 1`` (``sig = Kd/2``,
    ``q = sig^2 - Kp``); series near critical damping.
    """
    x = q * t * t
    if abs(x) < 1e-3:
        S = t * (1.0 + x * (1.0 / 6.0 + x * (1.0 / 120.0 + x / 5040.0)))
        Sd = 1.0 + x * (0.5 + x * (1.0 / 24.0 + x / 720.0))
    elif q > 0.0:
        r = math.sqrt(q)
        S = math.sinh(r * t) / r
        Sd = math.cosh(r * t)
    else:
        r = math.sqrt(-q)
        S = math.sin(r * t) / r
        Sd = math.cos(r * t)
    ex = math.exp(-sig * t)
    return ex * S, ex * (Sd - sig * S), ex * (q * S - 2.0 * sig * Sd + sig * sig * S)


@_jit_inline
def _controlled(t, ph, th, thd, thdd):
    """Fill th_c, thd_c, thdd_c at phase time ``t``: quintic reference (paper 4.1) plus error e(t).

    With ``_P_MATCH`` the reference itself starts at the rates ``v0`` (``control.reference``'s
    ``H`` basis, ``x += v0 T H(t / T)``) and the error is zero; else ``e = v0 E(t)``. A re-planned
    reference (``_P_RP``) is :func:`_replanned`.
    """
    if ph[_P_RP] != 0.0:
        _replanned(t, ph, th, thd, thdd)
        return
    T = ph[_P_T]
    if t >= T:
        P, V, Acc = 1.0, 0.0, 0.0
        H, Hd, Hdd = 0.0, 0.0, 0.0
    elif t <= 0.0:
        P, V, Acc = 0.0, 0.0, 0.0
        H, Hd, Hdd = 0.0, 1.0, 0.0
    else:
        s = t / T
        s1 = 1.0 - s
        P = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
        V = 30.0 * s * s * s1 * s1 / T
        Acc = 60.0 * s * s1 * (1.0 - 2.0 * s) / (T * T)
        s2 = s * s
        H = T * (s - s2 * s * (6.0 - 8.0 * s + 3.0 * s2))
        Hd = 1.0 - s2 * (18.0 - 32.0 * s + 15.0 * s2)
        Hdd = (-36.0 * s + 96.0 * s2 - 60.0 * s2 * s) / T
    E, Ed, Edd = 0.0, 0.0, 0.0
    if ph[_P_MATCH] != 0.0:
        E, Ed, Edd = H, Hd, Hdd
    elif ph[_P_HASV] != 0.0:
        E, Ed, Edd = _damped(t, ph[_P_SIG], ph[_P_Q])
    tp = ph[_P_TP]
    F, Fd, Fdd = 0.0, 0.0, 0.0
    if tp >= 0.0 and t >= tp:  # a push's rate jump at tp, damped by the PD law from e(tp) = 0
        F, Fd, Fdd = _damped(t - tp, ph[_P_SIG], ph[_P_Q])
    for k in range(4):
        j = 0 if k == 0 else k + 1  # th_c = [th0, th2, th3, th4]
        r0 = ph[_P_R0 + k]
        d = ph[_P_R1 + k] - r0
        v0 = ph[_P_V0 + k]
        v1 = ph[_P_V1 + k]
        th[j] = r0 + d * P + v0 * E + v1 * F
        thd[j] = d * V + v0 * Ed + v1 * Fd
        thdd[j] = d * Acc + v0 * Edd + v1 * Fdd


@_jit
def _controlled_at(t, ph, th, thd, thdd):
    """:func:`_controlled` as a call: for the uses once a phase or a step (the right-hand side of
    eq. 8 inlines it)."""
    _controlled(t, ph, th, thd, thdd)


@_jit_force
def _replanned(t, ph, th, thd, thdd):
    """th_c on a reference re-planned at phase time ``T0``: ``x = r0 + d P(s) + v0 D H(s) + a0 D^2 G(s)``,
    ``s = (t - T0) / D``, ``D = T - T0``, with the quintics ``P`` (0 -> 1), ``H`` (unit start rate) and
    ``G`` (unit start acceleration, ``s^2/2 - 3 s^3/2 + 3 s^4/2 - s^5/2``), all at rest at ``s = 1``; a
    later push adds its damped rate jump as in :func:`_controlled`."""
    T0 = ph[_P_T0]
    T = ph[_P_T]
    D = T - T0
    if t >= T:
        P, V, Acc = 1.0, 0.0, 0.0
        H, Hd, Hdd = 0.0, 0.0, 0.0
        G, Gd, Gdd = 0.0, 0.0, 0.0
    elif t <= T0:
        P, V, Acc = 0.0, 0.0, 0.0
        H, Hd, Hdd = 0.0, 1.0, 0.0
        G, Gd, Gdd = 0.0, 0.0, 1.0
    else:
        s = (t - T0) / D
        s1 = 1.0 - s
        s2 = s * s
        s3 = s2 * s
        P = s3 * (10.0 - 15.0 * s + 6.0 * s2)
        V = 30.0 * s2 * s1 * s1 / D
        Acc = 60.0 * s * s1 * (1.0 - 2.0 * s) / (D * D)
        H = D * (s - s3 * (6.0 - 8.0 * s + 3.0 * s2))
        Hd = 1.0 - s2 * (18.0 - 32.0 * s + 15.0 * s2)
        Hdd = (-36.0 * s + 96.0 * s2 - 60.0 * s3) / D
        G = D * D * s2 * (0.5 - 1.5 * s + 1.5 * s2 - 0.5 * s3)
        Gd = D * s * (1.0 - 4.5 * s + 6.0 * s2 - 2.5 * s3)
        Gdd = 1.0 - 9.0 * s + 18.0 * s2 - 10.0 * s3
    tp = ph[_P_TP]
    F, Fd, Fdd = 0.0, 0.0, 0.0
    if tp >= 0.0 and t >= tp:
        F, Fd, Fdd = _damped(t - tp, ph[_P_SIG], ph[_P_Q])
    for k in range(4):
        j = 0 if k == 0 else k + 1
        r0 = ph[_P_R0 + k]
        d = ph[_P_R1 + k] - r0
        v0 = ph[_P_V0 + k]
        a0 = ph[_P_A0 + k]
        v1 = ph[_P_V1 + k]
        th[j] = r0 + d * P + v0 * H + a0 * G + v1 * F
        thd[j] = d * V + v0 * Hd + a0 * Gd + v1 * Fd
        thdd[j] = d * Acc + v0 * Hdd + a0 * Gdd + v1 * Fdd


@_jit
def _replan_vector(t, th, thd, thdd, target, duration, kp, kd, ph):
    """A reference re-planned at phase time ``t`` (:func:`_replanned`) from the actual th_c, its rates
    and accelerations there (``th``, ``thd``, ``thdd``: the full 5-vectors) to ``target`` (4) at rest,
    lasting ``duration``."""
    for k in range(4):
        ph[_P_R0 + k] = th[_CTRL[k]]
        ph[_P_R1 + k] = target[k]
        ph[_P_V0 + k] = thd[_CTRL[k]]
        ph[_P_A0 + k] = thdd[_CTRL[k]]
        ph[_P_V1 + k] = 0.0
    ph[_P_T0] = t
    ph[_P_T] = t + duration
    ph[_P_SIG] = 0.5 * kd
    ph[_P_Q] = 0.25 * kd * kd - kp
    ph[_P_HASV] = 0.0
    ph[_P_MATCH] = 0.0
    ph[_P_TP] = -1.0
    ph[_P_RP] = 1.0
    _flat(ph)


@_jit_inline
def _flat(ph):
    """Flat ground under the swing foot (the terrain guards off)."""
    ph[_P_RISER] = 0.0
    ph[_P_LOW] = 0.0
    ph[_P_HIGH] = 0.0


@_jit
def _phase_vector(start, target, duration, rates, kp, kd, ph, matched):
    """References from ``start`` (th_c at phase start) to ``target``; with ``matched`` starting at
    the start rates of th_c (zero error), else at rest with e'(0) = the start rates."""
    hasv = 0.0
    for k in range(4):
        ph[_P_R0 + k] = start[_CTRL[k]]
        ph[_P_R1 + k] = target[k]
        ph[_P_V0 + k] = rates[_CTRL[k]]
        if rates[_CTRL[k]] != 0.0:
            hasv = 1.0
    ph[_P_T] = duration
    ph[_P_SIG] = 0.5 * kd
    ph[_P_Q] = 0.25 * kd * kd - kp
    ph[_P_HASV] = hasv
    ph[_P_MATCH] = 1.0 if matched and hasv != 0.0 else 0.0
    for k in range(4):
        ph[_P_V1 + k] = 0.0
        ph[_P_A0 + k] = 0.0
    ph[_P_TP] = -1.0
    ph[_P_RP] = 0.0
    ph[_P_T0] = 0.0
    _flat(ph)
