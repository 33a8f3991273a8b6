"""``deadbeat fit``: the control-affine fit plus GP (paper 4.2) and the valid-region classifier."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from threadpoolctl import threadpool_limits

from .. import __version__
from ..config import RESCUE_SIMULATORS, SECTION_SIMULATORS, Config, config_to_yaml
from ..control.reference import phase_b_target
from ..errors import ConfigError, DataFileError
from ..io.datasets import read_samples
from ..io.modelfile import write_model_file
from ..learn.fitting import accuracy, fit_and_score, split_indices
from ..learn.gp import Box
from ..learn.viability import (
    MARGIN_FAILURES,
    ValidRegionClassifier,
    classifier_scores,
    distilled_classifier,
    fit_margin_model,
    margins_readable,
    step_margins,
)
from ..scenarios.rescue import fit_rescue_policy
from ..scenarios.sections import fit_section_policy
from ..sim.build import build, build_plant, simulated_plant
from ..sim.fast import CompiledPlant
from .common import Progress, file_sha256, quiet


def training_box(samples) -> tuple[np.ndarray, np.ndarray]:
    """The sampled box (the dataset's ``box`` attribute), or the inputs' extent for a points design."""
    if str(samples.attrs.get("design", "")) != "points" and "box" in samples.attrs:
        b = np.array(json.loads(samples.attrs["box"]), dtype=float)  # rows: s, a, p as (low, high)
        return b[:, 0], b[:, 1]
    return samples.inputs.min(axis=0), samples.inputs.max(axis=0)


INPUT_NAMES = ("mid-stance speed", "foot placement", "push-off")


def fit_stage(cfg: Config, out: str | Path, *, data: str | Path | None = None,
              test_data: str | Path | None = None, progress: Progress = quiet,
              plots: bool = True, jobs: int = 1) -> dict[str, Any]:
    """``deadbeat fit``: affine + GP on the valid rows of a samples file; writes model.joblib.

    ``test_data`` is a separate samples file (any design, the same model and control) the fit and
    the valid-region classifier are also scored on; with it ``fit.test_fraction`` may be 0.
    ``jobs``: worker processes for the section and recovery maps (one task per section).

    BLAS runs on one thread throughout: every matrix here is small (at most a few thousand rows),
    and OpenBLAS's second thread spins whenever the other core is busy (measured: a 66-feature
    logistic regression 0.105 s on two threads beside one busy core, 0.016 s on one).
    """
    with threadpool_limits(1):
        return _fit_stage(cfg, out, data=data, test_data=test_data, progress=progress, plots=plots,
                          jobs=jobs)


def _fit_stage(cfg: Config, out: str | Path, *, data: str | Path | None, test_data: str | Path | None,
               progress: Progress, plots: bool, jobs: int) -> dict[str, Any]:
    out = Path(out)
    data = Path(data) if data is not None else out / "samples.h5"
    samples = read_samples(data)
    X, y = samples.inputs[samples.valid], samples.next_speed[samples.valid]
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(y))):
        raise DataFileError(f"{data}: valid rows with non-finite inputs or next speed; the file "
                            "is damaged")
    held_out = _read_test_data(test_data, samples, data) if test_data is not None else None
    if cfg.fit.test_fraction == 0 and held_out is None:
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
    margin_model, margin_summary = _fit_margin_model(cfg, samples, box, progress)
    section_policy = _fit_section_policy(cfg, box, progress, jobs)
    rescue_policy = _fit_rescue_policy(cfg, box, progress, jobs)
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
        "margin_model": margin_model, "margin_model_scores": margin_summary,
        "section_policy": section_policy,
        "rescue_policy": rescue_policy,
        "rescue_scores": None if rescue_policy is None else {
            f"{t:g}": {"keep_accuracy": m.accuracy[0], "rescue_accuracy": m.accuracy[1]}
            for t, m in rescue_policy.maps.items()},
    }
    files = [str(write_model_file(out / "model.joblib", payload))]
    if plots and len(res.test):
        from ..plots.fit import plot_parity, plot_residuals

        pred = res.model.predict(X, warn=False)
        is_test = np.zeros(len(y), bool)
        is_test[res.test] = True
        files.append(str(plot_parity(y, pred.affine, pred.mean, is_test, out / "fit-parity.png")))
        files.append(str(plot_residuals(X, pred.affine - y, pred.mean - y,
                                        out / "fit-residuals.png")))
    return {"n_train": int(len(res.train)), "n_test": int(len(res.test)),
            "affine": res.affine_scores, "affine_gp": res.affine_gp_scores,
            "kernel": str(gpr.kernel_), "gp_target": res.model.target, "seconds": seconds,
            "valid_classifier": classifier_summary, "margin_model": margin_summary,
            **({"test_data": test_summary} if test_summary is not None else {}),
            "data": str(data),
            "file": files[0], "files": files}


#: config sections a test file must share with the training samples (the robot and its control)
SAME_PLANT = ("model", "control")


def _read_test_data(path: str | Path, samples, data: Path):
    """The ``--test-data`` samples, refused in one line if made with another model or control."""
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


def _fit_margin_model(cfg: Config, samples, box, progress: Progress):
    """The failure margins' model that ``controller.choose: max-margin`` ranks controls by
    (``learn.viability.MarginModel``), on the classifier's training split; scored on the held-out
    split by whether its smallest margin's sign says which steps fail by flight or a short swing.

    Returns (model or None, summary for ``fit --json``); skipped, with the reason, where the
    samples' margins cannot be read (``margins_readable``) or too few steps read them.
    """
    if not margins_readable(cfg):
        return None, {"skipped": "margins are read by the compiled simulator without torque limits "
                                 "(simulation.simulator: fast, no control.torque_limit)"}
    tr, te = split_indices(len(samples.valid), cfg.fit.test_fraction, cfg.fit.seed)
    progress(f"fitting the failure margins' model on {len(tr)} samples")
    t0 = time.perf_counter()
    try:
        mm = fit_margin_model(box, samples.inputs[tr], step_margins(cfg, samples.inputs[tr]),
                              seed=cfg.fit.seed)
    except ValueError as e:
        return None, {"skipped": str(e)}
    summary: dict[str, Any] = {"n_train": int(len(tr)), "margins": len(mm.names_),
                               "seconds": time.perf_counter() - t0}
    if len(te):
        fails = np.isin(np.asarray(samples.failure)[te], MARGIN_FAILURES)
        summary["edge_accuracy"] = float(np.mean((mm.score(samples.inputs[te]) < 0) == fails))
        summary["n_test"] = int(len(te))
    return mm, summary


def _sampling_plant(cfg: Config, field: str, what: str, where: frozenset[str] = SECTION_SIMULATORS):
    """The config's plant the maps of ``field`` are sampled on (its own tracking and simulator); a
    ConfigError where its simulator cannot stop at a section (``where``)."""
    if cfg.simulation.simulator not in where:
        raise ConfigError(f"{field}: the {what} are sampled on simulation.simulator: "
                          f"{' or '.join(sorted(where))}; set it, or drop {field}")
    if cfg.simulation.simulator == "fast":
        return CompiledPlant.of(*build(cfg))
    return simulated_plant(cfg, metrics=False)


def _fit_rescue_policy(cfg: Config, box, progress: Progress, jobs: int):
    """The recovery maps of ``controller.rescue.sections`` (``scenarios.rescue``), sampled on the
    config's plant (compiled or MuJoCo) over the fitted box; None when the config has none."""
    r = cfg.controller.rescue
    if not r.sections:
        return None
    plant = _sampling_plant(cfg, "controller.rescue.sections", "recovery maps", RESCUE_SIMULATORS)
    progress(f"sampling and fitting the recovery maps at {len(r.sections)} phase-B sections "
             f"({r.samples} steps each)")
    return fit_rescue_policy(plant, r, phase_b_target(cfg.control), box.low, box.high, seed=cfg.fit.seed,
                             jobs=jobs, robots=_mismatched_robots(cfg, plant, r.mismatch))


