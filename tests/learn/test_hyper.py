"""The fast type-II maximum likelihood (learn/hyper.py) against scikit-learn's own."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import DotProduct, Matern, WhiteKernel

from deadbeat_cli.learn.gp import make_kernel
from deadbeat_cli.learn.hyper import (
    _normalised,
    fit_gpr,
    log_marginal_likelihood,
    optimise_theta,
    squared_distances,
)


def _data(n: int, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    Z = rng.random((n, 3))
    return Z, np.sin(3 * Z[:, 0]) + Z[:, 1] ** 2 - 0.5 * Z[:, 2] + 1e-3 * rng.standard_normal(n)


@pytest.mark.parametrize("kind", ["matern52", "rbf"])
def test_likelihood_and_gradient_are_scikit_learns(kind):
    """R&W eqs. 5.8-5.9 without the gradient tensor equal scikit-learn's evaluation of them."""
    Z, y = _data(120)
    kernel = make_kernel(kind, 3)
    gpr = GaussianProcessRegressor(kernel, normalize_y=True, optimizer=None).fit(Z, y)
    S, yn = squared_distances(Z), _normalised(y)
    for theta in (kernel.theta, np.array([1.0, -0.5, 0.3, 1.2, -8.0]), np.array([4.0, 2.0, 1.0, 0.5, -12.0])):
        ref, ref_grad = gpr.log_marginal_likelihood(theta, eval_gradient=True)
        lml, grad = log_marginal_likelihood(theta, S, yn, kind == "matern52")
        assert lml == pytest.approx(ref, rel=1e-8)  # rounding of an ill-conditioned K
        np.testing.assert_allclose(grad, ref_grad, rtol=1e-6, atol=1e-6 * np.max(np.abs(ref_grad)))


def test_not_positive_definite_is_minus_infinity():
    Z = np.zeros((5, 3))  # identical rows: C * ones + jitter, the jitter below C's rounding
    lml, grad = log_marginal_likelihood(np.array([np.log(1e20), 0.0, 0.0, 0.0, np.log(1e-300)]),
                                        squared_distances(Z), np.ones(5), True)
    assert lml == -np.inf and not grad.any()


def test_optimum_is_scikit_learns_on_few_rows():
    """Up to the screen size every start runs on every row: the optimum scikit-learn finds."""
    Z, y = _data(150)
    kernel = make_kernel("matern52", 3)
    ref = GaussianProcessRegressor(kernel, normalize_y=True, n_restarts_optimizer=2,
                                   random_state=0).fit(Z, y)
    theta = optimise_theta(kernel, Z, y, restarts=2, seed=0)
    # the objective is flat near its optimum: the same optimum to L-BFGS-B's tolerance
    assert ref.log_marginal_likelihood(theta) >= ref.log_marginal_likelihood_value_ - 1e-2
    ours = fit_gpr(kernel, Z, y, theta=theta)
    Zt = np.random.default_rng(7).random((50, 3))
    np.testing.assert_allclose(ours.predict(Zt), ref.predict(Zt), atol=1e-4 * np.ptp(y))


def test_many_rows_condition_on_every_row():
    """Hyperparameters from a subset, but the GP conditions exactly on all rows: it interpolates
    every training row to within its noise, and predicts held-out rows as well as the subset's."""
    Z, y = _data(700)
    gpr = fit_gpr(make_kernel("matern52", 3), Z, y, restarts=1, seed=0, max_rows=300)
    assert gpr.X_train_.shape == (700, 3)
    assert np.max(np.abs(gpr.predict(Z) - y)) < 5e-3
    Zt, yt = _data(200, seed=9)
    assert np.sqrt(np.mean((gpr.predict(Zt) - yt) ** 2)) < 3e-3


def test_other_kernel_family_is_refused():
    with pytest.raises(ValueError, match="expected C"):
        fit_gpr(DotProduct() + WhiteKernel(), *_data(20))
    with pytest.raises(ValueError, match="Matern nu=2.5"):
        fit_gpr(1.0 * Matern(np.ones(3), nu=1.5) + WhiteKernel(), *_data(20))
