"""``deadbeat robustness``: how long each controller walks under pushes, noise and model error.

The study is cut into independent tasks, run in-process, on loky workers or a Dask cluster
(``parallel.py``, as ``deadbeat sample``):

- ``walks`` (controller, disturbance, magnitude): ``robustness.walks`` walks from the periodic
  gait on the config's plant (``simulation.simulator``: reference, compiled or MuJoCo; every
  walk, Markov sample and basin steps it), each capped at ``max_steps``; steps to failure, the
  counted mean first-passage time with its exact Poisson interval (``markov.counted_mfpt``), RMS
  and max next-speed error;
- ``markov`` (controller, push or sensor, magnitude): the Markov chain of the disturbed closed loop
  on the binned mid-stance speed and its MFPT from the gait's bin (Byl & Tedrake 2009), which
  covers cells whose walks outlive the cap;
- ``basin`` (controller): undisturbed recovery from a grid of start speeds: the one-step basin
  (start speeds brought within 1 % of the gait speed in one step) and the N-step basin.

Every finished task is kept in ``robustness/.partial/`` (atomic JSON files under a fingerprint of
the config, the model file and the code version); an interrupted run continues where it stopped.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import math
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console

from .. import __version__
from ..config import Config, config_to_yaml
from ..io.atomic import write_text_atomic
from ..io.jsonsafe import json_safe
from ..io.tables import write_csv
from ..parallel import check_args, choose_mode, executor, progress_bar
from ..scenarios.controllers import carried_over, check_heights, fitted_simulator, load_model_for
from ..scenarios.loop import CONTROLLER_STATUS
from ..sim.build import build, build_plant, simulated_plant
from ..sim.plant import PUSH_MODELS, floor_name, plant_name
from ..sim.step import FAILURE_NAMES
from .controllers import carries_state, fit_config
from .markov import counted_mfpt, estimate_chain, mfpt_from, refine_chain
from .walks import (
    CONTROLLER_FAILED,
    DISTURBANCES,
    MARKOV,
    Draws,
    Walk,
    active_disturbances,
    basin,
    check_plant,
    disturbance_code,
    magnitudes,
    markov_step,
    mismatched,
    periodic_gait,
    plant_for,
    recovery,
    walk,
    walk_rng,
    walk_stream,
)

#: a start is recovered when the next speed is within this fraction of the gait speed
RECOVERED = 0.01
PARTIAL = ".partial"
FORMAT = "deadbeat-robustness-checkpoint"
#: rough seconds per closed-loop step (fit controllers; exact root-finds on ~20 simulated steps)
STEP_SECONDS = {"exact": 6e-3}
DEFAULT_STEP_SECONDS = 6e-4


@dataclass(frozen=True)
class Study:
    """What every task needs (picklable, hashable): the resolved config, the model file, the
    periodic gait (speed, step time and length, energy per step) the walks start from and aim at."""

    cfg: Config
    model_path: str
    reference: float
    step_time: float
    step_length: float
    energy: float  # J per step of the gait (joints' positive work plus push-off)

    @property
    def total_mass(self) -> float:
        from ..model.params import BipedParams

        return BipedParams.from_config(self.cfg.model).total_mass


@dataclass(frozen=True)
class Task:
    kind: str  # walks | markov | basin
    controller: str
    disturbance: str = ""
    index: int = -1  # magnitude index

    @property
    def key(self) -> str:
        return "-".join(str(x) for x in (self.kind, self.controller, self.disturbance, self.index) if x != "")


def plan(cfg: Config) -> list[Task]:
    """Every task of the study, the slow controller's first (so workers finish together)."""
    rc = cfg.robustness
    tasks = []
    for c in sorted(rc.controllers, key=lambda c: c != "exact"):
        tasks.append(Task("basin", c))
        for d in active_disturbances(cfg):
            for i in range(len(magnitudes(cfg, d))):
                tasks.append(Task("walks", c, d, i))
                # a chain on the speed needs the speed to be the state: not for an adapting
                # controller (it carries what it learnt) or a filtering one (its belief), nor under
                # computed torque (a push leaves tracking errors that the next step inherits)
                if (d in MARKOV and not cfg.controller.adapt and not carries_state(c, cfg)
                        and cfg.control.tracking == "ideal"):
                    tasks.append(Task("markov", c, d, i))
    return tasks


