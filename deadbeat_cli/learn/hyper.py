"""Type-II maximum likelihood of a GP's hyperparameters, fast; then one exact conditioning.

Every GP here has the kernel ``C * k(l_1 .. l_d) + White(sigma^2)`` with ``k`` an anisotropic RBF
or Matern 5/2 (Rasmussen and Williams 2006, eqs. 4.14, 4.17) and scikit-learn's ``normalize_y``.
scikit-learn's optimiser evaluates the log marginal likelihood (R&W eq. 5.8) with its gradient
(eq. 5.9) through an (n, n, hyperparameters) tensor of kernel gradients and an einsum over it: on
1,222 rows 0.57 s an evaluation, about 2 minutes for a fit with three restarts. Here the gradient is

    d log p / d theta_j = 1/2 sum((alpha alpha^T - K^-1) * dK/dtheta_j)        (R&W eq. 5.9)

with every ``dK/d log l_j`` a common factor times the squared distances in input j, so all the
length-scale components are one matrix-vector product over precomputed squared distances, and
``K^-1`` comes from the Cholesky factor (LAPACK ``potri``). The objective and its starting points
are scikit-learn's (the kernel's own theta, then ``restarts`` draws uniform in the log bounds from
``RandomState(seed)``, the same L-BFGS-B), so on the same rows the optimum is the same to the
optimiser's tolerance.

Above a few hundred rows the hyperparameters are optimised on seeded random subsets (the
subset-of-data estimate, R&W section 8.3.1; its length scales describe the same smooth
function), and the fitted GP is then conditioned exactly on every row by scikit-learn with the
optimiser off: predictions are exact GP predictions at those hyperparameters. Measured in
``bench/fit.py``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack
from scipy.optimize import minimize
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, Matern, Product, Sum, WhiteKernel
from threadpoolctl import threadpool_limits

#: rows the best start is polished on at most. Measured (held-out steps within 2 %, against
#: scikit-learn's optimum on every row): the paper box's 4,096 Sobol steps (1,222 training rows) as
#: with every row from 512 on; terrain.yaml's 4-D fit (1,441) 1,010 of 1,018 on 512, 1,012 (as with
#: every row) from 768; robust.yaml's (1,783) 593 of its 594 test rows on 512-768, 594 on 1,024
POLISH_ROWS = 1024
#: rows every optimiser start runs on before the best is polished on more
SCREEN_ROWS = 256
#: likelihood evaluations the polish is stopped after (L-BFGS-B's ``maxfun``): on the three fits
#: above it has reached the uncapped polish's optimum by then (log likelihood equal to 1e-3), which
#: on the paper box's Sobol steps wanders on for 62 evaluations along the flat noise direction
POLISH_EVALUATIONS = 30
#: scikit-learn's default jitter on the diagonal (``GaussianProcessRegressor(alpha=1e-10)``)
JITTER = 1e-10
_LOG_2PI = math.log(2.0 * math.pi)


@dataclass(frozen=True)
class KernelShape:
    """``C * k + White`` read off a scikit-learn kernel: which ``k``, and its log-space theta and
    bounds in scikit-learn's order (log C, log l_1 .. log l_d, log sigma^2)."""

    matern: bool
    theta: np.ndarray
    bounds: np.ndarray

    @classmethod
    def of(cls, kernel, dim: int) -> KernelShape:
        ok = (isinstance(kernel, Sum) and isinstance(kernel.k2, WhiteKernel)
              and isinstance(kernel.k1, Product) and isinstance(kernel.k1.k1, ConstantKernel)
              and isinstance(kernel.k1.k2, RBF))
        base = kernel.k1.k2 if ok else None
        if not ok or (isinstance(base, Matern) and base.nu != 2.5):
            raise ValueError(f"fast GP fit: expected C * (RBF | Matern nu=2.5) + White, got {kernel}")
        theta = np.asarray(kernel.theta, dtype=float)
        if len(theta) != dim + 2:
            raise ValueError(f"fast GP fit: expected one length scale per input ({dim}), got {kernel}")
        return cls(isinstance(base, Matern), theta, np.asarray(kernel.bounds, dtype=float))


def squared_distances(Z: np.ndarray) -> np.ndarray:
    """(d, n, n): the squared differences of the rows of Z in each input."""
    Z = np.asarray(Z, dtype=float)
    return np.stack([np.subtract.outer(z, z) ** 2 for z in Z.T])


