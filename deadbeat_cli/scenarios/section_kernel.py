"""The section policy's re-plan (``scenarios.sections``) as one compiled kernel: the section map's
affine part and GP mean (``learn.sections.SectionMap.predict``) and its valid-region classifier
(``learn.viability.ValidRegionClassifier.probability``) at one state and a few candidate
(foot placement, push-off) pairs, the push-off solved on the affine part (eq. 13) and corrected by
one Newton step on the full map, and the choice among the candidates.

In numpy each of the two dozen small array operations of a decision costs a microsecond or two
of overhead on a map of a few hundred training rows; compiled, a decision costs about what its
arithmetic does.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: ``out[0]`` of :func:`replan`
KEEP, REPLAN, NONE = 0, 1, 2


@njit(cache=True)
def _features(z: np.ndarray, q: np.ndarray) -> None:
    """Quadratic monomials of the section state (``learn.sections._state_features``)."""
    q[0] = 1.0
    q[1], q[2], q[3] = z[0], z[1], z[2]
    k = 4
    for i in range(3):
        for j in range(i, 3):
            q[k] = z[i] * z[j]
            k += 1


@njit(cache=True)
def _at_state(z, coef, g_low, g_scale, g_X, has_gp, q, aff, gz):
    """The state's share of a decision: the affine part's ``f, g1, g2`` (and the ``a^2``, ``a p``
    coefficients) into ``aff``, and each GP training row's squared scaled distance in the state's
    three inputs into ``gz`` (``q``: room for the monomials)."""
    _features(z, q)
    aff[:] = 0.0
    for k in range(10):
        aff[0] += q[k] * coef[k]
        aff[1] += q[k] * coef[10 + k]
        aff[2] += q[k] * coef[20 + k]
    aff[3], aff[4] = coef[30], coef[31]
    gz[:] = 0.0
    if has_gp:
        for i in range(g_X.shape[0]):
            for j in range(3):
                d = g_X[i, j] - (z[j] - g_low[j]) * g_scale[j]
                gz[i] += d * d


@njit(cache=True)
def _speed(a, p, aff, gz, g_low, g_scale, g_X, g_alpha, g_std, g_mean, has_gp):
    """The map's next speed at (a, p): affine energy plus the GP mean (Matern 5/2), ``-sqrt``."""
    e = aff[0] + aff[1] * a + aff[2] * p + aff[3] * a * a + aff[4] * a * p
    if has_gp:
        ua = (a - g_low[3]) * g_scale[3]
        up = (p - g_low[4]) * g_scale[4]
        acc = 0.0
        for i in range(g_X.shape[0]):
            da = g_X[i, 3] - ua
            dp = g_X[i, 4] - up
            r = math.sqrt(5.0 * (gz[i] + da * da + dp * dp))
            acc += (1.0 + r + r * r / 3.0) * math.exp(-r) * g_alpha[i]
        e += g_std * acc + g_mean
    return -math.sqrt(max(e, 0.0))


@njit(cache=True)
def _probability(a, p, cz, c_low, c_span, c_sv, c_dual, c_b, c_gamma, platt_a, platt_b):
    """The classifier's P(valid) at (a, p): RBF decision function, Platt scaling."""
    va = (a - c_low[3]) / c_span[3]
    vp = (p - c_low[4]) / c_span[4]
    dec = c_b
    for i in range(c_sv.shape[0]):
        da = c_sv[i, 3] - va
        dp = c_sv[i, 4] - vp
        dec += math.exp(-c_gamma * (cz[i] + da * da + dp * dp)) * c_dual[i]
    return 1.0 / (1.0 + math.exp(-(platt_a * dec + platt_b)))