def estimated_seconds(cfg: Config, tasks: list[Task]) -> float:
    rc = cfg.robustness
    per = {"walks": rc.walks * rc.max_steps * 0.3,
           "markov": rc.markov_bins * rc.markov_samples + rc.markov_budget,
           "basin": rc.basin_points * rc.basin_steps}
    return sum(per[t.kind] * STEP_SECONDS.get(t.controller, DEFAULT_STEP_SECONDS) for t in tasks)


# ------------------------------------------------------------------------------ the unit of work
@functools.lru_cache(maxsize=2)
def _setting(study: Study):
    from ..control.deadbeat import bounds_from_box
    from .controllers import Setting

    model, payload = load_model_for(study.cfg, study.model_path)
    bp, st = build(study.cfg)
    plant_bp = build_plant(study.cfg)
    s = Setting(study.cfg, model, payload.get("valid_classifier"), bp, st, study.reference,
                bounds_from_box(model.box.low, model.box.high))
    return s, simulated_plant(study.cfg), plant_bp


def _controller(study: Study, name: str):
    """A fresh controller (rebuilt per walk only when it adapts: it must not carry what it learnt
    into another walk; the others are stateless, and ``linear`` linearises on every build)."""
    from .controllers import CONTROLLERS

    return CONTROLLERS[name](_setting(study)[0])


def _fall(r: Walk, d: Draws) -> dict[str, float | None] | None:
    """The step a walk fell on, as ``push.csv`` lists it: its start speed and controls, the push of
    that step and of the one before (N s, s after mid-stance) and, on uneven ground, its next
    foothold's height (m): what a reader steps a fall again from."""
    if r.fall is None:
        return None
    k = r.steps - 1
    speed, a, p = (_finite(float(x)) for x in r.fall)
    return {"speed": speed, "foot_placement": a, "push_off": p, "push": float(d.pushes[k, 0]),
            "push_time": float(d.pushes[k, 2]),
            "previous_push": float(d.pushes[k - 1, 0]) if k >= 1 else None,  # (none before the first)
            "previous_push_time": float(d.pushes[k - 1, 2]) if k >= 1 else None,
            "height": None if d.heights is None else float(d.heights[k])}


def run_task(study: Study, i: int, task: Task) -> tuple[int, dict[str, Any]]:
    """One task (in a worker); returns (i, a JSON-able result)."""
    s, plant, plant_bp = _setting(study)
    ctrl = _controller(study, task.controller)
    rc, ref = study.cfg.robustness, getattr(ctrl, "reference", study.reference)
    own = getattr(ctrl, "plant_of", None)  # a controller that walks a plant of its own (hzd)
    if own is not None:
        plant = own(plant_bp)
    t0 = time.perf_counter()
    if task.kind == "basin":
        starts = np.linspace(*rc.basin_speed, rc.basin_points)
        nxt = recovery(plant, ctrl, starts, ref, rc.basin_steps)
        out: dict[str, Any] = {"starts": starts.tolist(), "next_speeds": nxt.tolist()}
    else:
        m = magnitudes(study.cfg, task.disturbance)[task.index]
        if task.kind == "walks":
            out = {"walks": []}
            for w in range(rc.walks):
                d = DISTURBANCES[task.disturbance](rc, m, walk_rng(rc.seed, task.disturbance, task.index, w),
                                                   rc.max_steps, getattr(ctrl, "step_time", study.step_time))
                if w and hasattr(ctrl, "observe"):  # only an adapting controller carries state
                    ctrl = _controller(study, task.controller)
                walked = (plant if np.all(d.scales == 1.0) else own(mismatched(plant_bp, d.scales))) \
                    if own is not None else plant_for(plant, plant_bp, s.st, s.bp, d.scales)
                r = walk(walked, ctrl, ref, ref, d, walk_stream(rc.seed, task.disturbance, task.index, w))
                out["walks"].append({"steps": r.steps, "failed": r.failed, "failure": r.failure,
                                     "errors": r.errors.tolist(), "energy": float(r.energy.sum()),
                                     "distance": float(r.step_length.sum()),
                                     "peak_torque": _finite(r.peak_torque),
                                     "fall": _fall(r, d)})
        else:
            step = markov_step(plant, ctrl, ref, rc, task.disturbance, m, study.step_time)
            rng = np.random.default_rng([rc.seed, 1000 + disturbance_code(task.disturbance),
                                         task.index])
            edges = np.linspace(*rc.markov_speed, rc.markov_bins + 1)
            chain = estimate_chain(step, edges, rc.markov_samples, rng)
            if rc.markov_budget:
                chain = refine_chain(step, chain, ref, rc.markov_budget, rc.max_steps, rng)
            falls = int(np.rint(chain.fail * chain.counts).sum())
            out = {"mfpt": mfpt_from(chain, ref), "sampled_steps": int(chain.counts.sum()),
                   "sampled_falls": falls}
    out["seconds"] = time.perf_counter() - t0
    out["reference"] = ref
    if own is not None:
        out["walked_on"] = ctrl.plant_name
    return i, out


