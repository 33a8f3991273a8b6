"""Fit plots: parity (predicted vs simulated) for both models, residuals over the box."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .gait import save_figure  # noqa: E402


def plot_parity(y_true: np.ndarray, pred_affine: np.ndarray, pred_gp: np.ndarray,
                is_test: np.ndarray, path: str | Path) -> Path:
    """Predicted against simulated next mid-stance speed, affine and affine + GP, test highlighted."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 5), sharex=True, sharey=True)
    lo, hi = float(np.min(y_true)), float(np.max(y_true))
    pad = 0.05 * (hi - lo)
    for ax, pred, name in ((axes[0], pred_affine, "control-affine"),
                           (axes[1], pred_gp, "control-affine + GP")):
        ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], "k-", lw=0.8)
        for frac, style in ((0.10, ":"), (0.02, "--")):
            xs = np.array([lo - pad, hi + pad])
            ax.plot(xs, xs * (1 + frac), "k" + style, lw=0.6)
            ax.plot(xs, xs * (1 - frac), "k" + style, lw=0.6)
        ax.scatter(y_true[~is_test], pred[~is_test], s=10, c="0.6", label="train")
        ax.scatter(y_true[is_test], pred[is_test], s=16, c="tab:red", label="test")
        ax.set_title(name)
        ax.set_xlabel("simulated next mid-stance speed (rad/s)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("predicted (rad/s)")
    axes[0].legend(title="dashed: 2 %, dotted: 10 %", fontsize=8)
    return save_figure(fig, path)


def plot_residuals(X: np.ndarray, res_affine: np.ndarray, res_gp: np.ndarray,
                   path: str | Path) -> Path:
    """Residuals (predicted - simulated) against each input, for both models."""
    names = ("mid-stance speed (rad/s)", "foot placement (rad)", "push-off (fraction)")
    fig, axes = plt.subplots(2, 3, figsize=(13, 6.5), sharey="row")
    for j in range(3):
        axes[0, j].scatter(X[:, j], res_affine, s=8, c="tab:blue")
        axes[1, j].scatter(X[:, j], res_gp, s=8, c="tab:green")
        axes[1, j].set_xlabel(names[j])
        for i in range(2):
            axes[i, j].axhline(0, color="k", lw=0.6)
            axes[i, j].grid(alpha=0.3)
    axes[0, 0].set_ylabel("affine residual (rad/s)")
    axes[1, 0].set_ylabel("affine + GP residual (rad/s)")
    fig.suptitle("residuals of the step-to-step fit over the sampling box (all valid rows)")
    return save_figure(fig, path)
