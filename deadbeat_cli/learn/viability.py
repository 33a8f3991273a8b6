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

import math
from dataclasses import dataclass

import numpy as np
from joblib import parallel_backend
from scipy.spatial.distance import cdist
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.linear_model import LogisticRegression
from sklearn.model_selection import GridSearchCV, StratifiedKFold, cross_val_predict
from sklearn.svm import SVC

from ..config import closed_form
from ..sim.build import build
from ..sim.step import Failure
from .affine import with_height
from .gp import Box
from .hyper import fit_gpr

#: threads the classifier's cross-validation runs on (the machines this is measured on have two cores;
#: the 80 fits of the 4 x 4 grid on 3,072 Sobol steps: 5.3 s on one thread, 3.5 s on two)
SVM_THREADS = 2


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
        return self.box.scale(with_height(np.asarray(X, dtype=float), len(self.box.low)))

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
        # threads, not processes: libsvm releases the GIL, each fit is tens of ms (a process pool
        # costs more to start), and the folds' results do not depend on how they are scheduled
        with parallel_backend("threading", n_jobs=SVM_THREADS):
            search = GridSearchCV(SVC(kernel="rbf", class_weight=weights), grid, cv=cv,
                                  n_jobs=SVM_THREADS)
            search.fit(Z, y)
            oof = cross_val_predict(SVC(kernel="rbf", class_weight=weights, **search.best_params_),
                                    Z, y, cv=cv, method="decision_function", n_jobs=SVM_THREADS)
        self.svc_ = search.best_estimator_
        self.cv_accuracy_ = float(search.best_score_)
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


@dataclass(frozen=True, eq=False)
class ClassifierMargin:
    """Max-margin's score where no failure margins are readable (MuJoCo's contact, a torque limit):
    the valid-region classifier's SVM decision value, larger the deeper a step lies inside the
    valid region it learnt from pass/fail labels alone (``control.maxmargin.MarginScore``)."""

    classifier: ValidRegionClassifier

    def score(self, X: np.ndarray) -> np.ndarray:
        return self.classifier.decision_function(X)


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


#: the failures whose margins the simulator records (``sim.fast.MARGINS``): a flight (a vertical
#: ground force or foot-strike impulse <= 0) and a swing shorter than allowed
MARGIN_FAILURES = (int(Failure.FLIGHT), int(Failure.SWING_TOO_SHORT))


class MarginClassifier:
    """P(step valid | s, a, p) from each step's failure margins, not its pass/fail outcome alone.

    Every simulated step says how far it kept from a flight and a short swing (``sim.fast.MARGINS``:
    least vertical ground force of each phase, foot-strike impulse, swing time over the shortest
    allowed); each is a smooth function of the inputs, regressed by its own GP on the rows that
    reached it (Matern 5/2, per-input length scales), so the boundary where it crosses zero is
    placed from values on both sides instead of from labels. P(valid) = prod_m Phi(mu_m / sigma_m),
    times the pass/fail SVM (:class:`ValidRegionClassifier`) for the failures without a margin
    (stubbing, falling backward), fitted on the rows that did not fail by flight or a short swing.
    The product treats the conditions as independent, as constrained Bayesian optimisation does
    with its constraints (Gardner et al., ICML 2014; Sui et al., ICML 2015).
    """

    def __init__(self, box: Box, seed: int = 0, restarts: int = 1):
        self.box = box
        self.seed = seed
        self.restarts = restarts

    def fit(self, X: np.ndarray, failure: np.ndarray, margins: np.ndarray) -> MarginClassifier:
        from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

        X = np.asarray(X, dtype=float)
        failure = np.asarray(failure, dtype=np.int64)
        valid = failure == int(Failure.OK)
        if min(valid.sum(), (~valid).sum()) < 2:
            raise ValueError("the valid-region model needs at least 2 valid and 2 failed samples")
        Z = self.box.scale(X)
        self.gps_ = []
        for m in range(margins.shape[1]):
            seen = np.isfinite(margins[:, m])
            if seen.sum() < 3:
                continue
            kernel = (ConstantKernel(1.0) * Matern([0.3] * Z.shape[1], (0.01, 100.0), nu=2.5)
                      + WhiteKernel(1e-4, (1e-8, 1e-1)))
            self.gps_.append(fit_gpr(kernel, Z[seen], margins[seen, m], restarts=self.restarts,
                                     seed=self.seed))
        rest = ~np.isin(failure, MARGIN_FAILURES)
        self.svm_ = None
        if (~valid[rest]).sum() >= 2:
            self.svm_ = ValidRegionClassifier(self.box, seed=self.seed).fit(X[rest], valid[rest])
        return self

    def probability(self, X: np.ndarray) -> np.ndarray:
        """P(valid) at each row of X (N, 3)."""
        from scipy.stats import norm

        X = with_height(np.asarray(X, dtype=float), len(self.box.low))
        Z = self.box.scale(X)
        p = np.ones(len(Z))
        for gp in self.gps_:
            mu, sd = gp.predict(Z, return_std=True)
            p *= norm.cdf(mu / np.maximum(sd, 1e-12))
        if self.svm_ is not None:
            p *= self.svm_.probability(X)
        return p


