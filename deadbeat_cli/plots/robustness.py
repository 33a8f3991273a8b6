"""Figures of ``deadbeat robustness``: steps to failure against disturbance size, basins, errors."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .gait import save_figure  # noqa: E402

LABELS = {"push": "push on the torso (N s, std)", "sensor": "sensor noise on mid-stance speed (rad/s, std)",
          "mismatch": "model error: mass and COM scale spread",
          "terrain": "foothold height over the last (m, std), seen one step ahead",
          "terrain_blind": "foothold height over the last (m, std), blind"}


def _mfpt(summary: dict[str, Any], path: Path) -> Path:
    """Mean steps to failure (log) per controller against each disturbance's magnitude; bars are the
    95 % intervals, an open marker with an up arrow a lower bound (no walk fell)."""
    ds = list(summary["magnitudes"])
    fig, axes = plt.subplots(1, len(ds), figsize=(5 * len(ds), 4.2), squeeze=False)
    for ax, d in zip(axes[0], ds, strict=True):
        for k, (c, entry) in enumerate(summary["controllers"].items()):
            rows = entry[d]
            x = np.array([r["magnitude"] for r in rows]) * (1 + 0.015 * (k - 2))
            mean = np.array([np.nan if r["mean_steps_to_failure"] is None else r["mean_steps_to_failure"]
                             for r in rows])
            lo = np.array([r["ci95"][0] for r in rows], dtype=float)
            hi = np.array([np.nan if r["ci95"][1] is None else r["ci95"][1] for r in rows])
            line = ax.errorbar(x, mean, yerr=[mean - lo, hi - mean], marker="o", ms=4, capsize=3,
                               label=c)
            cens = np.isnan(mean)
            if cens.any():
                ax.plot(x[cens], lo[cens], marker="^", ls="none", mfc="none", ms=8,
                        color=line[0].get_color())
        ax.set_yscale("log")
        ax.set_xlabel(LABELS.get(d, d))
        ax.set_ylabel("mean steps to failure")
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].legend(fontsize=8)
    fig.suptitle(f"mean first-passage time, {summary['walks']} walks per point, cap {summary['max_steps']} "
                 "steps (open triangle: lower bound, no fall)")
    return save_figure(fig, path)


def _basins(summary: dict[str, Any], path: Path) -> Path:
    """The one-step and N-step recovery basins as horizontal bars per controller."""
    names = list(summary["controllers"])
    fig, ax = plt.subplots(figsize=(8, 0.6 * len(names) + 1.5))
    for k, c in enumerate(names):
        b = summary["controllers"][c]["basin"]
        for j, (key, color) in enumerate((("n_step", "tab:blue"), ("one_step", "tab:orange"))):
            lo, hi = b[key]
            if lo is not None:
                label = (f"within 1 % in {b['steps']} steps" if key == "n_step" else "within 1 % in one step")
                ax.barh(k + 0.2 * (1 - 2 * j), hi - lo, left=lo, height=0.35, color=color,
                        label=label if k == 0 else None)
    ax.axvline(summary["reference_speed"], color="k", lw=0.8, ls="--", label="periodic gait")
    ax.set_yticks(range(len(names)), names)
    ax.set_xlabel("start mid-stance speed (rad/s)")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title("recovery basins (undisturbed; a point basin has no bar)")
    return save_figure(fig, path)


#: (controller, disturbance, magnitude index) -> that cell's walks result
WalkResults = dict[tuple[str, str, int], dict[str, Any]]


def _errors(summary: dict[str, Any], walks: WalkResults, path: Path) -> Path:
    """Histograms of the next-speed error of every step, per controller, at each disturbance's
    second magnitude (the first if only one)."""
    ds = list(summary["magnitudes"])
    fig, axes = plt.subplots(1, len(ds), figsize=(5 * len(ds), 4), squeeze=False)
    for ax, d in zip(axes[0], ds, strict=True):
        i = min(1, len(summary["magnitudes"][d]) - 1)
        for c in summary["controllers"]:
            r = walks[(c, d, i)]
            e = np.concatenate([np.asarray(w["errors"], dtype=float) for w in r["walks"]] + [np.zeros(0)])
            if e.size:
                ax.hist(100 * e / abs(summary["reference_speed"]), bins=40, histtype="step", label=c)
        ax.set_xlabel(f"next-speed error (% of gait speed), {d} {summary['magnitudes'][d][i]:g}")
        ax.set_ylabel("steps")
    axes[0][0].legend(fontsize=8)
    return save_figure(fig, path)


def robustness_figures(summary: dict[str, Any], walks: WalkResults, folder: Path) -> list[str]:
    return [str(_mfpt(summary, folder / "mfpt.png")), str(_basins(summary, folder / "basins.png")),
            str(_errors(summary, walks, folder / "errors.png"))]
