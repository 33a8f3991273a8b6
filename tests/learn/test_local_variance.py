"""The local GP variance (learn/local_variance.py): the exact posterior variance when it conditions
on every row, and never below it when it conditions on fewer (Gramacy & Apley 2015)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.distance import cdist

from deadbeat_cli.learn.local_variance import local_variance

CONST, WHITE, JITTER = 0.7, 1e-4, 1e-10


def _cov(r2: np.ndarray, rbf: bool) -> np.ndarray:
    if rbf:
        return CONST * np.exp(-0.5 * r2)
    r = np.sqrt(5.0 * r2)
    return CONST * (1.0 + r + r * r / 3.0) * np.exp(-r)


@pytest.mark.parametrize("rbf", [False, True])
def test_local_variance_bounds_the_exact_one(rbf: bool) -> None:
    rng = np.random.default_rng(0)
    Z = rng.random((300, 3)) * 4.0
    K = _cov(cdist(Z, Z) ** 2, rbf) + (WHITE + JITTER) * np.eye(len(Z))
    for x in rng.random((20, 3)) * 4.0:
        k = _cov(cdist(x[None], Z)[0] ** 2, rbf)
        exact = CONST + WHITE - k @ np.linalg.solve(K, k)
        whole = local_variance(k, Z, len(Z), CONST, WHITE, JITTER, rbf)
        assert whole == pytest.approx(exact, rel=1e-6, abs=1e-12)
        small, large = (local_variance(k, Z, m, CONST, WHITE, JITTER, rbf) for m in (16, 64))
        assert small >= large - 1e-12 and large >= exact - 1e-12  # fewer rows: never less variance
        assert large <= CONST + WHITE and math.isfinite(small)