def log_marginal_likelihood(theta: np.ndarray, S: np.ndarray, y: np.ndarray,
                            matern: bool) -> tuple[float, np.ndarray]:
    """log p(y | theta) (R&W eq. 5.8) and its gradient in log theta (eq. 5.9); ``S`` the squared
    distances (:func:`squared_distances`), ``y`` normalised. -inf and a zero gradient where the
    covariance is not positive definite (as scikit-learn)."""
    theta = np.asarray(theta, dtype=float)
    c, noise = math.exp(theta[0]), math.exp(theta[-1])
    inv_l2 = np.exp(-2.0 * theta[1:-1])
    n = len(y)
    r2 = np.tensordot(inv_l2, S, axes=1)  # (n, n): sum_j S_j / l_j^2
    if matern:
        r = np.sqrt(5.0 * r2)
        e = np.exp(-r)
        kc = r * r  # c (1 + r + r^2 / 3) e, in place
        kc *= 1.0 / 3.0
        kc += r
        kc += 1.0
        kc *= e
        kc *= c
        g = r  # dK/dlog l_j = g * S_j / l_j^2, g = c 5/3 (1 + r) e
        g += 1.0
        g *= e
        g *= c * 5.0 / 3.0
    else:
        kc = np.exp(-0.5 * r2)
        kc *= c
        g = kc  # dK/dlog l_j = K * S_j / l_j^2
    K = kc.copy()
    K.flat[:: n + 1] += noise + JITTER
    L, info = lapack.dpotrf(K, lower=1, clean=1, overwrite_a=1)  # clean: zeros above the diagonal
    if info != 0:
        return -np.inf, np.zeros_like(theta)
    alpha, _ = lapack.dpotrs(L, y, lower=1)
    lml = -0.5 * float(y @ alpha) - float(np.log(np.diag(L)).sum()) - 0.5 * n * _LOG_2PI
    Kinv, info = lapack.dpotri(L, lower=1, overwrite_c=1)  # K^-1's lower triangle, zeros above
    if info != 0:
        return -np.inf, np.zeros_like(theta)
    # W = alpha alpha^T - K^-1 enters only as sum(W * M) with M symmetric: with K^-1's strict lower
    # triangle doubled and its upper left out, the sums are the same (no transposed copy)
    diag = np.diag(Kinv).copy()
    W = np.outer(alpha, alpha)
    Kinv *= 2.0
    W -= Kinv
    W.flat[:: n + 1] += diag
    grad = np.empty_like(theta)
    grad[0] = 0.5 * float(np.vdot(W, kc))
    grad[-1] = 0.5 * noise * float(np.trace(W))
    W *= g
    grad[1:-1] = 0.5 * inv_l2 * np.tensordot(S, W, axes=((1, 2), (0, 1)))
    return lml, grad


def _normalised(y: np.ndarray) -> np.ndarray:
    """scikit-learn's ``normalize_y``: zero mean, unit standard deviation (a constant stays 0)."""
    sd = float(np.std(y))
    return (y - np.mean(y)) / (sd if sd > 0 else 1.0)


def optimise_theta(kernel, Z: np.ndarray, y: np.ndarray, *, restarts: int, seed: int,
                   max_rows: int = POLISH_ROWS, screen_rows: int = SCREEN_ROWS) -> np.ndarray:
    """The log-hyperparameters maximising the marginal likelihood of ``y`` at ``Z``, from
    scikit-learn's starting points (see the module).

    Up to ``screen_rows`` rows every start runs on all of them (scikit-learn's optimum). Beyond,
    the starts run on ``screen_rows`` seeded random rows and the best is polished on ``max_rows``
    (a superset of them): the restarts only choose the basin, which the screen already shows.
    """
    Z, y = np.asarray(Z, dtype=float), np.ravel(np.asarray(y, dtype=float))
    shape = KernelShape.of(kernel, Z.shape[1])
    order = np.random.default_rng(seed).permutation(len(y))
    screen = np.sort(order[:screen_rows]) if len(y) > screen_rows else np.arange(len(y))
    rng = np.random.RandomState(seed)
    starts = [shape.theta] + [rng.uniform(shape.bounds[:, 0], shape.bounds[:, 1]) for _ in range(restarts)]
    # one BLAS thread: at these sizes OpenBLAS's threads cost more than they give, and on a busy
    # machine (sampling workers, a second command) they spin: 1.1 s an evaluation instead of 0.04 s
    with threadpool_limits(1):
        theta = _best_of(starts, Z[screen], y[screen], shape)
        if len(screen) < len(y):
            polish = np.sort(order[:max_rows]) if len(y) > max_rows else np.arange(len(y))
            theta = _best_of([theta], Z[polish], y[polish], shape, maxfun=POLISH_EVALUATIONS)
    return theta


def _best_of(starts: list[np.ndarray], Z: np.ndarray, y: np.ndarray, shape: KernelShape,
             maxfun: int = 15000) -> np.ndarray:
    """L-BFGS-B on the negative log marginal likelihood from each start (at most ``maxfun``
    evaluations each; scipy's default otherwise); the best optimum."""
    S, yn = squared_distances(Z), _normalised(y)

    def objective(theta: np.ndarray) -> tuple[float, np.ndarray]:
        lml, grad = log_marginal_likelihood(theta, S, yn, shape.matern)
        return -lml, -grad

    best_theta, best = np.asarray(starts[0], dtype=float), np.inf
    for theta0 in starts:
        res = minimize(objective, theta0, method="L-BFGS-B", jac=True, bounds=shape.bounds,
                       options={"maxfun": maxfun})
        if res.fun < best:
            best_theta, best = np.asarray(res.x, dtype=float), float(res.fun)
    return best_theta


def fit_gpr(kernel, Z: np.ndarray, y: np.ndarray, *, restarts: int = 0, seed: int = 0,
            max_rows: int = POLISH_ROWS, theta: np.ndarray | None = None) -> GaussianProcessRegressor:
    """scikit-learn's GP with ``normalize_y`` conditioned on every row at the hyperparameters of
    :func:`optimise_theta` (or the given log ``theta``): the same fitted object, its optimiser off."""
    KernelShape.of(kernel, np.shape(Z)[1])  # another kernel family is refused, theta given or not
    if theta is None:
        theta = optimise_theta(kernel, Z, y, restarts=restarts, seed=seed, max_rows=max_rows)
    gpr = GaussianProcessRegressor(kernel.clone_with_theta(np.asarray(theta, dtype=float)),
                                   normalize_y=True, optimizer=None, alpha=JITTER, random_state=seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        return gpr.fit(np.asarray(Z, dtype=float), np.asarray(y, dtype=float))
