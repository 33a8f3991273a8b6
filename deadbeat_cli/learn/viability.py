"""The valid region of the step-to-step map: a classifier of which (s, a, p) give a step that works.

The samples keep every failed step with its reason (paper 4.2); a support-vector classifier with an
RBF kernel on the box-scaled inputs (the GP's scaling) separates valid from failed steps. Its
decision values become probabilities by Platt scaling (Platt 1999): a logistic fit on
out-of-fold decision values, so the probabilities are not those of points the SVM was trained on.
C and the kernel width are chosen by stratified 5-fold cross-validation. A failed step weighs
``failure_weight`` (4) times a valid one in the SVM's loss: a step the classifier wrongly admits can
make the biped fall, one it wrongly refuses only narrows the controls (measured on the paper's grid:
weight 1 admits up to 3.8 % failing steps at P >= 0.9 over five split seeds, weight 4 at most 1.9 %).

The controller searches only controls whose probability of a valid step is at least
``controller.valid_probability`` (control/deadbeat.py).
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.linear_model import LogisticRegression
from sklearn.model_selection import GridSearchCV, StratifiedKFold, cross_val_predict
from sklearn.svm import SVC

from .gp import Box


class ValidRegionClassifier(ClassifierMixin, BaseEstimator):
    """P(step valid | s, a, p): RBF SVM on box-scaled inputs with Platt-scaled probabilities."""

    def __init__(self, box: Box | None = None, seed: int = 0, failure_weight: float = 4.0,
                 C_grid: tuple[float, ...] = (1.0, 10.0, 100.0, 1000.0),
                 gamma_grid: tuple[float, ...] = (1.0, 3.0, 10.0, 30.0)):
        self.box = box
        self.seed = seed
        self.failure_weight = failure_weight
        self.C_grid = C_grid
        self.gamma_grid = gamma_grid

    def _z(self, X: np.ndarray) -> np.ndarray:
        return self.box.scale(np.asarray(X, dtype=float))

    def fit(self, X: np.ndarray, valid: np.ndarray) -> ValidRegionClassifier:
        y = np.asarray(valid, dtype=bool).astype(int)
        if y.min() == y.max():
            raise ValueError("the valid-region classifier needs both valid and failed samples")
        Z = self._z(X)
        n_splits = int(min(5, np.bincount(y).min()))
        if n_splits < 2:
            raise ValueError("the valid-region classifier needs at least 2 samples of each outcome")
        cv = StratifiedKFold(n_splits=n_splits, shuffle=True, random_state=self.seed)
        weights = {0: self.failure_weight, 1: 1.0}
        grid = {"C": list(self.C_grid), "gamma": list(self.gamma_grid)}
        search = GridSearchCV(SVC(kernel="rbf", class_weight=weights), grid, cv=cv, n_jobs=1)
        search.fit(Z, y)
        self.svc_ = search.best_estimator_
        self.cv_accuracy_ = float(search.best_score_)
        oof = cross_val_predict(SVC(kernel="rbf", class_weight=weights, **search.best_params_), Z, y,
                                cv=cv, method="decision_function")
        platt = LogisticRegression(C=1e6).fit(oof[:, None], y)
        self.platt_ = (float(platt.coef_[0, 0]), float(platt.intercept_[0]))
        # the decision function in plain numpy (the controller's hot path)
        self.sv_ = np.ascontiguousarray(self.svc_.support_vectors_)
        self.dual_ = np.ravel(self.svc_.dual_coef_).copy()
        self.b_ = float(self.svc_.intercept_[0])
        self.gamma_ = float(self.svc_.gamma)
        self.classes_ = np.array([0, 1])
        return self

    def decision_function(self, X: np.ndarray) -> np.ndarray:
        Z = np.atleast_2d(self._z(X))
        d2 = ((Z[:, None, :] - self.sv_[None, :, :]) ** 2).sum(axis=2)
        return np.exp(-self.gamma_ * d2) @ self.dual_ + self.b_

    def probability(self, X: np.ndarray) -> np.ndarray:
        """P(valid) at each row of X (N, 3)."""
        a, b = self.platt_
        return 1.0 / (1.0 + np.exp(-(a * self.decision_function(X) + b)))

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        p = self.probability(X)
        return np.column_stack([1.0 - p, p])

    def predict(self, X: np.ndarray) -> np.ndarray:
        return (self.probability(X) >= 0.5).astype(int)


def classifier_scores(clf: ValidRegionClassifier, X: np.ndarray, valid: np.ndarray,
                      min_probability: float) -> dict[str, float | int]:
    """Accuracy at P = 0.5 and, at the controller's margin, the false-valid rate: the share of the
    steps the controller would allow (P >= margin) that actually fail."""
    valid = np.asarray(valid, dtype=bool)
    p = clf.probability(X)
    allowed = p >= min_probability
    false_valid = int(np.sum(allowed & ~valid))
    return {
        "n": int(len(valid)),
        "accuracy": float(np.mean((p >= 0.5) == valid)),
        "min_valid_probability": float(min_probability),
        "allowed": int(allowed.sum()),
        "false_valid": false_valid,
        "false_valid_rate": float(false_valid / max(int(allowed.sum()), 1)),
        "missed_valid_rate": float(np.sum(~allowed & valid) / max(int(valid.sum()), 1)),
    }
