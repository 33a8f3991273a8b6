"""Sample plots (paper 4.2): the valid region of the input box and next speed against speed."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..io.atomic import atomic_path  # noqa: E402
from ..sim.step import FAILURE_NAMES  # noqa: E402

_COLOURS = {0: "#2ca02c", 1: "#d62728", 2: "#ff7f0e", 3: "#1f77b4", 4: "#8c564b", 5: "#9467bd",
            6: "#7f7f7f"}


def _save(fig: plt.Figure, path: Path) -> Path:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png", bbox_inches="tight")
    plt.close(fig)
    return path


def _slices(push: np.ndarray, max_exact: int = 12, bins: int = 6) -> list[tuple[str, np.ndarray]]:
    """Push-off slices: one per distinct value for grid-like designs, else equal-width bins."""
    values = np.unique(push)
    if len(values) <= max_exact and 2 * len(values) <= len(push):
        return [(f"push-off {v:.3g}", push == v) for v in values]
    edges = np.linspace(push.min(), push.max(), bins + 1)
    out = []
    for i in range(bins):
        last = i == bins - 1
        m = (push >= edges[i]) & ((push <= edges[i + 1]) if last else (push < edges[i + 1]))
        out.append((f"push-off {edges[i]:.2f}-{edges[i + 1]:.2f}", m))
    return out


def plot_valid_region(inputs: np.ndarray, failure: np.ndarray, path: str | Path,
                      names: dict[int, str] | None = None) -> Path:
    """Speed vs foot placement per push-off slice, each point coloured by its outcome."""
    names = names or FAILURE_NAMES
    path = Path(path)
    sl = _slices(inputs[:, 2])
    ncol = min(4, len(sl))
    nrow = int(np.ceil(len(sl) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.2 * ncol, 2.9 * nrow), sharex=True, sharey=True,
                             squeeze=False)
    codes = sorted(set(int(c) for c in np.unique(failure)))
    size = 18 if len(inputs) <= 2000 else 6
    for ax, (label, m) in zip(axes.flat, sl, strict=False):
        for c in codes:
            k = m & (failure == c)
            if np.any(k):
                ax.scatter(inputs[k, 0], inputs[k, 1], s=size, color=_COLOURS.get(c, "k"),
                           marker="o" if c == 0 else "x", linewidths=1.0)
        ax.set_title(f"{label} ({int(np.sum(m & (failure == 0)))}/{int(np.sum(m))} valid)", fontsize=8)
    for ax in axes.flat[len(sl):]:
        ax.set_visible(False)
    for j in range(ncol):  # the lowest visible panel of each column carries the x axis
        ax = axes[(len(sl) - 1 - j) // ncol, j]
        ax.xaxis.set_tick_params(labelbottom=True)
        ax.set_xlabel("mid-stance speed (rad/s)")
    for ax in axes[:, 0]:
        ax.set_ylabel("foot placement (rad)")
    handles = [plt.Line2D([], [], ls="", marker="o" if c == 0 else "x", color=_COLOURS.get(c, "k"),
                          label=names.get(c, str(c)) + f" ({int(np.sum(failure == c))})") for c in codes]
    fig.suptitle(f"valid region of the step-to-step map: {int(np.sum(failure == 0))} of {len(inputs)} "
                 "steps valid", y=0.995)
    top = 1.0 - 0.75 / (2.9 * nrow)
    fig.tight_layout(rect=(0, 0, 1, top))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8,
               bbox_to_anchor=(0.5, top - 0.01), frameon=False)
    return _save(fig, path)


def plot_next_speed(inputs: np.ndarray, next_speed: np.ndarray, path: str | Path,
                    push_off: float = 0.18, n_lines: int = 5) -> Path:
    """Next mid-stance speed against mid-stance speed for a few foot placements near ``push_off``.

    Grid-like designs use the push-off value nearest ``push_off`` and a few of the foot placements as
    lines; scattered designs use the points within 5 % of the push-off range, coloured by foot placement.
    """
    path = Path(path)
    fig, ax = plt.subplots(figsize=(7, 5))
    s, a, p = inputs[:, 0], inputs[:, 1], inputs[:, 2]
    pvals = np.unique(p)
    grid_like = len(pvals) <= 50 and 2 * len(pvals) <= len(p)
    if grid_like:
        p_sel = pvals[np.argmin(np.abs(pvals - push_off))]
        sel = p == p_sel
        label_p = f"push-off {p_sel:.3g}"
    else:
        width = 0.05 * max(p.max() - p.min(), 1e-12)
        sel = np.abs(p - push_off) <= width
        label_p = f"push-off {push_off:g} +/- {width:.2g}"
    avals = np.unique(a[sel])
    if grid_like and len(avals) <= 50 and 2 * len(avals) <= int(np.sum(sel)):
        fin = sel & np.isfinite(next_speed)
        avals, counts = np.unique(a[fin], return_counts=True)
        if np.any(counts >= 2):
            avals = avals[counts >= 2]  # foot placements with a line to draw
        idx = np.round(np.linspace(0, len(avals) - 1, min(n_lines, len(avals)))).astype(int)
        pick = avals[np.unique(idx)]
        cmap = plt.get_cmap("viridis")
        for i, av in enumerate(pick):
            k = sel & (a == av) & np.isfinite(next_speed)
            order = np.argsort(s[k])
            ax.plot(s[k][order], next_speed[k][order], "o-", ms=4,
                    color=cmap(i / max(1, len(pick) - 1)), label=f"foot placement {av:.3g} rad")
        if len(pick):
            ax.legend(fontsize=8)
    else:
        k = sel & np.isfinite(next_speed)
        if np.any(k):
            sc = ax.scatter(s[k], next_speed[k], c=a[k], s=14, cmap="viridis")
            fig.colorbar(sc, ax=ax, label="foot placement (rad)")
    lo, hi = float(np.min(s)), float(np.max(s))
    ax.plot([lo, hi], [lo, hi], "k--", lw=0.8, label="_next = current")
    ax.set_xlabel("mid-stance speed (rad/s)")
    ax.set_ylabel("next mid-stance speed (rad/s)")
    ax.set_title(f"step-to-step map, {label_p} (dashed: next = current)")
    ax.grid(alpha=0.3)
    return _save(fig, path)
