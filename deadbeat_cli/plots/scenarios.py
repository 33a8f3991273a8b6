"""Scenario plots in the style of the paper's Figures 4-6."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..scenarios.runner import ScenarioResult  # noqa: E402
from .gait import ground_profile, save_figure  # noqa: E402


def _speeds(res: ScenarioResult) -> tuple[np.ndarray, np.ndarray]:
    """Mid-stance speed at steps 1..n+1 (the measured one, then each step's simulated result)."""
    s = [r.measured_speed for r in res.records] + [res.records[-1].simulated_next_speed]
    return np.arange(1, len(s) + 1), np.array(s)


def _effort(ax: plt.Axes, results: Sequence[ScenarioResult], torque_limit: float | None) -> None:
    """(c): each step's peak joint torque (the largest of the four joints, N m), and the limit."""
    styles = ["-", "--", "-.", ":"]
    for k, res in enumerate(results):
        ax.plot([r.step for r in res.records], [r.peak_torque for r in res.records],
                styles[k % len(styles)], marker="d", ms=4, color="tab:purple",
                label=res.name if len(results) > 1 else "peak |torque| over the step")
    if torque_limit is not None:
        ax.axhline(torque_limit, color="tab:red", lw=1, label=f"control.torque_limit {torque_limit:g}")
    ax.set_ylabel("peak joint torque (N m)")
    ax.set_xlabel("step")
    ax.set_title("(c) actuator effort")
    ax.legend(fontsize=7)


def _figure() -> tuple[plt.Figure, tuple[plt.Axes, plt.Axes, plt.Axes]]:
    fig, axes = plt.subplots(3, 1, figsize=(8, 9.5), sharex=True,
                             gridspec_kw={"height_ratios": [3, 3, 2]})
    return fig, tuple(axes)


def plot_perturbation(results: Sequence[ScenarioResult], reference: float, nominal_a: float,
                      nominal_p: float, path: str | Path, torque_limit: float | None = None) -> Path:
    """Figure 4: (a) mid-stance speed / reference, (b) controls minus nominal, per perturbation,
    (c) peak joint torque per step."""
    fig, (ax1, ax2, ax3) = _figure()
    styles = ["-", "--", "-.", ":"]
    for k, res in enumerate(results):
        n, s = _speeds(res)
        ls = styles[k % len(styles)]
        ax1.plot(n, s / reference, ls, marker="o", ms=4, label=f"start {s[0]:.2f} rad/s")
        steps = [r.step for r in res.records]
        ax2.plot(steps, [r.foot_placement - nominal_a for r in res.records], ls, marker="s", ms=4,
                 label=f"foot placement - {nominal_a:g} (start {s[0]:.2f})")
        ax2.plot(steps, [r.push_off - nominal_p for r in res.records], ls, marker="^", ms=4,
                 label=f"push-off - {nominal_p:g} (start {s[0]:.2f})")
    ax1.axhline(1.0, color="k", lw=0.6)
    ax1.set_ylabel(r"mid-stance speed / reference")
    ax1.set_title(f"(a) perturbation recovery, reference {reference:.4f} rad/s")
    ax1.legend(fontsize=8)
    ax2.axhline(0.0, color="k", lw=0.6)
    ax2.set_ylabel("control - nominal")
    ax2.set_title("(b) controls")
    ax2.legend(fontsize=7, ncol=2)
    _effort(ax3, results, torque_limit)
    for ax in (ax1, ax2, ax3):
        ax.grid(alpha=0.3)
    return save_figure(fig, path)


def plot_tracking(res: ScenarioResult, nominal_a: float, nominal_p: float,
                  path: str | Path, torque_limit: float | None = None) -> Path:
    """Figure 5: (a) reference and simulated mid-stance speed, (b) controls minus nominal,
    (c) peak joint torque per step."""
    fig, (ax1, ax2, ax3) = _figure()
    steps = np.array([r.step for r in res.records])
    ax1.plot(steps + 1, [r.reference for r in res.records], "k--", label="reference")
    ax1.plot(steps + 1, [r.simulated_next_speed for r in res.records], "o", color="tab:red",
             ms=5, label="simulated (full model)")
    ax1.set_ylabel("mid-stance speed (rad/s)")
    ax1.set_title("(a) tracking a changing speed reference")
    ax1.legend(fontsize=8)
    ax2.plot(steps, [r.foot_placement - nominal_a for r in res.records], "b--", marker="s", ms=4,
             label=f"foot placement - {nominal_a:g} (rad)")
    ax2.plot(steps, [r.push_off - nominal_p for r in res.records], "r-", marker="^", ms=4,
             label=f"push-off - {nominal_p:g}")
    ax2.axhline(0.0, color="k", lw=0.6)
    ax2.set_ylabel("control - nominal")
    ax2.set_title("(b) controls")
    ax2.legend(fontsize=8)
    _effort(ax3, [res], torque_limit)
    for ax in (ax1, ax2, ax3):
        ax.grid(alpha=0.3)
    return save_figure(fig, path)


def _speed_and_push_off(ax: plt.Axes, res: ScenarioResult, reference: float, steps: np.ndarray) -> None:
    """Each step's next mid-stance speed minus the reference, and the push-off it used."""
    ax.plot(steps, [r.simulated_next_speed - reference for r in res.records], "r-", marker="o",
            ms=4, label="next mid-stance speed - reference (rad/s)")
    ax.plot(steps, [r.push_off for r in res.records], "k--", marker="^", ms=4,
            label="push-off (fraction of M sqrt(gL))")
    ax.axhline(0.0, color="k", lw=0.6)


def plot_stepping_stones(res: ScenarioResult, reference: float, path: str | Path,
                         torque_limit: float | None = None) -> Path:
    """Figure 6: (a) the imposed foot placements, (b) speed error and the push-off used, (c) peak
    joint torque per step."""
    fig, (ax1, ax2, ax3) = _figure()
    steps = np.array([r.step for r in res.records])
    ax1.bar(steps, [r.foot_placement for r in res.records], color="0.6")
    ax1.set_ylabel("foot placement (rad)")
    ax1.set_title("(a) stepping stones: imposed foot placement")
    lo = min(r.foot_placement for r in res.records)
    ax1.set_ylim(max(0.0, lo - 0.1), None)
    _speed_and_push_off(ax2, res, reference, steps)
    ax2.set_title("(b) speed regulation and push-off")
    ax2.legend(fontsize=8)
    _effort(ax3, [res], torque_limit)
    for ax in (ax1, ax2, ax3):
        ax.grid(alpha=0.3)
    return save_figure(fig, path)


def plot_terrain(res: ScenarioResult, reference: float, footholds: np.ndarray, riser: float,
                 path: str | Path, torque_limit: float | None = None, title: str = "") -> Path:
    """Uneven ground: (a) the terrain profile and footholds (world x, exaggerated heights; a red x
    on the foothold a failed step aimed for), (b) speed error, push-off and foot placement, (c)
    peak joint torque per step. Step k (1-based record k-1) starts on ``footholds[k-1]``."""
    f = np.asarray(footholds, dtype=float).reshape(-1, 2)
    fig, (ax1, ax2, ax3) = plt.subplots(3, 1, figsize=(8, 9.5),
                                        gridspec_kw={"height_ratios": [3, 3, 2]})
    ax3.sharex(ax2)  # (b) and (c) are per step; (a) is in metres
    # heights in cm unless the course spans a metre or more
    scale, unit = (100.0, "cm") if np.ptp(f[:, 1]) < 1.0 else (1.0, "m")
    xs, ys = ground_profile(f, riser)
    # the ground filled a little below the lowest tread (a fraction of the span, heights exaggerated)
    lo = (float(f[:, 1].min()) - max(0.25 * float(np.ptp(f[:, 1])), 0.01)) * scale
    ax1.fill_between(xs, ys * scale, lo, color="0.85", lw=0)
    ax1.plot(xs, ys * scale, color="k", lw=1)
    ax1.plot(f[:, 0], f[:, 1] * scale, "o", color="tab:green", ms=4,
             label="terrain: footholds (x, h)")
    for k, r in enumerate(res.records):
        if k < len(f) and (r.step == 1 or r.step % 5 == 0):
            ax1.annotate(str(r.step), (f[k, 0], f[k, 1] * scale), textcoords="offset points",
                         xytext=(0, 6), ha="center", fontsize=7)
    bad = [(k, r) for k, r in enumerate(res.records) if r.status != "ok" and k + 1 < len(f)]
    for j, (k, r) in enumerate(bad):
        ax1.plot(f[k + 1, 0], f[k + 1, 1] * scale, "x", color="tab:red", ms=10, mew=2,
                 label=None if j else f"failed: step {r.step} ({r.status})")
    ax1.set_ylim(lo, None)
    ax1.set_xlabel("x (m)")
    ax1.set_ylabel(f"height ({unit})")
    ax1.set_title(f"(a) terrain, riser {riser:.2f} m ahead of each foothold (heights exaggerated)")
    if title:
        fig.suptitle(title)
    ax1.legend(fontsize=8)
    steps = np.array([r.step for r in res.records])
    _speed_and_push_off(ax2, res, reference, steps)
    ax2.set_title("(b) speed regulation, push-off and foot placement")
    tw = ax2.twinx()
    tw.plot(steps, [r.foot_placement for r in res.records], "b:", marker="s", ms=4,
            label="foot placement (rad)")
    tw.set_ylabel("foot placement (rad)", color="tab:blue")
    h1, l1 = ax2.get_legend_handles_labels()
    h2, l2 = tw.get_legend_handles_labels()
    tw.legend(h1 + h2, l1 + l2, fontsize=7, loc="best")  # the twin is drawn over ax2
    _effort(ax3, [res], torque_limit)
    for ax in (ax1, ax2, ax3):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path)
