"""Scenario plots in the style of the paper's Figures 4-6."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..scenarios.runner import ScenarioResult  # noqa: E402
from .gait import save_figure  # noqa: E402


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
    ax2.plot(steps, [r.simulated_next_speed - reference for r in res.records], "r-", marker="o",
             ms=4, label="next mid-stance speed - reference (rad/s)")
    ax2.plot(steps, [r.push_off for r in res.records], "k--", marker="^", ms=4,
             label="push-off (fraction of M sqrt(gL))")
    ax2.axhline(0.0, color="k", lw=0.6)
    ax2.set_title("(b) speed regulation and push-off")
    ax2.legend(fontsize=8)
    _effort(ax3, [res], torque_limit)
    for ax in (ax1, ax2, ax3):
        ax.grid(alpha=0.3)
    return save_figure(fig, path)