def margins_readable(cfg) -> bool:
    """Whether the steps of ``cfg``'s samples have margins to read: the fast simulator records
    them, and only without torque limits (it cannot saturate torques) and with ideal ``hardware:``
    (under a robot's hardware the plant is another loop, ``sim.fast.hwplant``)."""
    sim = cfg.simulation
    return closed_form(sim.simulator, cfg.hardware, sim.max_slip) and cfg.control.torque_limit is None


def step_margins(cfg, X: np.ndarray) -> np.ndarray:
    """The ``sim.fast.MARGINS`` (N, 4) of the sampled steps at ``X``: the compiled simulator is
    deterministic, so simulating the rows again gives the margins of the steps that were taken (a
    robot would log them with each step)."""
    from ..sim.fast import CompiledPlant  # noqa: PLC0415 (the simulator is not needed otherwise)

    return CompiledPlant.of(*build(cfg)).failure_margins(X)[1]


def distilled_classifier(box: Box, X: np.ndarray, failure: np.ndarray, margins: np.ndarray,
                         seed: int = 0, n_points: int = 2000) -> ValidRegionClassifier:
    """The pass/fail SVM that the controller reads (fast, plain numpy), fitted on the samples plus
    ``n_points`` uniform points of the box labelled valid where the :class:`MarginClassifier` of the
    same samples gives P >= 0.5 (model compression: Bucilua, Caruana and Niculescu-Mizil, KDD 2006).

    A design that places the boundary from margins steps on few failures near it, too few for an
    SVM on the outcomes alone (measured, budget 200, seed 5: 5.4 % of the steps such an SVM admits
    at P >= 0.9 fail on 20,000 random steps; 0.9 % for this one)."""
    X = np.asarray(X, dtype=float)
    teacher = MarginClassifier(box, seed=seed).fit(X, failure, margins)
    rng = np.random.default_rng(seed)
    extra = box.low + rng.random((n_points, X.shape[1])) * (box.high - box.low)
    labels = np.concatenate([np.asarray(failure) == int(Failure.OK),
                             teacher.probability(extra) >= 0.5])
    return ValidRegionClassifier(box, seed=seed).fit(np.vstack([X, extra]), labels)


#: rows each margin's GP is fitted on (a seeded subset where more reached it): the fit's cost and
#: the decision's (measured on the paper's grid, 668 training steps: 4 GPs on all rows fit in 69 s,
#: on 200 in 7 s; their scores on 2,000 random steps correlate 0.9999 with the all-row model's)
MARGIN_FIT_ROWS = 200


