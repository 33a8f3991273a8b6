"""Pipeline stages as library calls: config in, artifacts out, a summary dict back.

Each stage is what one CLI subcommand does, usable from Python::

    from deadbeat_cli.config import load_config
    from deadbeat_cli.stages import gait_stage
    summary = gait_stage(load_config("configs/paper.yaml"), "artifacts")
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .config import AUTO, MAX_SPEED, Config, config_to_yaml
from .model.kinematics import Biped
from .model.params import BipedParams
from .sim.gait import GaitResult, find_gait
from .sim.plant import Plant, make_plant
from .sim.step import StepSettings

Progress = Callable[[str], None]


def _noop(msg: str) -> None:
    return None


def build(cfg: Config) -> tuple[Biped, StepSettings]:
    """The biped and the step settings of a config."""
    return Biped.from_params(BipedParams.from_config(cfg.model)), StepSettings.from_config(cfg)


def build_plant(cfg: Config) -> Biped:
    """The robot that is simulated: ``plant:`` if the config has one, else the model. The step
    settings stay the model's (a push-off command is a fraction of the model's M sqrt(g L))."""
    return Biped.from_params(BipedParams.from_config(cfg.plant or cfg.model))


def simulated_plant(cfg: Config, *, metrics: bool = True) -> Plant:
    """The plant that closed loops walk: :func:`build_plant`'s robot under the model's step settings,
    on ``simulation.simulator``'s backend (with each step's peak torques and work)."""
    return make_plant(build_plant(cfg), StepSettings.from_config(cfg), metrics=metrics)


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
               progress: Progress = _noop, plots: bool = True) -> dict[str, Any]:
    """``deadbeat gait``: fixed point (eq. 16), Jacobian, eigenvalues; writes gait.h5 and plots."""
    from .io.gaitfile import write_gait
    from .robot import resolve

    cfg = resolve(cfg)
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
    plant = make_plant(bp, st)
    for _ in range(n_steps - 1):
        r = plant.step(th, thd, g.foot_placement, g.push_off, dense=True, samples_per_phase=60)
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
    """The sampled box (the dataset's ``box`` attribute), or the inputs' extent for a points design."""
    import json

    if str(samples.attrs.get("design", "")) != "points" and "box" in samples.attrs:
        b = np.array(json.loads(samples.attrs["box"]), dtype=float)  # rows: s, a, p as (low, high)
        return b[:, 0], b[:, 1]
    return samples.inputs.min(axis=0), samples.inputs.max(axis=0)


INPUT_NAMES = ("mid-stance speed", "foot placement", "push-off")


def fit_stage(cfg: Config, out: str | Path, *, data: str | Path | None = None,
              test_data: str | Path | None = None, progress: Progress = _noop,
              plots: bool = True) -> dict[str, Any]:
    """``deadbeat fit``: affine + GP on the valid rows of a samples file; writes model.joblib.

    ``test_data`` is a separate samples file (any design, the same model and control) the fit and
    the valid-region classifier are also scored on; with it ``fit.test_fraction`` may be 0.
    """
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
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(y))):
        raise DataFileError(f"{data}: valid rows with non-finite inputs or next speed; the file "
                            "is damaged")
    held_out = _read_test_data(test_data, samples, data) if test_data is not None else None
    if cfg.fit.test_fraction == 0 and held_out is None:
        from .errors import ConfigError

        raise ConfigError("fit.test_fraction: 0 trains on every row and leaves nothing to score "
                            "the fit on; allowed: > 0, or 0 with --test-data FILE")
    n_test = int(round(cfg.fit.test_fraction * len(y)))
    if len(y) < 12 or (n_test < 1 and cfg.fit.test_fraction > 0) or len(y) - n_test < 9:
        raise DataFileError(f"{data}: {len(y)} valid rows split {len(y) - n_test} / {n_test} by "
                            f"fit.test_fraction={cfg.fit.test_fraction:g}; the fit needs at least "
                            "9 training and 1 test row (and 12 valid rows): sample a larger design")
    low, high = training_box(samples)
    flat = [INPUT_NAMES[j] for j in range(3) if not high[j] > low[j]]
    if flat:
        raise DataFileError(f"{data}: the samples do not vary in {', '.join(flat)}; the fit needs "
                            "a box with low < high in every input")
    box = Box(low=low, high=high)
    progress(f"fitting affine + GP ({cfg.fit.kernel}, {cfg.fit.restarts} restarts) on "
             f"{len(y)} valid rows")
    t0 = time.perf_counter()
    res = fit_and_score(X, y, box, test_fraction=cfg.fit.test_fraction, seed=cfg.fit.seed,
                        kernel=cfg.fit.kernel, restarts=cfg.fit.restarts, target=cfg.fit.gp_target)
    seconds = time.perf_counter() - t0
    classifier, classifier_summary = _fit_valid_classifier(cfg, samples, box, progress)
    test_summary = None
    if held_out is not None:
        test_summary = _score_on(res.model, classifier, held_out, cfg)
        test_summary["file"] = str(test_data)
    gpr = res.model.gp.gpr_
    payload = {
        "affine": res.model.affine, "gp": res.model.gp, "box_low": low, "box_high": high,
        "gp_target": res.model.target,
        "config": config_to_yaml(cfg), "dataset": str(data), "dataset_sha256": file_sha256(data),
        "dataset_config": str(samples.attrs.get("config", "")),
        "tracking": str(samples.attrs.get("tracking", cfg.control.tracking)),
        "version": __version__, "kernel": str(gpr.kernel_),
        "scores": {"affine": res.affine_scores, "affine_gp": res.affine_gp_scores},
        "n_train": int(len(res.train)), "n_test": int(len(res.test)),
        "valid_classifier": classifier, "valid_classifier_scores": classifier_summary,
        "test_data_scores": test_summary,
    }
    files = [str(write_model_file(out / "model.joblib", payload))]
    if plots and len(res.test):
        from .plots.fit import plot_parity, plot_residuals

        pred = res.model.predict(X, warn=False)
        is_test = np.zeros(len(y), bool)
        is_test[res.test] = True
        files.append(str(plot_parity(y, pred.affine, pred.mean, is_test, out / "fit-parity.png")))
        files.append(str(plot_residuals(X, pred.affine - y, pred.mean - y,
                                        out / "fit-residuals.png")))
    return {"n_train": int(len(res.train)), "n_test": int(len(res.test)),
            "affine": res.affine_scores, "affine_gp": res.affine_gp_scores,
            "kernel": str(gpr.kernel_), "gp_target": res.model.target, "seconds": seconds,
            "valid_classifier": classifier_summary,
            **({"test_data": test_summary} if test_summary is not None else {}),
            "data": str(data),
            "file": files[0], "files": files}


#: config sections a test file must share with the training samples (the robot and its control)
SAME_PLANT = ("model", "control")


def _read_test_data(path: str | Path, samples, data: Path):
    """The ``--test-data`` samples, refused in one line if made with another model or control."""
    import yaml

    from .errors import DataFileError
    from .io.datasets import read_samples

    test = read_samples(path)

    def sections(s) -> dict:
        try:
            d = yaml.safe_load(str(s.attrs.get("config", ""))) or {}
        except yaml.YAMLError:
            d = {}
        return {k: d.get(k) for k in SAME_PLANT} if isinstance(d, dict) else {}

    mine, theirs = sections(samples), sections(test)
    differ = [k for k in SAME_PLANT if mine.get(k) != theirs.get(k)]
    if differ or str(samples.attrs.get("tracking")) != str(test.attrs.get("tracking")):
        what = ", ".join(differ) or "control.tracking"
        raise DataFileError(f"--test-data: {path} was made with another {what} than {data}; allowed: "
                            "a samples file of the same robot and control (any design)")
    return test


def _score_on(model, classifier, test, cfg: Config) -> dict[str, Any]:
    """The fit on a separate samples file's valid rows, and the classifier on all its rows."""
    from .learn.fitting import accuracy
    from .learn.viability import classifier_scores

    Xt, yt = test.inputs[test.valid], test.next_speed[test.valid]
    scores: dict[str, Any] = {"n": int(len(yt)), "n_samples": int(len(test.valid))}
    if len(yt):
        pred = model.predict(Xt, warn=False)
        acc = accuracy(pred.mean, yt)
        scores.update({k: acc[k] for k in ("within_2pct", "within_10pct", "rmse", "max_abs_error")},
                      outside_box=int((~pred.in_box).sum()))
    if classifier is not None:
        margin = max(cfg.controller.valid_probability)
        c = classifier_scores(classifier, test.inputs, test.valid, margin)
        scores["valid_classifier"] = {k: c[k] for k in ("accuracy", "false_valid_rate", "allowed",
                                                        "false_valid", "min_valid_probability")}
    return scores


def _fit_valid_classifier(cfg: Config, samples, box, progress: Progress):
    """The valid-region classifier on every sample (valid and failed), scored on a held-out split.

    Returns (classifier or None, summary for ``fit --json``). Skipped, with the reason, when the
    config says ``fit.classifier: none`` or the samples hold too few steps of one outcome.
    """
    from .learn.fitting import split_indices
    from .learn.viability import (
        ValidRegionClassifier,
        classifier_scores,
        distilled_classifier,
        margins_readable,
        step_margins,
    )

    if cfg.fit.classifier == "none":
        return None, {"skipped": "fit.classifier: none"}
    valid = np.asarray(samples.valid, dtype=bool)
    tr, te = split_indices(len(valid), cfg.fit.test_fraction, cfg.fit.seed)
    n_fail, n_ok = int((~valid[tr]).sum()), int(valid[tr].sum())
    if min(n_fail, n_ok) < 5:
        return None, {"skipped": f"{n_ok} valid and {n_fail} failed training samples; the "
                                 "classifier needs at least 5 of each"}
    progress(f"fitting the valid-region classifier on {len(valid)} samples")
    X = samples.inputs[tr]
    if (cfg.sample.design == "adaptive" and cfg.sample.valid_region == "margins"
            and margins_readable(cfg)):
        clf = distilled_classifier(box, X, samples.failure[tr], step_margins(cfg, X),
                                   seed=cfg.fit.seed)
    else:
        clf = ValidRegionClassifier(box, seed=cfg.fit.seed).fit(X, valid[tr])
    if len(te) == 0:  # every sample trains: scored on --test-data only
        return clf, {"n_train": int(len(tr)), "cv_accuracy": clf.cv_accuracy_}
    margins = sorted(cfg.controller.valid_probability, reverse=True)
    by_margin = [classifier_scores(clf, samples.inputs[te], valid[te], m) for m in margins]
    summary = {**by_margin[0], "n_train": int(len(tr)), "cv_accuracy": clf.cv_accuracy_,
               "by_margin": by_margin}
    return clf, summary


# --------------------------------------------------------------------------- control / scenarios
SCENARIOS = ("perturbation", "tracking", "stepping-stones")


def load_model_for(cfg: Config, model_path: str | Path):
    """Load a fitted map and check it was fitted under the config's tracking model."""
    from .errors import DataFileError
    from .io.modelfile import load_step_map

    model, payload = load_step_map(model_path)
    tracking = payload.get("tracking", cfg.control.tracking)
    if tracking != cfg.control.tracking:
        raise DataFileError(f"{model_path}: fitted under tracking: {tracking}, but the config says "
                            f"tracking: {cfg.control.tracking}; refit or change control.tracking")
    return model, payload


def make_controller(model, cfg: Config, viability=None):
    """The config's deadbeat controller over a fitted map: (s, ref, fixed alpha) -> Decision.

    ``viability`` is the model file's valid-region classifier (None: search the whole box).
    ``controller.kind: exact`` root-finds on the simulator instead (the fit then only gives bounds).
    """
    from .control.deadbeat import bounds_from_box

    bounds = bounds_from_box(model.box.low, model.box.high)
    c = cfg.controller
    if c.kind == "exact":
        from .scenarios.exact import exact_decide, sim_map

        bp, st = build(cfg)
        F = sim_map(bp, st)

        def exact(speed: float, ref: float, fixed: float | None = None):
            return exact_decide(bp, st, speed, ref, nominal_foot_placement=cfg.nominal.foot_placement,
                                nominal_push_off=cfg.nominal.push_off, bounds=bounds,
                                fixed_foot_placement=fixed, rule=c.one_sided_rule, step_map=F)

        return exact

    if c.adapt:
        from .learn.online import AdaptiveStepMap

        return AdaptiveController(AdaptiveStepMap(model, window=c.adapt_window, sigma=c.adapt_sigma,
                                                  noise=c.adapt_noise), cfg, bounds, viability)
    return fit_controller(model, cfg, bounds, viability)


class AdaptiveController:
    """The deadbeat controller on an online-corrected map (``controller.adapt``, learn/online.py):
    decides like :func:`fit_controller`; :meth:`observe` learns from the step the plant took and
    returns the map's error at it before and after the update (rad/s)."""

    def __init__(self, adaptive, cfg: Config, bounds, viability=None):
        self.map = adaptive
        self._decide = fit_controller(adaptive, cfg, bounds, viability)

    def __call__(self, speed: float, ref: float, fixed: float | None = None):
        return self._decide(speed, ref, fixed)

    def observe(self, x: np.ndarray, next_speed: float) -> tuple[float, float]:
        before = self.map.mean(*x) - next_speed
        self.map.observe(x, next_speed)
        return before, self.map.mean(*x) - next_speed


def fit_controller(model, cfg: Config, bounds, viability=None):
    """Eqs. 12-15 on any map with the ``control.deadbeat.StepMap`` interface, with the config's
    refinement, side rule and valid-probability margins: (s, ref, fixed alpha) -> Decision."""
    from .control.deadbeat import decide

    c = cfg.controller

    def controller(speed: float, ref: float, fixed: float | None = None):
        return decide(model, speed, ref, nominal_foot_placement=cfg.nominal.foot_placement,
                      nominal_push_off=cfg.nominal.push_off, bounds=bounds, refinement=c.refinement,
                      gain=c.gain, tolerance=c.tolerance, max_iterations=c.max_iterations,
                      fixed_foot_placement=fixed, rule=c.one_sided_rule, viability=viability,
                      valid_probability=c.valid_probability)

    return controller


def control_stage(cfg: Config, out: str | Path, *, speed: float, ref: float,
                  foot_placement: float | None = None, model_path: str | Path | None = None,
                  verify: bool = False) -> dict[str, Any]:
    """``deadbeat control``: one decision (and, with ``verify``, the step on the plant)."""
    from .errors import UserError
    from .robot import resolve
    cfg = resolve(cfg)
    for name, v in (("--speed", speed), ("--ref", ref)):
        if not (np.isfinite(v) and -MAX_SPEED <= v < 0):
            raise UserError(f"{name}: {v!r} is out of range; allowed: -{MAX_SPEED:g} <= speed < 0 rad/s")
    model, payload = load_model_for(cfg, model_path or Path(out) / "model.joblib")
    if foot_placement is not None:
        lo, hi = model.box.low[1], model.box.high[1]
        if not (np.isfinite(foot_placement) and lo <= foot_placement <= hi):
            raise UserError(f"--foot-placement: {foot_placement!r} is out of range; allowed: "
                            f"{lo:g} <= foot placement <= {hi:g} rad (the training box)")
    in_box = bool(model.box.contains(np.array([[speed, model.box.low[1], model.box.low[2]]]))[0])
    controller = make_controller(model, cfg, payload.get("valid_classifier"))
    controller(speed, ref, foot_placement)  # warm-up: first-call overheads are not the decision
    d = controller(speed, ref, foot_placement)
    summary: dict[str, Any] = {
        "foot_placement": d.foot_placement, "push_off": d.push_off, "iterations": d.iterations,
        "predicted_next_speed": d.predicted_next_speed, "saturated": d.saturated,
        "microseconds": d.microseconds, "mode": d.mode, "converged": d.converged,
        "hit_iteration_cap": d.hit_iteration_cap, "speed_in_training_box": in_box,
        "fell_back": d.fell_back, "viable": d.viable, "valid_probability": d.valid_probability,
    }
    if verify:
        plant = simulated_plant(cfg, metrics=False)
        r = plant.step(*plant.mid_stance(speed), d.foot_placement, d.push_off)
        summary["simulated_next_speed"] = r.next_speed
        summary["simulated_status"] = r.status
    return summary


def _reference_speed(cfg: Config, gait_path: Path, explicit: bool) -> tuple[float, str]:
    """The gait's own mid-stance speed from gait.h5 (same tracking), else the config's.

    A gait file named explicitly must exist and be one; the default one is optional.
    """
    import h5py

    from .errors import DataFileError

    if not gait_path.is_file():
        if explicit:
            raise DataFileError(f"--gait: gait file not found: {gait_path}")
        return cfg.scenarios.reference_speed, "config"
    try:
        with h5py.File(gait_path, "r") as f:
            if f.attrs.get("format") != "deadbeat-gait":
                raise DataFileError(f"{gait_path}: not a deadbeat gait file")
            # a gait solved for its speed, or for the push-off that makes a given speed periodic
            if f.attrs.get("tracking") == cfg.control.tracking and \
                    f.attrs.get("solved_for") in ("mid_stance_speed", "push_off"):
                return float(f["metrics"].attrs["mid_stance_speed"]), str(gait_path)
    except (OSError, KeyError):
        if explicit:
            raise DataFileError(f"{gait_path}: unreadable gait file") from None
    return cfg.scenarios.reference_speed, "config"


#: the stepping-stone spread that ``scenarios.stone_foot_placement: auto`` looks for (rad): the
#: paper's 0.2, and at least 0.1
STONE_SPREAD = (0.2, 0.1)


def auto_stones(controller, ref: float, low: float, high: float, n: int = 41) -> tuple[float, float]:
    """Foot placements for the stepping stones inside the fitted valid region.

    At the reference speed, a foot placement is usable when the controller, told to place the foot
    there, reaches the reference (converged, not saturated, admitted by the valid-region classifier).
    The stones spread over the paper's 0.2 rad at the middle of the longest usable run, or over the
    whole run if it is shorter; a run under 0.1 rad is refused with the reason.
    """
    from .errors import UserError

    def usable(a: float) -> bool:
        d = controller(ref, ref, float(a))
        return d.converged and not d.saturated and d.viable

    grid = np.linspace(low, high, n)
    ok = np.array([usable(a) for a in grid])
    edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(np.int8), [0]])))
    runs = [(float(grid[i]), float(grid[j - 1])) for i, j in zip(edges[::2], edges[1::2], strict=True)]
    best = max(runs, key=lambda r: r[1] - r[0], default=None)
    if best is None or best[1] - best[0] < STONE_SPREAD[1] - 1e-12:
        width = 0.0 if best is None else best[1] - best[0]
        raise UserError(f"scenarios.stone_foot_placement: auto: at the reference speed {ref:.4g} rad/s "
                        f"the fitted valid region allows foot placements over {width:.3f} rad only; "
                        f"the stepping stones need at least {STONE_SPREAD[1]:g} rad: give "
                        "scenarios.stone_foot_placement explicitly or sample a larger box")
    mid, half = 0.5 * (best[0] + best[1]), 0.5 * min(STONE_SPREAD[0], best[1] - best[0])
    return mid - half, mid + half


