"""Fitting eq. 11 to sampled data: split, fit affine then GP on its residual, score (paper 4.2)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .affine import ControlAffineModel
from .gp import Box, GPErrorModel, StepMapModel, Target, gp_target


@dataclass(frozen=True)
class FitResult:
    model: StepMapModel
    train: np.ndarray  # row indices (into the valid rows) used for training
    test: np.ndarray
    affine_scores: dict
    affine_gp_scores: dict


def split_indices(n: int, test_fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Seeded random train/test split of ``n`` rows (paper: 75 % / 25 %)."""
    rng = np.random.default_rng(seed)
    perm = rng.permutation(n)
    n_test = int(round(test_fraction * n))
    return np.sort(perm[n_test:]), np.sort(perm[:n_test])


def accuracy(pred: np.ndarray, true: np.ndarray) -> dict[str, float]:
    """The paper's measures: share of points within 2, 10, 20 % relative error; RMSE, max error."""
    pred = np.asarray(pred, dtype=float)
    true = np.asarray(true, dtype=float)
    rel = np.abs(pred - true) / np.abs(true)
    err = pred - true
    return {
        "n": int(len(true)),
        "within_2pct": float(np.mean(rel <= 0.02)),
        "within_10pct": float(np.mean(rel <= 0.10)),
        "within_20pct": float(np.mean(rel <= 0.20)),
        "rmse": float(np.sqrt(np.mean(err**2))),
        "max_abs_error": float(np.max(np.abs(err))),
        "max_rel_error": float(np.max(rel)),
    }


def fit_step_map(X: np.ndarray, y: np.ndarray, box: Box, *, kernel: str = "matern52",
                 restarts: int = 10, seed: int = 0, use_gp: bool = True,
                 target: Target = "energy", theta: np.ndarray | None = None) -> StepMapModel:
    """Fit the affine part by least squares, then the GP on its residual (see StepMapModel);
    ``theta`` fixes the GP's log-hyperparameters instead of optimising them."""
    aff = ControlAffineModel().fit(X, y)
    gp = None
    if use_gp:
        gp = GPErrorModel(box, kernel=kernel, restarts=restarts, seed=seed, theta=theta).fit(
            X, gp_target(np.asarray(y, float), aff.predict(X), target))
    return StepMapModel(aff, gp, box, target)


def fit_and_score(X: np.ndarray, y: np.ndarray, box: Box, *, test_fraction: float = 0.25,
                  seed: int = 0, kernel: str = "matern52", restarts: int = 10,
                  target: Target = "energy") -> FitResult:
    """Split the valid rows, fit on the training part, score both models on the test part."""
    if len(y) < 12:
        raise ValueError(f"too few valid rows to fit ({len(y)}); sample a larger design")
    tr, te = split_indices(len(y), test_fraction, seed)
    model = fit_step_map(X[tr], y[tr], box, kernel=kernel, restarts=restarts, seed=seed,
                         target=target)
    if len(te) == 0:  # every row trains (a separate test file scores the fit)
        return FitResult(model, tr, te, {}, {})
    pred = model.predict(X[te], warn=False)
    return FitResult(model, tr, te, accuracy(pred.affine, y[te]), accuracy(pred.mean, y[te]))
