"""The control-affine quadratic model of the step-to-step map (paper 3.4, eq. 11).

``F_affine(s, a, p) = f(s) + g1(s) a + g2(s) p`` with ``f, g1, g2`` quadratics in the mid-stance
speed ``s``: nine coefficients, found by linear least squares.

With the next foothold's height ``h`` as a fourth input (``sample.height_range``) the drift gains
``h (b0 + b1 s)``: eleven coefficients. Chosen by measurement on 1,035 valid steps of a 4,096-point
Sobol design of the box with heights within +-5 cm, scored on 500 valid steps of 2,000 random ones
(affine part alone, test RMSE rad/s): no height term 0.078; ``h`` 0.060; ``h, h s`` 0.059; adding
``h s^2`` or ``h^2`` nothing; ``h a`` and ``h p`` 0.053, but they would make the control gains
``g1, g2`` depend on the height, and with the GP on the residual they gain nothing measurable
(``learn/gp``). So ``g1(s), g2(s)`` stay the paper's and the height is a known drift.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin


def affine_features(X: np.ndarray) -> np.ndarray:
    """Design matrix (N, 9): ``[1, s, s^2, a, a s, a s^2, p, p s, p s^2]``; with a fourth column
    ``h`` (the foothold height) (N, 11): and ``[h, h s]``."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    s, a, p = X[:, 0], X[:, 1], X[:, 2]
    one = np.ones_like(s)
    cols = [one, s, s * s, a, a * s, a * s * s, p, p * s, p * s * s]
    if X.shape[1] == 4:
        h = X[:, 3]
        cols += [h, h * s]
    return np.column_stack(cols)


def with_height(X: np.ndarray, n_features: int) -> np.ndarray:
    """Rows for a model of ``n_features`` inputs: 3-column rows get the height 0 for a 4-input
    model; a 3-input model refuses a height other than 0 (it never saw one)."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    if X.shape[1] == n_features:
        return X
    if n_features == 4 and X.shape[1] == 3:
        return np.column_stack([X, np.zeros(len(X))])
    if n_features == 3 and X.shape[1] == 4:
        if np.any(X[:, 3] != 0.0):
            raise ValueError("this map was fitted on flat ground (3 inputs): a foothold height "
                             "other than 0 needs a fit with sample.height_range")
        return X[:, :3]
    raise ValueError(f"inputs must have {n_features} columns, got {X.shape[1]}")


def _quad(c: np.ndarray, s: np.ndarray | float) -> np.ndarray | float:
    return c[0] + c[1] * s + c[2] * s * s


class ControlAffineModel(RegressorMixin, BaseEstimator):
    """Least-squares fit of eq. 11's affine part; ``X`` columns: speed, foot placement, push-off."""

    def fit(self, X: np.ndarray, y: np.ndarray) -> ControlAffineModel:
        A = affine_features(X)
        y = np.asarray(y, dtype=float).ravel()
        if len(y) < A.shape[1]:
            raise ValueError(f"the control-affine model needs at least {A.shape[1]} valid points, "
                             f"got {len(y)}")
        coef, *_ = np.linalg.lstsq(A, y, rcond=None)
        self.coef_ = coef
        self.n_features_in_ = int(np.atleast_2d(X).shape[1])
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

    @property
    def h_coef_(self) -> np.ndarray:
        """Coefficients ``[b0, b1]`` of the height drift ``h (b0 + b1 s)`` (zeros on flat ground)."""
        return self.coef_[9:11] if len(self.coef_) > 9 else np.zeros(2)

    def f(self, s: np.ndarray | float) -> np.ndarray | float:
        return _quad(self.f_coef_, s)

    def g1(self, s: np.ndarray | float) -> np.ndarray | float:
        return _quad(self.g1_coef_, s)

    def g2(self, s: np.ndarray | float) -> np.ndarray | float:
        return _quad(self.g2_coef_, s)

    def predict(self, X: np.ndarray) -> np.ndarray:
        """Vectorised ``F_affine`` at the rows of ``X`` (3 or 4 columns, :func:`with_height`)."""
        return affine_features(with_height(X, getattr(self, "n_features_in_", 3))) @ self.coef_
