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


# ------------------------------------------------------------------------------------------- fit
def file_sha256(path: str | Path) -> str:
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def training_box(samples) -> tuple[np.ndarray, np.ndarray]:
    """The sampled box: the dataset config's ``sample`` box, or the inputs' extent for points."""
    import yaml

    design = str(samples.attrs.get("design", ""))
    if design != "points":
        try:
            sc = yaml.safe_load(samples.attrs["config"])["sample"]
            low = np.array([sc["speed"][0], sc["foot_placement"][0], sc["push_off"][0]], float)
            high = np.array([sc["speed"][1], sc["foot_placement"][1], sc["push_off"][1]], float)
            return low, high
        except (KeyError, TypeError, ValueError):
            pass
    return samples.inputs.min(axis=0), samples.inputs.max(axis=0)


def fit_stage(cfg: Config, out: str | Path, *, data: str | Path | None = None,
              progress: Progress = _noop, plots: bool = True) -> dict[str, Any]:
    """``deadbeat fit``: affine + GP on the valid rows of a samples file; writes model.joblib."""
    import time

    from . import __version__
    from .errors import DataFileError
    from .io.datasets import read_samples
    from .io.modelfile import write_model_file
    from .learn.fitting import fit_and_score
    from .learn.gp import Box

    out = Path(out)
    data = Path(data) if data is not None else out / "samples.h5"
    samples = read_samples(data)
    X, y = samples.inputs[samples.valid], samples.next_speed[samples.valid]
    if len(y) < 12:
        raise DataFileError(f"{data}: only {len(y)} valid rows; the fit needs at least 12 "
                            "(sample a larger design or a box with more valid steps)")
    low, high = training_box(samples)
    box = Box(low=low, high=high)
    progress(f"fitting affine + GP ({cfg.fit.kernel}, {cfg.fit.restarts} restarts) on "
             f"{len(y)} valid rows")
    t0 = time.perf_counter()
    res = fit_and_score(X, y, box, test_fraction=cfg.fit.test_fraction, seed=cfg.fit.seed,
                        kernel=cfg.fit.kernel, restarts=cfg.fit.restarts)
    seconds = time.perf_counter() - t0
    gpr = res.model.gp.gpr_
    payload = {
        "affine": res.model.affine, "gp": res.model.gp, "box_low": low, "box_high": high,
        "config": config_to_yaml(cfg), "dataset": str(data), "dataset_sha256": file_sha256(data),
        "dataset_config": str(samples.attrs.get("config", "")),
        "tracking": str(samples.attrs.get("tracking", cfg.control.tracking)),
        "version": __version__, "kernel": str(gpr.kernel_),
        "scores": {"affine": res.affine_scores, "affine_gp": res.affine_gp_scores},
        "n_train": int(len(res.train)), "n_test": int(len(res.test)),
    }
    files = [str(write_model_file(out / "model.joblib", payload))]
    if plots:
        from .plots.fit import plot_parity, plot_residuals

        pred = res.model.predict(X, warn=False)
        is_test = np.zeros(len(y), bool)
        is_test[res.test] = True
        files.append(str(plot_parity(y, pred.affine, pred.mean, is_test, out / "fit-parity.png")))
        files.append(str(plot_residuals(X, pred.affine - y, pred.mean - y,
                                        out / "fit-residuals.png")))
    return {"n_train": int(len(res.train)), "n_test": int(len(res.test)),
            "affine": res.affine_scores, "affine_gp": res.affine_gp_scores,
            "kernel": str(gpr.kernel_), "seconds": seconds, "data": str(data),
            "file": files[0], "files": files}
