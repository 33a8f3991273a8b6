"""Gaussian-process error model and the combined map ``F_bar = F_affine + F_error`` (eq. 11).

The GP models the residual of the affine fit over (s, a, p), or (s, a, p, h) with the foothold
height, scaled to the training box, with an anisotropic RBF or Matern 5/2 kernel, a constant mean
(scikit-learn's ``normalize_y``: the paper's "constant basis") and a white-noise term.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, Matern, WhiteKernel

from .affine import ControlAffineModel, with_height
from .hyper import fit_gpr

#: length scales (in the unit box) below this are not allowed: on gridded data (the paper's grid
#: has 9 foot placements, spacing 0.125) a length scale of 0.002 fits every training row and
#: interpolates only along the grid lines; a test split drawn from the same grid cannot see it,
#: but 2,000 random held-out steps do (26 % within 2 % instead of 99.5 %: bench/designs.py)
MIN_LENGTH_SCALE = 0.05


def make_kernel(kind: str, dim: int = 3) -> object:
    """``C * k(l_s, l_a, l_p[, l_h]) + White``, k RBF or Matern 5/2 over the unit box."""
    ls = np.ones(dim)
    bounds = (MIN_LENGTH_SCALE, 1e3)
    base = RBF(ls, bounds) if kind == "rbf" else Matern(ls, bounds, nu=2.5)
    return ConstantKernel(1.0, (1e-4, 1e6)) * base + WhiteKernel(1e-6, (1e-10, 1e-1))


@dataclass(frozen=True)
class Box:
    """The training box: lower and upper bounds of (speed, foot placement, push-off[, height])."""

    low: np.ndarray
    high: np.ndarray

    def scale(self, X: np.ndarray) -> np.ndarray:
        return (np.atleast_2d(X) - self.low) / (self.high - self.low)

    def contains(self, X: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        X = np.atleast_2d(X)
        span = self.high - self.low
        return np.all((X >= self.low - tol * span) & (X <= self.high + tol * span), axis=1)


class GPErrorModel:
    """scikit-learn GaussianProcessRegressor on the affine residual, inputs scaled to ``box``."""

    def __init__(self, box: Box, kernel: str = "matern52", restarts: int = 10, seed: int = 0,
                 theta: np.ndarray | None = None):
        self.box = box
        self.kernel = kernel
        self.restarts = restarts
        self.seed = seed
        self.theta = theta  # fixed log-hyperparameters (no optimisation), e.g. from an earlier fit

    def fit(self, X: np.ndarray, residual: np.ndarray) -> GPErrorModel:
        """Hyperparameters by type-II maximum likelihood (``learn.hyper``: scikit-learn's objective
        and starts, on subsets of a few hundred rows), then exact conditioning on every row."""
        self.gpr_ = fit_gpr(make_kernel(self.kernel, np.shape(X)[1]), self.box.scale(X),
                            np.asarray(residual, dtype=float), restarts=self.restarts, seed=self.seed,
                            theta=self.theta)
        return self

    def predict(self, X: np.ndarray, return_std: bool = False):
        return self.gpr_.predict(self.box.scale(with_height(X, len(self.box.low))),
                                 return_std=return_std)


@dataclass(frozen=True)
class Prediction:
    """``F_bar`` at N rows: mean, GP standard deviation and whether each row is inside the box."""

    mean: np.ndarray
    std: np.ndarray
    affine: np.ndarray
    in_box: np.ndarray


class FastGP:
    """The GP mean without scikit-learn's per-call overhead: precomputed weights, plain numpy.

    Same numbers as ``GaussianProcessRegressor.predict`` (to rounding): ``y_mean + y_std *
    (k(x, X_train) @ alpha)``; the white-noise term does not enter a test-train covariance.
    """

    def __init__(self, gpr: GaussianProcessRegressor, box: Box):
        k = gpr.kernel_
        base = k.k2 if isinstance(k.k1, WhiteKernel) else k.k1.k2
        if isinstance(base, Matern) and base.nu != 2.5:
            raise ValueError(f"FastGP supports Matern nu=2.5 only, got nu={base.nu}")
        self.const = float(k.k1.k1.constant_value)
        self.rbf = isinstance(base, RBF) and not isinstance(base, Matern)
        self.dim = len(box.low)
        self.ls = np.asarray(base.length_scale, dtype=float) * np.ones(self.dim)
        self.X = gpr.X_train_ / self.ls  # as scikit-learn scales them
        self.alpha = np.ravel(gpr.alpha_)
        self.y_std = float(np.ravel(gpr._y_train_std)[0])
        self.y_mean = float(np.ravel(gpr._y_train_mean)[0])
        self.box = box
        self._span = box.high - box.low
        n = len(self.X)
        self._Xt = np.ascontiguousarray(self.X.T)  # one contiguous column per input
        self._d = np.empty(n)
        self._r, self._k, self._t = np.empty(n), np.empty(n), np.empty(n)
        self._sqrt5 = math.sqrt(5.0)

    def __call__(self, x: np.ndarray) -> float:
        """GP mean at one point ``x = (s, a, p)`` (or ``(s, a, p, h)`` for a fit with heights).

        Bit for bit the arithmetic of scikit-learn's ``predict`` on one row (the same elementwise
        operations in the same order, the same BLAS call for the final product), but with
        preallocated buffers: the fitted GP's weights are large and cancel (its mean is a sum of
        terms of order 1e8 here), so any other order would change the result at the 1e-8 level.
        """
        z = (np.asarray(x, dtype=float) - self.box.low) / self._span / self.ls
        d, r, k = self._d, self._r, self._k
        Xt = self._Xt
        for j in range(self.dim):  # ((d0 + d1) + d2): the summation order of scipy's cdist
            np.subtract(Xt[j], z[j], out=d)
            np.multiply(d, d, out=d)
            if j == 0:
                r[:] = d
            else:
                np.add(r, d, out=r)
        if self.rbf:
            np.multiply(r, -0.5, out=k)
            np.exp(k, out=k)
        else:
            np.sqrt(r, out=r)
            np.multiply(r, self._sqrt5, out=r)
            np.multiply(r, r, out=k)  # r**2
            np.divide(k, 3.0, out=k)
            np.add(np.add(1.0, r, out=self._t), k, out=k)  # 1 + r + r**2/3
            np.negative(r, out=r)
            np.exp(r, out=r)
            np.multiply(k, r, out=k)
        np.multiply(k, self.const, out=k)
        # (1, n) @ (n,): the same BLAS call as scikit-learn's predict on one row
        return float(self.y_std * (k[None, :] @ self.alpha)[0] + self.y_mean)


Target = Literal["energy", "speed"]


def gp_target(y: np.ndarray, affine_pred: np.ndarray, target: Target) -> np.ndarray:
    """What the GP learns: ``y - F_affine`` (``speed``) or ``y^2 - F_affine^2`` (``energy``)."""
    return y - affine_pred if target == "speed" else y * y - affine_pred * affine_pred


def gp_per_speed(mean: np.ndarray, target: Target, floor: float = 1e-12) -> np.ndarray:
    """d(GP output) / d(next speed) at F_bar = ``mean``, to first order: the GP's standard deviation
    divided by it is one of next speed. 1 for ``speed``; 2 |F_bar| (at least ``floor``) for
    ``energy``, since F_bar = -sqrt(F_affine^2 + GP)."""
    mean = np.asarray(mean, dtype=float)
    return np.ones_like(mean) if target == "speed" else np.maximum(2 * np.abs(mean), floor)


def _combine(aff: np.ndarray | float, gp_mean: np.ndarray | float, target: Target):
    """F_bar from the affine part and the GP's output (next speeds are negative: walking forward)."""
    if target == "speed":
        return aff + gp_mean
    return -np.sqrt(np.maximum(aff * aff + gp_mean, 0.0))


