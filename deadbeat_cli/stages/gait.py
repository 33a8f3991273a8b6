"""``deadbeat gait``: the periodic gait (eq. 16), its Poincare Jacobian and eigenvalues, plots."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..config import Config, config_to_yaml
from ..io.atomic import write_text_atomic
from ..io.gaitfile import write_gait
from ..model.kinematics import Biped
from ..robot import resolve
from ..sim.build import build
from ..sim.gait import GaitResult, find_gait
from ..sim.plant import make_plant
from ..sim.step import StepSettings
from .common import Progress, quiet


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
        # what the actuators give over the gait's step (control.torque_limit bounds the first)
        "peak_torque": [float(x) for x in g.step.peak_torque],
        "joint_work": float(g.step.joint_work),
        "files": files,
    }


def gait_stage(cfg: Config, out: str | Path, *, speed: float | None = None,
               progress: Progress = quiet, plots: bool = True) -> dict[str, Any]:
    """``deadbeat gait``: fixed point (eq. 16), Jacobian, eigenvalues; writes gait.h5 and plots."""
    cfg = resolve(cfg)
    out = Path(out)
    bp, st = build(cfg)
    progress("searching for the periodic gait" if speed is None
             else f"searching for the push-off that makes {speed:g} rad/s periodic")
    g = find_gait(bp, st, cfg.nominal.foot_placement, cfg.nominal.push_off, speed=speed,
                  speed_bracket=cfg.gait.speed_bracket, push_off_bracket=cfg.gait.push_off_bracket,
                  jacobian_step=cfg.gait.jacobian_step, xtol=cfg.gait.xtol)
    files = [str(write_gait(out / "gait.h5", g, config_to_yaml(cfg), cfg.control.tracking))]
    robot_file = getattr(make_plant(bp, st), "xml", None)  # a plant with a model file (MuJoCo's MJCF)
    if robot_file:
        files.append(str(write_text_atomic(out / "robot.xml", robot_file)))
    if plots:
        progress("plotting")
        files += gait_plots(bp, st, g, out, cfg.gait.animation_steps)
    return gait_summary(g, cfg.control.tracking, files)


def gait_plots(bp: Biped, st: StepSettings, g: GaitResult, out: Path, n_steps: int) -> list[str]:
    """Joint angles and torques, stick strip, and a GIF of ``n_steps`` steps from the fixed point."""
    from ..plots.gait import animate_steps, plot_joints, plot_strip

    tr = g.step.trajectory
    files = [str(plot_joints(tr, out / "gait-joints.png",
                             f"periodic gait: mid-stance speed {g.mid_stance_speed:.4f} rad/s, "
                             f"{g.speed:.3f} m/s")),
             str(plot_strip(bp, tr, out / "gait-strip.png"))]
    trajs = [tr]
    th, thd = g.step.th, g.step.thd
    plant = make_plant(bp, st)
    for _ in range(n_steps - 1):
        r = plant.step(th, thd, g.foot_placement, g.push_off, dense=True, samples_per_phase=60)
        if not r.ok:
            break
        trajs.append(r.trajectory)
        th, thd = r.th, r.thd
    files += [str(p) for p in animate_steps(bp, trajs, out / "gait.gif")]
    return files