# ------------------------------------------------------------------------------ checkpoint
def fingerprint(study: Study) -> str:
    h = hashlib.sha256(f"{FORMAT}-v1\0{__version__}\0".encode())
    h.update(config_to_yaml(study.cfg).encode())
    h.update(Path(study.model_path).read_bytes())
    h.update(f"\0{study.reference!r}\0{study.step_time!r}\0{study.step_length!r}".encode())
    return h.hexdigest()


def _open_partial(folder: Path, fp: str, force: bool) -> dict[str, dict[str, Any]]:
    """The results kept by an earlier run with the same fingerprint (else the folder starts over)."""
    manifest = folder / "manifest.json"
    if folder.exists() and not force:
        try:
            if json.loads(manifest.read_text()).get("fingerprint") == fp:
                kept = {}
                for f in folder.glob("task-*.json"):
                    with contextlib.suppress(OSError, ValueError):
                        kept[f.stem[5:]] = json.loads(f.read_text())
                return kept
        except (OSError, ValueError, AttributeError):
            pass
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    write_text_atomic(manifest, json.dumps({"format": FORMAT, "fingerprint": fp}))
    return {}


# ------------------------------------------------------------------------------ summary
def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def failure_name(code: int) -> str:
    """A walk's failure: the step's (sim.step.Failure) or ``controller`` (no finite controls)."""
    return CONTROLLER_STATUS if code == CONTROLLER_FAILED else FAILURE_NAMES[code]


def _basin(study: Study, r: dict[str, Any]) -> dict[str, Any]:
    starts, nxt = np.array(r["starts"]), np.array(r["next_speeds"], dtype=float)
    ref = r.get("reference", study.reference)  # a controller's own orbit (hzd), else the study's
    tol = RECOVERED * abs(ref)
    one = np.abs(nxt[:, 0] - ref) <= tol
    n_step = np.abs(nxt[:, -1] - ref) <= tol
    return {"one_step": basin(starts, one, ref), "n_step": basin(starts, n_step, ref),
            "steps": int(nxt.shape[1]), "within": RECOVERED}


def cell_summary(study: Study, magnitude: float, r: dict[str, Any], markov: dict[str, Any] | None,
                 basin_one_step: list[float]) -> dict[str, Any]:
    """One row of summary.json (see the issue): counted MFPT and interval, errors, basin, Markov."""
    steps = np.array([w["steps"] for w in r["walks"]])
    failed = np.array([w["failed"] for w in r["walks"]], dtype=bool)
    c = counted_mfpt(steps, failed)
    errs = np.concatenate([np.asarray(w["errors"], dtype=float) for w in r["walks"]] + [np.zeros(0)])
    rms = float(np.sqrt(np.mean(errs ** 2))) if errs.size else math.nan
    reasons: dict[str, int] = {}
    for w in r["walks"]:
        if w["failed"]:
            reasons[failure_name(w["failure"])] = reasons.get(failure_name(w["failure"]), 0) + 1
    m = None if markov is None else markov["mfpt"]
    lo, hi = c["ci95"]
    energy = sum(w["energy"] for w in r["walks"])
    distance = sum(w["distance"] for w in r["walks"])
    good_steps = sum(len(w["errors"]) for w in r["walks"])
    peaks = [w["peak_torque"] for w in r["walks"] if w.get("peak_torque") is not None]
    weight = study.total_mass * study.cfg.model.g
    return {
        "magnitude": magnitude, "walks": c["walks"], "falls": c["falls"], "censored": c["censored"],
        "steps_walked": c["steps_walked"], "mean_steps_to_failure": _finite(c["mean_steps_to_failure"]),
        "ci95": [_finite(lo), _finite(hi)], "markov": markov is not None,
        "markov_sampled_steps": None if markov is None else markov["sampled_steps"],
        "markov_sampled_falls": None if markov is None else markov["sampled_falls"],
        "markov_mfpt": None if m is None else _finite(m),
        "markov_within_ci": None if m is None or c["falls"] == 0 else bool(lo <= m <= hi),
        "rms_error": _finite(rms),
        "rms_error_pct": _finite(100 * rms / abs(r.get("reference", study.reference))),
        "max_abs_error": _finite(float(np.max(np.abs(errs)))) if errs.size else None,
        "energy_per_step": _finite(energy / good_steps) if good_steps else None,
        "cost_of_transport": _finite(energy / (weight * distance)) if distance > 0 else None,
        "peak_torque": max(peaks) if peaks else None,
        "failures": reasons, "basin": basin_one_step,
    }