class MarginModel:
    """The step's failure margins (``sim.fast.MARGINS``) as smooth functions of (s, a, p), read by
    ``controller.choose: max-margin`` (``control/maxmargin.py``) to rank controls that reach the
    same target.

    One GP per margin (Matern 5/2, per-input length scales of at least ``gp.MIN_LENGTH_SCALE`` in
    the unit box, so a grid design cannot make it interpolate along its grid lines only), fitted on
    the rows that reached that margin (at most :data:`MARGIN_FIT_ROWS`). ``score`` is the smallest
    normalised margin, ``min_m mu_m(x) / scale_m`` with ``scale_m`` the margin's standard deviation
    over its rows: the step's distance to its nearest failure edge (flight, a short swing) in units
    of how much that margin varies over the box. Only GP means enter, in plain numpy (a decision
    scores its whole family in one pass); :class:`MarginClassifier`'s prod Phi(mu / sigma) needs
    the predictive standard deviations, about 40 ms for 21 rows.
    """

    def __init__(self, box: Box, seed: int = 0, fit_rows: int = MARGIN_FIT_ROWS):
        self.box = box
        self.seed = seed
        self.fit_rows = fit_rows

    def fit(self, X: np.ndarray, margins: np.ndarray) -> MarginModel:
        from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

        from .gp import MIN_LENGTH_SCALE

        Z = self.box.scale(np.asarray(X, dtype=float))
        margins = np.asarray(margins, dtype=float)
        rng = np.random.default_rng(self.seed)
        self.names_: list[int] = []
        self.terms_: list[tuple[np.ndarray, np.ndarray, float, float, float]] = []
        self.alpha_: list[np.ndarray] = []
        self.scale_: list[float] = []
        for m in range(margins.shape[1]):
            seen = np.flatnonzero(np.isfinite(margins[:, m]))
            if len(seen) < 3 or np.ptp(margins[seen, m]) == 0:
                continue
            sub = seen if len(seen) <= self.fit_rows else np.sort(rng.choice(seen, self.fit_rows,
                                                                             replace=False))
            kernel = (ConstantKernel(1.0) * Matern([0.3] * Z.shape[1], (MIN_LENGTH_SCALE, 100.0), nu=2.5)
                      + WhiteKernel(1e-4, (1e-8, 1e-1)))
            gp = fit_gpr(kernel, Z[sub], margins[sub, m], seed=self.seed)
            k = gp.kernel_.k1
            ls = np.asarray(k.k2.length_scale, dtype=float) * np.ones(Z.shape[1])
            self.names_.append(m)
            self.terms_.append((np.ascontiguousarray(gp.X_train_ / ls), ls, float(k.k1.constant_value),
                                float(np.ravel(gp._y_train_mean)[0]), float(np.ravel(gp._y_train_std)[0])))
            self.alpha_.append(np.ravel(gp.alpha_).copy())
            self.scale_.append(float(np.std(margins[seen, m])))
        if not self.terms_:
            raise ValueError("the margin model needs at least 3 steps with each margin read")
        return self

    def means(self, X: np.ndarray) -> np.ndarray:
        """The GP mean of each fitted margin at each row of X: (N, margins), the simulator's units."""
        Z = self.box.scale(np.asarray(X, dtype=float))
        out = np.empty((len(Z), len(self.terms_)))
        for j, ((Xs, ls, const, y_mean, y_std), alpha) in enumerate(zip(self.terms_, self.alpha_,
                                                                           strict=True)):
            r = cdist(Z / ls, Xs)
            r *= math.sqrt(5.0)
            k = np.exp(-r)
            k *= 1.0 + r + r * r / 3.0
            out[:, j] = (y_std * const) * (k @ alpha) + y_mean
        return out

    def score(self, X: np.ndarray) -> np.ndarray:
        """The smallest normalised margin at each row of X (> 0: every margin on its safe side)."""
        return np.min(self.means(X) / np.asarray(self.scale_), axis=1)


def fit_margin_model(box: Box, X: np.ndarray, margins: np.ndarray, seed: int = 0) -> MarginModel:
    """A :class:`MarginModel` of the steps at ``X`` with their ``step_margins``."""
    return MarginModel(box, seed=seed).fit(X, margins)