class StepMapModel:
    """The fitted map ``F_bar(s, a, p) = f(s) + g1(s) a + g2(s) p + F_error(s, a, p)`` (eq. 11).

    ``target`` says what the GP learnt. ``speed``: the affine residual itself, as in the paper.
    ``energy`` (default, chosen by measurement): the residual of the *squared* speed, so that
    ``F_error = -sqrt(F_affine^2 + GP) - F_affine``. Near the fall-back edge of the valid region the
    next speed behaves like the square root of a smooth energy balance and has an unbounded slope,
    which a stationary kernel cannot follow; the squared speed stays smooth there.
    """

    def __init__(self, affine: ControlAffineModel, gp: GPErrorModel | None, box: Box,
                 target: Target = "speed"):
        self.affine = affine
        self.gp = gp
        self.box = box
        self.target = target
        self._fast = FastGP(gp.gpr_, box) if gp is not None else None
        self._coef = [float(c) for c in affine.coef_]  # plain floats: the controller's hot path
        self.heights = len(box.low) == 4  # a fit with the foothold height (learn/affine)

    def predict(self, X: np.ndarray, warn: bool = True) -> Prediction:
        """Vectorised prediction; rows outside the training box are flagged (and warned about)."""
        X = with_height(X, len(self.box.low))
        inside = self.box.contains(X)
        aff = self.affine.predict(X)
        if self.gp is None:
            mean, std = aff, np.zeros(len(X))
        else:
            g, g_std = self.gp.predict(X, return_std=True)
            mean = _combine(aff, g, self.target)
            # first-order propagation of the GP's standard deviation to the speed
            std = g_std / gp_per_speed(mean, self.target)
        if warn and not inside.all():
            warnings.warn(f"{int((~inside).sum())} of {len(X)} queries lie outside the training "
                          "box; the fit is extrapolating there", stacklevel=2)
        return Prediction(mean=mean, std=std, affine=aff, in_box=inside)

    def f(self, s: float) -> float:
        """Drift term f(s) of the affine part (eq. 11)."""
        c = self._coef
        return c[0] + c[1] * s + c[2] * s * s

    def g1(self, s: float) -> float:
        """Foot-placement gain g1(s)."""
        c = self._coef
        return c[3] + c[4] * s + c[5] * s * s

    def g2(self, s: float) -> float:
        """Push-off gain g2(s)."""
        c = self._coef
        return c[6] + c[7] * s + c[8] * s * s

    def height_drift(self, s: float) -> float:
        """``b0 + b1 s``: the affine part's change of the next speed per metre of foothold height
        (learn/affine; 0 for a fit on flat ground)."""
        if not self.heights:
            return 0.0
        c = self._coef
        return c[9] + c[10] * s

    def mean(self, s: float, a: float, p: float, h: float = 0.0) -> float:
        """Fast scalar ``F_bar`` (no box check): the controller's inner loop, in plain floats; ``h``
        the next foothold's height (a fit with heights only)."""
        v = self.f(s) + self.g1(s) * a + self.g2(s) * p
        if self.heights:
            v += h * self.height_drift(s)
        elif h != 0.0:
            raise ValueError("this map was fitted on flat ground: a foothold height other than 0 "
                             "needs a fit with sample.height_range")
        if self._fast is None:
            return v
        g = self._fast(np.array([s, a, p, h]) if self.heights else np.array([s, a, p]))
        if self.target == "speed":
            return v + g
        return -math.sqrt(max(v * v + g, 0.0))