def _summarise(study: Study, results: dict[str, dict[str, Any]]) -> dict[str, Any]:
    rc = study.cfg.robustness
    out: dict[str, Any] = {}
    for c in rc.controllers:
        basin_task = results[Task("basin", c).key]
        b = _basin(study, basin_task)
        entry: dict[str, Any] = {"basin": b}
        if "walked_on" in basin_task:  # a controller with a plant of its own (hzd)
            entry["walked_on"] = basin_task["walked_on"]
        for d in active_disturbances(study.cfg):
            rows = []
            for i, m in enumerate(magnitudes(study.cfg, d)):
                mk = results.get(Task("markov", c, d, i).key)
                rows.append(cell_summary(study, m, results[Task("walks", c, d, i).key], mk, b["one_step"]))
            entry[d] = rows
        out[c] = entry
    return out


#: the fall's columns of a disturbance's CSV (``fall_<key>``, :func:`_fall`)
FALL_COLUMNS = ("speed", "foot_placement", "push_off", "push", "push_time", "previous_push",
                "previous_push_time", "height")


def _blank(x: float | None) -> float | str:
    return "" if x is None else x


def _write_tables(folder: Path, study: Study, results: dict[str, dict[str, Any]]) -> list[str]:
    rc = study.cfg.robustness
    files = []
    for d in active_disturbances(study.cfg):
        rows = []
        for c in rc.controllers:
            for i, m in enumerate(magnitudes(study.cfg, d)):
                for w, r in enumerate(results[Task("walks", c, d, i).key]["walks"]):
                    e = np.asarray(r["errors"], dtype=float)
                    name = failure_name(r["failure"]) if r["failed"] else ""
                    fall = r.get("fall") or {}  # (a study resumed from before falls were kept: none)
                    rows.append([c, m, w, r["steps"], int(r["failed"]), name,
                                 float(np.sqrt(np.mean(e ** 2))) if e.size else "",
                                 float(np.max(np.abs(e))) if e.size else "",
                                 *(_blank(fall.get(k)) for k in FALL_COLUMNS)])
        files.append(str(write_csv(folder / f"{d}.csv", ["controller", "magnitude", "walk", "steps",
                                                         "failed", "failure", "rms_error", "max_abs_error",
                                                         *(f"fall_{k}" for k in FALL_COLUMNS)],
                                   rows)))
    rows = []
    for c in rc.controllers:
        r = results[Task("basin", c).key]
        for s0, nxt in zip(r["starts"], r["next_speeds"], strict=True):
            rows.append([c, s0, *nxt])
    files.append(str(write_csv(folder / "basins.csv", ["controller", "start_speed"] +
                               [f"speed_after_{k + 1}" for k in range(rc.basin_steps)], rows)))
    return files


# ------------------------------------------------------------------------------ the stage
def walked_on(cfg: Config) -> dict[str, str]:
    """The plant every number of the study was walked on, as summary.json and report.md name it."""
    sim, tracking = cfg.simulation.simulator, cfg.control.tracking
    push = PUSH_MODELS.get(sim)
    return {"simulator": sim, "tracking": tracking, "name": plant_name(sim, tracking),
            "robot": "plant:" if cfg.plant is not None else "model:",
            "hardware": cfg.hardware.describe(),
            "floor": floor_name(cfg.simulation, cfg.mujoco),
            "push": None if push is None else push(cfg.mujoco.push_pulse)}


