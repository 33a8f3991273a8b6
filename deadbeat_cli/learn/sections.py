"""Step-to-step maps at sections within the step: the paper's "multiple step-to-step maps along
the trajectory", one per section time.

Under ideal tracking the state at a section ``t_k`` after mid-stance is fixed by the mid-stance
plan's foot placement ``a0`` (the actuated joints follow its reference exactly; the mid-stance state
is the 1-D map's) and the stance thigh's ``th1``, ``th1dot`` there; a push before the section shows
as ``th1``, ``th1dot`` off their undisturbed values. So the section's map is
``F_k(a0, th1, th1d, a, p)``: the next mid-stance speed after re-planning to foot placement ``a``
with push-off ``p`` (``sim/fast/sections.py``). It is fitted like eq. 11: control-affine,
``f(z) + g1(z) a + g2(z) p`` with quadratics in ``z = (a0, th1, th1d)`` (plus ``a^2``, ``a p``),
on the squared speed (the ``energy`` target of ``learn.gp``), and a Gaussian process (Matern 5/2,
per-input length scales) on its residual; the valid region is the pass/fail classifier of
``learn.viability`` on the same five inputs. :class:`UndisturbedSection` predicts the undisturbed
``th1``, ``th1d`` at the section from (mid-stance speed, ``a0``): the policy keeps the plan when the
state is close to it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .gp import Box
from .hyper import fit_gpr
from .viability import ValidRegionClassifier

#: the section map's inputs
SECTION_INPUTS = ("mid_stance_foot_placement", "th1", "th1_rate", "foot_placement", "push_off")


def _state_features(z: np.ndarray) -> np.ndarray:
    """Quadratic monomials of z (N, 3): 1, z_i, z_i z_j (i <= j): (N, 10)."""
    cols = [np.ones(len(z))]
    cols += [z[:, i] for i in range(3)]
    cols += [z[:, i] * z[:, j] for i in range(3) for j in range(i, 3)]
    return np.column_stack(cols)


def section_features(X: np.ndarray) -> np.ndarray:
    """Design matrix of the control-affine part: ``[q(z), q(z) a, q(z) p, a^2, a p]`` (N, 32)."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    q = _state_features(X[:, :3])
    a, p = X[:, 3:4], X[:, 4:5]
    return np.hstack([q, q * a, q * p, a * a, a * p])


class _FastMatern:
    """The fitted GP's mean in plain numpy over many rows (Matern 5/2)."""

    def __init__(self, gpr, box: Box):
        k = gpr.kernel_
        self.const = float(k.k1.k1.constant_value)
        ls = np.asarray(k.k1.k2.length_scale, dtype=float)
        self.X = gpr.X_train_ / ls
        self.alpha = np.ravel(gpr.alpha_) * self.const
        self.y_std = float(np.ravel(gpr._y_train_std)[0])
        self.y_mean = float(np.ravel(gpr._y_train_mean)[0])
        self.low = box.low
        self.scale = 1.0 / ((box.high - box.low) * ls)
        self._s5 = math.sqrt(5.0)

    def __call__(self, X: np.ndarray) -> np.ndarray:
        z = (X - self.low) * self.scale
        d2 = (z * z).sum(1)[:, None] + (self.X * self.X).sum(1)[None, :] - 2.0 * z @ self.X.T
        r = self._s5 * np.sqrt(np.maximum(d2, 0.0))
        k = (1.0 + r + r * r / 3.0) * np.exp(-r)
        return self.y_std * (k @ self.alpha) + self.y_mean