#: mismatched robots the recovery maps are sampled over (``controller.rescue.mismatch``)
MISMATCHED_ROBOTS = 16


def _mismatched_robots(cfg: Config, plant, m: float) -> tuple:
    """:data:`MISMATCHED_ROBOTS` plants of the config's backend whose masses and COM offsets are
    scaled by U(1 - m, 1 + m), their controller's torques computed on the model, as the robustness
    study's mismatched walks (``robustness.walks.plant_for``); none for ``m`` 0."""
    if m <= 0.0:
        return ()
    from ..robustness.walks import plant_for

    bp, st = build(cfg)
    robot = build_plant(cfg)
    rng = np.random.default_rng([cfg.fit.seed, 7919])
    return tuple(plant_for(plant, robot, st, bp, rng.uniform(1.0 - m, 1.0 + m, 6))
                 for _ in range(MISMATCHED_ROBOTS))


def _fit_section_policy(cfg: Config, box, progress: Progress, jobs: int):
    """The section maps of ``controller.sections`` (``scenarios.sections``), sampled on the config's
    plant (compiled or MuJoCo) over the fitted box; None when the config has no sections."""
    sections = cfg.controller.sections
    if not sections:
        return None
    plant = _sampling_plant(cfg, "controller.sections", "section maps")
    progress(f"sampling and fitting the section maps at {', '.join(f'{t:g}' for t in sections)} s")
    c = cfg.controller
    return fit_section_policy(plant, sections, box.low, box.high,
                              tolerance=c.section_tolerance, valid_probability=c.valid_probability,
                              min_remaining=c.section_min_remaining, seed=cfg.fit.seed, jobs=jobs)