def robustness_stage(cfg: Config, out: str | Path, *, model_path: str | Path | None = None,
                     gait_path: str | Path | None = None, jobs: int = 1, backend: str = "loky",
                     scheduler: str | None = None, force: bool = False, plots: bool = True,
                     console: Console | None = None) -> dict[str, Any]:
    """Run (or finish) the study and write ``OUT/robustness/``: CSVs, figures, summary.json, report.md."""
    from ..robot import resolve

    check_args(jobs, backend, scheduler)
    cfg = resolve(cfg)
    check_plant(cfg)  # (decisions within the step on another plant: refused when the config was read)
    out = Path(out)
    model_path = Path(model_path or out / "model.joblib")
    model, payload = load_model_for(cfg, model_path)  # a clear error before any work
    note = carried_over(cfg, payload)
    if note and console is not None:
        console.print(note)
    if "terrain" in active_disturbances(cfg):  # controllers told the next foothold's height
        for name in cfg.robustness.controllers:
            c = fit_config(name, cfg)
            if c is not None:
                check_heights(c, len(model.box.low), f"robustness.terrain ({name})")
    t0 = time.perf_counter()
    ref, step_time, step_length, energy = periodic_gait(cfg)
    study = Study(cfg, str(model_path.resolve()), ref, step_time, step_length, energy)
    for name in cfg.robustness.controllers:  # a part the plant or the file lacks: refused before any walk
        _controller(study, name)
    folder = out / "robustness"
    partial = folder / PARTIAL
    tasks = plan(cfg)
    results = _open_partial(partial, fingerprint(study), force)
    todo = [(i, t) for i, t in enumerate(tasks) if t.key not in results]
    mode = choose_mode(jobs, backend, scheduler, len(todo), estimated_seconds(cfg, [t for _, t in todo]))
    bar = progress_bar(console, "robustness", "tasks", len(tasks), len(tasks) - len(todo))
    try:
        with executor(functools.partial(run_task, study), mode, jobs, scheduler) as run:
            for i, r in run(todo):
                key = tasks[i].key
                write_text_atomic(partial / f"task-{key}.json", json.dumps(r))
                results[key] = r
                if bar is not None:
                    bar.update(bar.task_ids[0], advance=1)
    finally:
        if bar is not None:
            bar.stop()
    summary_rows = _summarise(study, results)
    files = _write_tables(folder, study, results)
    summary = {
        "plant": {**walked_on(cfg), "fitted_on": fitted_simulator(payload)},
        "reference_speed": ref, "step_time": step_time, "model": str(model_path), "folder": str(folder),
        "gait": {"mid_stance_speed": ref, "step_time": step_time, "step_length": step_length,
                 "energy_per_step": energy,
                 "cost_of_transport": energy / (study.total_mass * cfg.model.g * step_length)},
        "controllers": summary_rows,
        "magnitudes": {d: list(magnitudes(cfg, d)) for d in active_disturbances(cfg)},
        "units": {"push": "N s (standard deviation)", "sensor": "rad/s (standard deviation)",
                  "mismatch": "relative half-width of the scale factors",
                  "terrain": "m (standard deviation of each foothold's height over the last; "
                             "terrain: the controller sees the next foothold, terrain_blind: it "
                             "assumes flat ground)"},
        "walks": cfg.robustness.walks, "max_steps": cfg.robustness.max_steps,
        "tasks": len(tasks), "resumed": len(tasks) - len(todo), "backend": mode, "jobs": jobs,
        "task_seconds": float(sum(r.get("seconds", 0.0) for r in results.values())),
        "task_seconds_by_controller": {c: {k: float(sum(results[t.key]["seconds"] for t in tasks
                                                        if t.controller == c and t.kind == k))
                                           for k in ("walks", "markov", "basin")}
                                       for c in cfg.robustness.controllers},
    }
    if plots:
        from ..plots.robustness import robustness_figures

        walks = {(t.controller, t.disturbance, t.index): results[t.key] for t in tasks if t.kind == "walks"}
        files += robustness_figures(summary, walks, folder)
    from ..report import robustness_markdown, update_robustness_section

    text = robustness_markdown(summary, plots=plots)
    files.append(str(write_text_atomic(folder / "report.md", text)))
    summary["seconds"] = time.perf_counter() - t0
    summary["files"] = files + [str(folder / "summary.json")]
    write_text_atomic(folder / "summary.json", json.dumps(json_safe(summary), indent=1))
    main_report = update_robustness_section(out)  # the pipeline's report.md gets the table
    if main_report is not None:
        summary["files"].append(str(main_report))
    shutil.rmtree(partial, ignore_errors=True)
    return summary