@dataclass
class SectionMap:
    """The map of one section (module docstring): ``predict(X)`` (N, 5) -> next speed, and the
    valid-region classifier's ``probability(X)``."""

    time: float
    box: Box
    coef: np.ndarray
    gp: _FastMatern | None
    classifier: ValidRegionClassifier
    scores: dict

    def affine_energy(self, X: np.ndarray) -> np.ndarray:
        return section_features(X) @ self.coef

    def predict(self, X: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(np.asarray(X, dtype=float))
        e = self.affine_energy(X)
        if self.gp is not None:
            e = e + self.gp(X)
        return -np.sqrt(np.maximum(e, 0.0))

    def gains(self, z: np.ndarray) -> tuple[float, float, float, float, float]:
        """The affine part's ``f, g1, g2`` (and the ``a^2``, ``a p`` coefficients) at state z (3,),
        on the squared speed."""
        q = _state_features(np.atleast_2d(z))[0]
        c = self.coef
        return float(q @ c[0:10]), float(q @ c[10:20]), float(q @ c[20:30]), float(c[30]), float(c[31])


@dataclass
class UndisturbedSection:
    """Cubic fits of the undisturbed ``th1``, ``th1d`` at a section from (mid-stance speed, a0)."""

    time: float
    coef: np.ndarray  # (10, 2)
    max_error: float

    @staticmethod
    def features(s: np.ndarray, a: np.ndarray) -> np.ndarray:
        s, a = np.atleast_1d(s), np.atleast_1d(a)
        return np.column_stack([np.ones_like(s), s, a, s * s, s * a, a * a, s**3, s * s * a, s * a * a,
                                a**3])

    def __call__(self, s: float, a: float) -> tuple[float, float]:
        f = np.array([1.0, s, a, s * s, s * a, a * a, s**3, s * s * a, s * a * a, a**3])
        v = f @ self.coef
        return float(v[0]), float(v[1])


def fit_undisturbed(plant, t_sec: float, speed: tuple[float, float], foot_placement: tuple[float, float],
                    n: int = 400, seed: int = 0) -> UndisturbedSection:
    rng = np.random.default_rng(seed)
    x = np.column_stack([rng.uniform(*speed, n), rng.uniform(*foot_placement, n)])
    sec = plant.section_states(x, t_sec)
    ok = sec[:, -1] == 1.0
    F = UndisturbedSection.features(x[ok, 0], x[ok, 1])
    Y = sec[ok][:, [1, 6]]
    coef, *_ = np.linalg.lstsq(F, Y, rcond=None)
    return UndisturbedSection(t_sec, coef, float(np.abs(F @ coef - Y).max()))


def sample_section(plant, t_sec: float, n: int, box_low: np.ndarray, box_high: np.ndarray, *,
                   push_max: float = 24.0, push_height: float = 0.5, min_remaining: float = 0.05,
                   seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` re-planned steps at ``t_sec``: mid-stance (speed, a0) uniform over the 1-D map's box,
    a push U(-push_max, push_max) N s at a uniform time before the section, the new (a, p) uniform
    over the box (one compiled call). Returns (X (reached, 5), failure codes, next speeds)."""
    rng = np.random.default_rng(seed)
    lo, hi = np.asarray(box_low, float), np.asarray(box_high, float)
    x = np.column_stack([rng.uniform(lo[0], hi[0], n), rng.uniform(lo[1], hi[1], n),
                         rng.uniform(lo[1], hi[1], n), rng.uniform(lo[2], hi[2], n)])
    pushes = np.column_stack([rng.uniform(-push_max, push_max, n), np.full(n, push_height),
                              rng.uniform(0.0, t_sec, n)])
    out, sec = plant.section_rows(x, t_sec, pushes, min_remaining)
    ok = sec[:, -1] == 1.0
    X = np.column_stack([x[ok, 1], sec[ok, 1], sec[ok, 6], x[ok, 2], x[ok, 3]])
    fail = out[ok, 0].astype(np.int64)
    nxt = np.where(fail == 0, out[ok, 7], np.nan)
    return X, fail, nxt


def fit_section_map(t_sec: float, X: np.ndarray, failure: np.ndarray, next_speed: np.ndarray, *,
                    gp_points: int = 500, seed: int = 0, test_fraction: float = 0.2,
                    speed_box: tuple[float, float] = (-1.6, -0.6)) -> SectionMap:
    """Fit the section's map on the valid rows whose next speed lies in ``speed_box`` (the 1-D
    map's box, widened: a step that leaves it is not a target) and its classifier on all rows (a
    step ending outside the box counts as not valid)."""
    from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

    rng = np.random.default_rng(seed)
    box = Box(X.min(axis=0), X.max(axis=0))
    good = (failure == 0) & (next_speed >= speed_box[0]) & (next_speed <= speed_box[1])
    idx = np.flatnonzero(good)
    rng.shuffle(idx)
    n_test = int(round(test_fraction * len(idx)))
    te, tr = idx[:n_test], idx[n_test:]
    y = next_speed**2
    coef, *_ = np.linalg.lstsq(section_features(X[tr]), y[tr], rcond=None)
    res = y[tr] - section_features(X[tr]) @ coef
    sub = tr[rng.permutation(len(tr))[:gp_points]]
    kernel = (ConstantKernel(1.0, (1e-4, 1e4)) * Matern(np.ones(5), (0.05, 1e3), nu=2.5)
              + WhiteKernel(1e-6, (1e-10, 1e-1)))
    gpr = fit_gpr(kernel, box.scale(X[sub]), y[sub] - section_features(X[sub]) @ coef, restarts=1,
                  seed=seed)
    gp = _FastMatern(gpr, box)
    clf = ValidRegionClassifier(box, seed=seed).fit(X, good)
    m = SectionMap(float(t_sec), box, coef, gp, clf, {})
    if len(te):
        pred = m.predict(X[te])
        rel = np.abs(pred - next_speed[te]) / np.abs(next_speed[te])
        aff = -np.sqrt(np.maximum(section_features(X[te]) @ coef, 0.0))
        rel_a = np.abs(aff - next_speed[te]) / np.abs(next_speed[te])
        m.scores = {"n_train": int(len(tr)), "n_test": int(len(te)), "gp_points": int(len(sub)),
                    "affine_within_2pct": float(np.mean(rel_a <= 0.02)),
                    "within_1pct": float(np.mean(rel <= 0.01)), "within_2pct": float(np.mean(rel <= 0.02)),
                    "max_rel_error": float(rel.max()), "rms_residual": float(np.sqrt(np.mean(res**2))),
                    "valid_share": float(good.mean()), "classifier_cv_accuracy": clf.cv_accuracy_}
    return m


__all__ = ["SECTION_INPUTS", "SectionMap", "UndisturbedSection", "fit_section_map", "fit_undisturbed",
           "sample_section", "section_features"]
