"""A GP's predictive variance at one point from its most correlated training rows, compiled.

The exact variance ``k** - k^T K^-1 k`` reads the whole Cholesky factor of ``K`` (n^2 / 2 numbers:
12 MB and about 0.5 ms at n = 1,800), once per decision of the Kalman filter
(``control.filter``). Conditioned instead on the ``m`` training rows whose covariance with the point
is largest, the variance is that of the local approximate GP of Gramacy & Apley (2015, "Local
Gaussian process approximation for large computer experiments", J. Comput. Graph. Stat. 24(2)),
nearest-neighbour variant: never smaller than the exact one (conditioning on fewer observations
cannot lower a Gaussian's variance), and close to it where the other rows are screened off by the
near ones.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _cov(d2: float, const: float, rbf: bool) -> float:
    if rbf:
        return const * math.exp(-0.5 * d2)
    r = math.sqrt(5.0 * d2)
    return const * (1.0 + r + r * r / 3.0) * math.exp(-r)


@njit(cache=True)
def local_variance(k: np.ndarray, Z: np.ndarray, m: int, const: float, nugget: float, jitter: float,
                   rbf: bool) -> float:
    """``const + nugget - k_S^T (K_SS + (nugget + jitter) I)^-1 k_S`` over the ``m`` rows ``S`` of
    largest ``k`` (the point's covariances with the scaled training inputs ``Z``; Matern 5/2 or RBF
    with unit length scales on ``Z``, amplitude ``const``; ``nugget`` the white-noise level,
    ``jitter`` the regression's diagonal ``alpha``); the exact variance when ``m >= len(k)``."""
    n = k.shape[0]
    m = min(m, n)
    cut = np.partition(k, n - m)[n - m]
    idx = np.empty(m, dtype=np.int64)
    j = 0
    for i in range(n):  # the rows above the cut, then rows at it until m
        if k[i] > cut:
            idx[j] = i
            j += 1
    for i in range(n):
        if j == m:
            break
        if k[i] == cut:
            idx[j] = i
            j += 1
    K = np.empty((m, m))
    for a in range(m):
        K[a, a] = const + nugget + jitter
        for b in range(a):
            d2 = 0.0
            for c in range(Z.shape[1]):
                d = Z[idx[a], c] - Z[idx[b], c]
                d2 += d * d
            K[a, b] = K[b, a] = _cov(d2, const, rbf)
    L = np.linalg.cholesky(K)
    v = np.empty(m)
    vv = 0.0
    for a in range(m):  # forward substitution L v = k_S
        s = k[idx[a]]
        for b in range(a):
            s -= L[a, b] * v[b]
        v[a] = s / L[a, a]
        vv += v[a] * v[a]
    return const + nugget - vv
