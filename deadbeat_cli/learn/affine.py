"""The control-affine quadratic model of the step-to-step map (paper 3.4, eq. 11).

``F_affine(s, a, p) = f(s) + g1(s) a + g2(s) p`` with ``f, g1, g2`` quadratics in the mid-stance
speed ``s``: nine coefficients, found by linear least squares.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin


def affine_features(X: np.ndarray) -> np.ndarray:
    """Design matrix (N, 9): ``[1, s, s^2, a, a s, a s^2, p, p s, p s^2]``."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    s, a, p = X[:, 0], X[:, 1], X[:, 2]
    one = np.ones_like(s)
    return np.column_stack([one, s, s * s, a, a * s, a * s * s, p, p * s, p * s * s])


def _quad(c: np.ndarray, s: np.ndarray | float) -> np.ndarray | float:
    return c[0] + c[1] * s + c[2] * s * s


class ControlAffineModel(RegressorMixin, BaseEstimator):
    """Least-squares fit of eq. 11's affine part; ``X`` columns: speed, foot placement, push-off."""

    def fit(self, X: np.ndarray, y: np.ndarray) -> ControlAffineModel:
        A = affine_features(X)
        y = np.asarray(y, dtype=float).ravel()
        if len(y) < 9:
            raise ValueError(f"the control-affine model needs at least 9 valid points, got {len(y)}")
        coef, *_ = np.linalg.lstsq(A, y, rcond=None)
        self.coef_ = coef
        self.n_features_in_ = 3
        return self

    @property
    def f_coef_(self) -> np.ndarray:
        """Coefficients ``[a0, a1, a2]`` of ``f(s) = a0 + a1 s + a2 s^2``."""
        return self.coef_[0:3]

    @property
    def g1_coef_(self) -> np.ndarray:
        """Coefficients of ``g1(s)``, the foot-placement gain."""
        return self.coef_[3:6]

    @property
    def g2_coef_(self) -> np.ndarray:
        """Coefficients of ``g2(s)``, the push-off gain."""
        return self.coef_[6:9]

    def f(self, s: np.ndarray | float) -> np.ndarray | float:
        return _quad(self.f_coef_, s)

    def g1(self, s: np.ndarray | float) -> np.ndarray | float:
        return _quad(self.g1_coef_, s)

    def g2(self, s: np.ndarray | float) -> np.ndarray | float:
        return _quad(self.g2_coef_, s)

    def predict(self, X: np.ndarray) -> np.ndarray:
        """Vectorised ``F_affine`` at the rows of ``X``."""
        return affine_features(X) @ self.coef_