@njit(cache=True)
def replan(coef, g_low, g_scale, g_X, g_alpha, g_std, g_mean, has_gp,
           c_low, c_span, c_sv, c_dual, c_b, c_gamma, platt_a, platt_b,
           z, plan_a, plan_p, grid, ref, p_lo, p_hi, tol, margins, lazy, out):
    """The decision at section state ``z = (a0, th1, th1dot)`` with the plan ``(plan_a, plan_p)``
    (``scenarios.sections.SectionPolicy``): ``out = [KEEP | REPLAN | NONE, a, p, predicted]``.

    KEEP: the plan passes the first margin and reaches ``ref`` within ``tol``. Otherwise each
    foot placement of ``grid`` gets its push-off and prediction; REPLAN: of those passing the first
    margin that any does, the one reaching ``ref`` closest to the plan's foot placement, else the one
    closest to ``ref``; NONE: no candidate passes any margin. ``lazy`` visits the grid nearest the
    plan first and stops at the first candidate that passes the first margin and reaches ``ref``:
    the same choice, in fewer evaluations.
    """
    aff, gz = np.empty(5), np.empty(g_X.shape[0])
    _at_state(z, coef, g_low, g_scale, g_X, has_gp, np.empty(10), aff, gz)
    cz = np.zeros(c_sv.shape[0])
    for i in range(c_sv.shape[0]):
        for j in range(3):
            d = c_sv[i, j] - (z[j] - c_low[j]) / c_span[j]
            cz[i] += d * d
    F0 = _speed(plan_a, plan_p, aff, gz, g_low, g_scale, g_X, g_alpha, g_std, g_mean, has_gp)
    if (_probability(plan_a, plan_p, cz, c_low, c_span, c_sv, c_dual, c_b, c_gamma, platt_a, platt_b)
            >= margins[0] and abs(F0 - ref) <= tol):
        out[0], out[1], out[2], out[3] = KEEP, plan_a, plan_p, F0
        return
    n = grid.shape[0]
    ps, Fs, Ps = np.empty(n), np.empty(n), np.empty(n)
    order = np.argsort(np.abs(grid - plan_a), kind="mergesort")
    r2 = ref * ref
    for m in range(n):
        k = order[m] if lazy else m
        a = grid[k]
        slope = aff[2] + aff[4] * a  # d(energy)/dp on the affine part
        p = plan_p
        if slope != 0.0:
            p = (r2 - (aff[0] + aff[1] * a + aff[3] * a * a)) / slope
            if not math.isfinite(p):
                p = plan_p
        p = min(max(p, p_lo), p_hi)
        e0 = _speed(a, p, aff, gz, g_low, g_scale, g_X, g_alpha, g_std, g_mean, has_gp) ** 2
        p1 = p
        if slope != 0.0:
            dp = (r2 - e0) / slope
            if math.isfinite(dp):
                p1 = min(max(p + dp, p_lo), p_hi)
        ps[k] = p1
        Fs[k] = -math.sqrt(max(e0 + slope * (p1 - p), 0.0))
        Ps[k] = _probability(a, p1, cz, c_low, c_span, c_sv, c_dual, c_b, c_gamma, platt_a, platt_b)
        if lazy and Ps[k] >= margins[0] and abs(Fs[k] - ref) <= tol:
            out[0], out[1], out[2], out[3] = REPLAN, a, p1, Fs[k]
            return
    for margin in margins:
        best, best_d, best_e = -1, math.inf, math.inf
        reach = False
        for k in range(n):
            if Ps[k] < margin:
                continue
            err = abs(Fs[k] - ref)
            if err <= tol:
                d = abs(grid[k] - plan_a)
                if not reach or d < best_d:
                    best, best_d, reach = k, d, True
            elif not reach and err < best_e:
                best, best_e = k, err
        if best >= 0:
            out[0], out[1], out[2], out[3] = REPLAN, grid[best], ps[best], Fs[best]
            return
    out[0], out[1], out[2], out[3] = NONE, plan_a, plan_p, math.nan


@njit(cache=True)
def map_speed(coef, g_low, g_scale, g_X, g_alpha, g_std, g_mean, has_gp, X):
    """The section map's next speed at rows ``X`` (N, 5), as :func:`replan` evaluates it (for the
    tests against ``SectionMap.predict``)."""
    out = np.empty(X.shape[0])
    q, aff, gz = np.empty(10), np.empty(5), np.empty(g_X.shape[0])
    for r in range(X.shape[0]):
        _at_state(X[r, :3], coef, g_low, g_scale, g_X, has_gp, q, aff, gz)
        out[r] = _speed(X[r, 3], X[r, 4], aff, gz, g_low, g_scale, g_X, g_alpha, g_std, g_mean, has_gp)
    return out