def scenario_stage(cfg: Config, out: str | Path, name: str, *, model_path: str | Path | None = None,
                   gait_path: str | Path | None = None, stones_file: str | Path | None = None,
                   plots: bool = True, progress: Progress = _noop) -> dict[str, Any]:
    """``deadbeat scenario NAME``: closed loop on the plant; CSV, plots, GIF."""
    from .errors import UserError
    from .io.tables import read_column_csv, write_csv
    from .robot import resolve
    from .scenarios.runner import (
        StepRecord,
        random_stones,
        run_closed_loop,
        sinusoid_references,
        stones_to_foot_placements,
    )

    if name not in SCENARIOS:
        raise UserError(f"scenario: {name!r} is not one of {', '.join(SCENARIOS)}")
    cfg = resolve(cfg)
    out = Path(out)
    folder = out / f"scenario-{name}"
    model, payload = load_model_for(cfg, model_path or out / "model.joblib")
    ref, ref_source = _reference_speed(cfg, Path(gait_path) if gait_path else out / "gait.h5",
                                       explicit=gait_path is not None)
    plant = simulated_plant(cfg)  # what is simulated; the controller knows only the model's fit
    bp = build_plant(cfg)

    def controller_for_run():  # an adaptive controller starts each run from the fit alone
        return make_controller(model, cfg, payload.get("valid_classifier"))

    controller = controller_for_run()
    sc = cfg.scenarios
    runs = []
    if name == "perturbation":
        for s0 in sc.perturbation_speeds:
            progress(f"perturbation from {s0:g} rad/s")
            runs.append(run_closed_loop(plant, controller_for_run(), s0,
                                        [ref] * sc.perturbation_steps, name=f"start {s0:g}",
                                        dense=plots and not runs))  # only the first is animated
    elif name == "tracking":
        refs = sinusoid_references(ref, sc.tracking_amplitude, sc.tracking_period, sc.tracking_steps)
        runs.append(run_closed_loop(plant, controller, ref, refs, name="tracking", dense=plots))
    else:
        if stones_file is not None:
            try:
                alphas = stones_to_foot_placements(read_column_csv(stones_file, "x"),
                                                   bp.params.leg_length)
            except (OSError, ValueError) as exc:
                raise UserError(f"--stones: {exc}") from None
        else:
            span = sc.stone_foot_placement
            if span == AUTO:
                span = auto_stones(controller, ref, model.box.low[1], model.box.high[1])
                progress(f"stepping stones: foot placements in [{span[0]:.3f}, {span[1]:.3f}] rad "
                         "(auto: inside the fitted valid region)")
            alphas = random_stones(*span, sc.stones, sc.seed)
        lo, hi = model.box.low[1], model.box.high[1]
        for i, a in enumerate(alphas):
            if not lo <= a <= hi:
                raise UserError(f"--stones: stone {i + 1} asks for foot placement {a:.4f} rad; "
                                f"allowed: {lo:g}..{hi:g} rad (the training box)")
        runs.append(run_closed_loop(plant, controller, ref, [ref] * len(alphas),
                                    name="stepping-stones", foot_placements=alphas, dense=plots))
    records = [r for run in runs for r in run.records]
    cols = ["run", *(f.name for f in dataclasses.fields(StepRecord))]
    rows = [[run.name, *dataclasses.astuple(r)] for run in runs for r in run.records]
    files = [str(write_csv(folder / "steps.csv", cols, rows))]
    if plots:
        from .plots.gait import animate_steps
        from .plots.scenarios import plot_perturbation, plot_stepping_stones, plot_tracking

        a0, p0 = cfg.nominal.foot_placement, cfg.nominal.push_off
        ok_runs = [r for r in runs if r.records]
        lim = cfg.control.torque_limit
        if name == "perturbation":
            files.append(str(plot_perturbation(ok_runs, ref, a0, p0, folder / "figure.png", lim)))
        elif name == "tracking":
            files.append(str(plot_tracking(runs[0], a0, p0, folder / "figure.png", lim)))
        else:
            files.append(str(plot_stepping_stones(runs[0], ref, folder / "figure.png", lim)))
        trajs = [t for run in runs[:1] for t in run.trajectories]
        if trajs:
            progress("animating")
            files += [str(p) for p in animate_steps(bp, trajs, folder / "walk.gif", fps=20,
                                                    title=f"deadbeat scenario: {name}")]
    # max relative error from the first controlled step on (each record's simulated result)
    errs = [abs(r.error) / abs(r.reference) for r in records if np.isfinite(r.error)]
    failed = [run for run in runs if run.failed]
    return {
        "scenario": name, "reference": ref, "reference_source": ref_source,
        "steps": len(records), "runs": [run.name for run in runs],
        "max_rel_error": max(errs) if errs else float("nan"),
        "mean_iterations": float(np.mean([r.iterations for r in records])) if records else 0.0,
        "max_iterations": int(max((r.iterations for r in records), default=0)),
        "saturated_steps": int(sum(r.saturated for r in records)),
        "fell_back_steps": int(sum(r.fell_back for r in records)),
        "iteration_cap_steps": int(sum(r.hit_iteration_cap for r in records)),
        "failed": bool(failed), "failure": failed[0].failure if failed else "",
        "failed_at_step": failed[0].records[-1].step if failed else None,
        "files": files,
    }
