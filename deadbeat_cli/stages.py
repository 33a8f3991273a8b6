"""Pipeline stages as library calls: config in, artifacts out, a summary dict back.

Each stage is what one CLI subcommand does, usable from Python::

    from deadbeat_cli.config import load_config
    from deadbeat_cli.stages import gait_stage
    summary = gait_stage(load_config("configs/paper.yaml"), "artifacts")
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .config import Config, config_to_yaml
from .model.kinematics import Biped
from .model.params import BipedParams
from .sim.gait import GaitResult, find_gait
from .sim.step import StepSettings, simulate_step

Progress = Callable[[str], None]


def _noop(msg: str) -> None:
    return None


def build(cfg: Config) -> tuple[Biped, StepSettings]:
    """The biped and the step settings of a config."""
    return Biped.from_params(BipedParams.from_config(cfg.model)), StepSettings.from_config(cfg)


def eigen_pairs(ev: np.ndarray) -> list:
    """Eigenvalues as reals where real, else [re, im] pairs (JSON-friendly)."""
    out: list = []
    for z in ev:
        out.append(float(z.real) if abs(z.imag) < 1e-14 else [float(z.real), float(z.imag)])
    return out


def gait_summary(g: GaitResult, tracking: str, files: list[str]) -> dict[str, Any]:
    return {
        "tracking": tracking,
        "solved_for": g.solved_for,
        "mid_stance_speed": g.mid_stance_speed,
        "foot_placement": g.foot_placement,
        "push_off": g.push_off,
        "speed": g.speed,
        "step_time": g.step_time,
        "step_length": g.step_length,
        "swing_time": g.swing_time,
        "eigenvalues": eigen_pairs(g.eigenvalues),
        "files": files,
    }


def gait_stage(cfg: Config, out: str | Path, *, speed: float | None = None,
               progress: Progress = _noop, plots: bool = True) -> dict[str, Any]:
    """``deadbeat gait``: fixed point (eq. 16), Jacobian, eigenvalues; writes gait.h5 and plots."""
    from .io.gaitfile import write_gait

    out = Path(out)
    bp, st = build(cfg)
    progress("searching for the periodic gait" if speed is None
             else f"searching for the push-off that makes {speed:g} rad/s periodic")
    g = find_gait(bp, st, cfg.nominal.foot_placement, cfg.nominal.push_off, speed=speed,
                  speed_bracket=cfg.gait.speed_bracket, push_off_bracket=cfg.gait.push_off_bracket,
                  jacobian_step=cfg.gait.jacobian_step, xtol=cfg.gait.xtol)
    files = [str(write_gait(out / "gait.h5", g, config_to_yaml(cfg), cfg.control.tracking))]
    if plots:
        progress("plotting")
        files += gait_plots(bp, st, g, out, cfg.gait.animation_steps)
    return gait_summary(g, cfg.control.tracking, files)


def gait_plots(bp: Biped, st: StepSettings, g: GaitResult, out: Path, n_steps: int) -> list[str]:
    """Joint angles and torques, stick strip, and a GIF of ``n_steps`` steps from the fixed point."""
    from .plots.gait import animate_steps, plot_joints, plot_strip

    tr = g.step.trajectory
    files = [str(plot_joints(tr, out / "gait-joints.png",
                             f"periodic gait: mid-stance speed {g.mid_stance_speed:.4f} rad/s, "
                             f"{g.speed:.3f} m/s")),
             str(plot_strip(bp, tr, out / "gait-strip.png"))]
    trajs = [tr]
    th, thd = g.step.th, g.step.thd
    for _ in range(n_steps - 1):
        r = simulate_step(bp, st, th, thd, g.foot_placement, g.push_off, dense=True,
                          samples_per_phase=60)
        if not r.ok:
            break
        trajs.append(r.trajectory)
        th, thd = r.th, r.thd
    files += [str(p) for p in animate_steps(bp, trajs, out / "gait.gif")]
    return files
