"""``deadbeat run``: the whole paper pipeline (gait, sample, fit, the three scenarios) in one call.

A stage is skipped when its outputs exist and its *key* is unchanged: a hash of the config sections
it reads and of the files it consumes, kept in ``OUT/run-state.json``. Editing the controller
re-runs only the scenarios; editing the model re-runs everything.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

from .config import Config, config_to_dict
from .errors import NoFixedPointError, UserError
from .io.atomic import write_text_atomic
from .stages import fit_stage, gait_stage, pipeline_scenarios, scenario_stage
from .stages.common import file_sha256

STATE_FILE = "run-state.json"

#: the config sections that make the simulated plant (``sim.build.simulated_plant``): the robot
#: it simulates, its tracking, its backend and, on MuJoCo, its contact and the hardware layer
PLANT_SECTIONS = ("model", "plant", "control", "simulation", "mujoco", "hardware")
#: config sections each stage reads
STAGE_SECTIONS = {
    "gait": (*PLANT_SECTIONS, "nominal", "gait"),
    "sample": (*PLANT_SECTIONS, "sample"),
    # the classifier's scores are reported at the controller's margin; the sections' and the
    # recovery's maps are sampled on the plant, the recovery's under pushes
    "fit": (*PLANT_SECTIONS, "fit", "controller"),
    "scenarios": (*PLANT_SECTIONS, "nominal", "controller", "scenarios"),
}
#: fields of a stage's sections that it does not read: a robustness push's pulse length moves
#: no undisturbed step
STAGE_IGNORES = {stage: {"mujoco": ("push_pulse",)} for stage in ("gait", "sample", "scenarios")}


def stage_key(cfg: Config, stage: str, files: list[Path]) -> str:
    """The hash that says a stage's outputs are up to date: the config sections it reads (less
    :data:`STAGE_IGNORES`) and its input files' contents."""
    d = config_to_dict(cfg)
    sections = {k: dict(d[k]) if isinstance(d[k], dict) else d[k] for k in STAGE_SECTIONS[stage]}
    for section, fields in STAGE_IGNORES.get(stage, {}).items():
        for f in fields:
            sections[section].pop(f, None)
    blob = yaml.safe_dump(sections, sort_keys=True)
    h = hashlib.sha256(blob.encode())
    for f in files:
        h.update(file_sha256(f).encode() if f.is_file() else b"missing")
    return h.hexdigest()


def run_pipeline(cfg: Config, out: str | Path, *, jobs: int = 2, force: bool = False,
                 log: Callable[[str], None] = print, console: Any = None,
                 plots: bool = True) -> dict[str, Any]:
    """Run every stage that is out of date; write ``report.md``; return one summary.

    ``plots=False`` skips every figure and animation (the numbers are the same).
    """
    from .learn.sampling import sample_stage
    from .report import write_report
    from .robot import resolve

    cfg = resolve(cfg)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    state_path = out / STATE_FILE
    try:
        state = json.loads(state_path.read_text()) if state_path.is_file() and not force else {}
    except ValueError:
        state = {}
    from .config import ModelConfig
    from .sim.plant import floor_name, plant_name

    summary: dict[str, Any] = {"stages": {}, "out": str(out), "paper_robot": cfg.model == ModelConfig(),
                               "plant": {"name": plant_name(cfg.simulation.simulator, cfg.control.tracking),
                                         "hardware": cfg.hardware.describe(),
                                         "floor": floor_name(cfg.simulation, cfg.mujoco)}}
    t_all = time.perf_counter()

    def run(stage: str, outputs: list[Path], inputs: list[Path], fn: Callable[[], dict]) -> dict:
        key = stage_key(cfg, stage, inputs)
        prev = state.get(stage, {})
        if prev.get("key") == key and all(p.exists() for p in outputs):
            log(f"{stage}: up to date, skipped")
            summary["stages"][stage] = {"skipped": True, **prev.get("summary", {})}
            return prev.get("summary", {})
        log(f"{stage}: running")
        t0 = time.perf_counter()
        res = fn()
        res = {**res, "stage_seconds": time.perf_counter() - t0}
        state[stage] = {"key": key, "summary": res}
        write_text_atomic(state_path, json.dumps(state, indent=1, default=str))
        summary["stages"][stage] = {"skipped": False, **res}
        return res

    try:
        run("gait", [out / "gait.h5"], [], lambda: gait_stage(cfg, out, progress=log, plots=plots))
    except NoFixedPointError as exc:  # e.g. tracking: computed-torque at the nominal controls
        speed = cfg.nominal.mid_stance_speed
        log(f"gait: {exc}; solving instead for the push-off that makes the nominal mid-stance speed "
            f"{speed:g} rad/s periodic (as `deadbeat gait --speed` does)")
        try:
            run("gait", [out / "gait.h5"], [],
                lambda: gait_stage(cfg, out, speed=speed, progress=log, plots=plots))
        except NoFixedPointError as exc2:
            log(f"gait: {exc2}; the scenarios use scenarios.reference_speed instead")
            summary["stages"]["gait"] = {"skipped": False, "error": f"{exc}; {exc2}"}
    def sample() -> dict:
        try:  # continue an interrupted run of the same design where there is one
            return sample_stage(cfg, out, jobs=jobs, force=True, resume=True, console=console,
                                plots=plots)
        except UserError:  # its checkpoint is from another config: start over
            return sample_stage(cfg, out, jobs=jobs, force=True, resume=False, console=console,
                                plots=plots)

    run("sample", [out / "samples.h5"], [], sample)
    run("fit", [out / "model.joblib"], [out / "samples.h5"], lambda: fit_stage(cfg, out, progress=log,
                                                                         plots=plots, jobs=jobs))
    scen: dict[str, Any] = {}

    def all_scenarios() -> dict:
        for name in pipeline_scenarios(cfg):
            log(f"scenario {name}")
            try:
                scen[name] = scenario_stage(cfg, out, name, progress=log, plots=plots)
            except UserError as exc:  # impossible for this robot (e.g. no room for the stones): say why
                log(f"scenario {name}: not run: {exc}")
                scen[name] = {"scenario": name, "error": str(exc)}
        return {"scenarios": scen}

    outputs = [out / f"scenario-{n}" / "steps.csv" for n in pipeline_scenarios(cfg)]
    run("scenarios", outputs, [out / "model.joblib", out / "gait.h5"], all_scenarios)
    summary["seconds"] = time.perf_counter() - t_all
    summary["report"] = str(write_report(out, summary, plots=plots))
    return summary
