"""Decisions within phase A on MuJoCo (``controller.sections``): do they buy `robust` steps under
pushes on a robot's floor? (docs/hardware-pushes.md, "Decisions within phase A")

    python bench/within_step.py --config configs/hardware.yaml --model artifacts/hardware/model.joblib
    python bench/within_step.py ... --seed 24142 --variants off,maps

``--model`` is the config's fitted model file (``deadbeat run -c CONFIG -o DIR``, its ``gait.h5``
beside it). Each variant is a model file and `robust`'s study on it (20 walks x 500 steps under
``--pushes`` N s, seed ``--seed``), walked on the config's plant:

- ``off``: the model as fitted, no decision within the step (configs/hardware.yaml as shipped);
- ``maps``: the section maps of ``controller.sections`` (``scenarios.sections``) sampled on the
  config's plant at ``--sections``, the policy as on the compiled plant (a step whose controlled
  joints start faster than 0.01 rad/s keeps its plan);
- ``maps-anystart``: the same maps, taken whatever the joints' rates at mid-stance (under computed
  torque they are 0.01-0.03 rad/s after an ordinary step);
- ``guard``: the swing guard at the sections instead of maps: the rest of phase A stepped on the
  model's compiled plant from the state read (its reference re-planned from there, as the loop
  does), and where that scuffs (``swing_too_short``) the foot placed further by
  ``scenarios.controllers.SwingGuard``'s search (``further_foot_placement``: 0.005 rad apart, 0.01
  past the first that walks);
- ``guard-cone``: the same on the model under a friction cone of ``--cone`` (a placement that slips
  there does not count as walking).

Prints the section maps' accuracy, each variant's steps per fall and its falls by name; writes
``within_step`` of bench/results.json.
"""

from __future__ import annotations

import argparse
import dataclasses
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
from common import RESULTS, finish, print_table, start, update_results

from deadbeat_cli.config import load_config, replace
from deadbeat_cli.io.modelfile import read_model_file, write_model_file
from deadbeat_cli.robustness.study import robustness_stage
from deadbeat_cli.scenarios.controllers import further_foot_placement
from deadbeat_cli.scenarios.sections import fit_section_policy
from deadbeat_cli.sim.build import build, simulated_plant
from deadbeat_cli.sim.fast import CompiledPlant
from deadbeat_cli.sim.step import Failure

VARIANTS = ("off", "maps", "maps-anystart", "guard", "guard-cone")


class SectionGuard:
    """The swing guard at phase-A sections (module docstring): a section policy without maps."""

    def __init__(self, bp, st, sections: tuple[float, ...], high: float, min_remaining: float = 0.05):
        self.bp, self.st, self.high, self.min_remaining = bp, st, float(high), float(min_remaining)
        self.sections = tuple(float(t) for t in sections)
        self.maps = dict.fromkeys(self.sections)  # what the controller's builder checks against the config
        self._build()

    def _build(self) -> None:
        # the rest of phase A from the section: its reference re-planned over what is left of it
        self._plants = {t: CompiledPlant.of(self.bp, dataclasses.replace(
            self.st, duration_a=max(self.st.duration_a - t, self.min_remaining),
            min_swing_time=self.st.min_swing_time - t)) for t in self.sections}

    def __getstate__(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k != "_plants"}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._build()

    def _fails(self, t: float, th, thd, a: float, p: float) -> Failure:
        return self._plants[t].step(np.asarray(th), np.asarray(thd), a, p).failure

    def __call__(self, s, reference: float):
        kept = self._fails(s.time, s.th, s.thd, s.foot_placement, s.push_off)
        if s.replanned or kept != Failure.SWING_TOO_SHORT:
            return None
        a = further_foot_placement(lambda a: self._fails(s.time, s.th, s.thd, a, s.push_off) == Failure.OK,
                                   s.foot_placement, self.high)
        return None if a is None else (a, s.push_off)


def _cell(c: dict) -> str:
    """Steps per fall, its 95 % interval and the falls; no fall: the steps walked."""
    if not c["falls"]:
        return f"no fall in {c['steps']:,} steps"
    lo, hi = c["interval"]
    return f"{c['mfpt']:,.0f} [{lo:,.0f}, {hi:,.0f}] ({c['falls']} falls)"


def _model_files(cfg, payload: dict, sections: tuple[float, ...], cone: float, folder: Path,
                 variants: list[str]) -> tuple[dict[str, Path], dict]:
    files, scores = {}, {}
    bp, st = build(cfg)
    high = float(payload["box_high"][1])
    policy = None
    if any(v.startswith("maps") for v in variants):
        t0 = time.perf_counter()
        c = cfg.controller
        policy = fit_section_policy(simulated_plant(cfg, metrics=False), sections, payload["box_low"],
                                    payload["box_high"], tolerance=c.section_tolerance,
                                    valid_probability=c.valid_probability,
                                    min_remaining=c.section_min_remaining, seed=cfg.fit.seed, jobs=2)
        scores = {f"{t:g}": m.scores for t, m in policy.maps.items()}
        print(f"section maps sampled and fitted on {cfg.simulation.simulator} in "
              f"{time.perf_counter() - t0:.0f} s")
        print_table(["section (s)", "within 2 %", "max error", "valid share"],
                    [[f"{t:g}", f"{m.scores['within_2pct']:.1%}", f"{m.scores['max_rel_error']:.1%}",
                      f"{m.scores['valid_share']:.1%}"] for t, m in policy.maps.items()])
    import within_step  # the policy pickled by its module's name, which the study's workers import

    for v in variants:
        p = dict(payload)
        if v == "maps":
            p["section_policy"] = policy
        elif v == "maps-anystart":
            p["section_policy"] = dataclasses.replace(policy, start_tolerance=1.0)
        elif v == "guard":
            p["section_policy"] = within_step.SectionGuard(bp, st, sections, high)
        elif v == "guard-cone":
            coned = dataclasses.replace(st, friction=cone)
            p["section_policy"] = within_step.SectionGuard(bp, coned, sections, high)
        files[v] = write_model_file(folder / v / "model.joblib", p)
    return files, scores


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="configs/hardware.yaml")
    ap.add_argument("--model", required=True, help="the config's fitted model file, gait.h5 beside it")
    ap.add_argument("--seed", type=int, default=24142)
    ap.add_argument("--pushes", default="8,16", help="push magnitudes (N s), comma-separated")
    ap.add_argument("--sections", default="0.025,0.05,0.075,0.1", help="s after mid-stance")
    ap.add_argument("--cone", type=float, default=1.0, help="guard-cone's friction coefficient")
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument("--walks", type=int, default=20)
    ap.add_argument("--max-steps", type=int, default=500)
    ap.add_argument("--results", default=str(RESULTS))
    a = ap.parse_args()
    variants = [v for v in a.variants.split(",") if v]
    unknown = sorted(set(variants) - set(VARIANTS))
    if unknown:
        ap.error(f"--variants: {', '.join(unknown)}; allowed: {', '.join(VARIANTS)}")
    meta = start("within_step.py")
    sections = tuple(float(t) for t in a.sections.split(","))
    pushes = [float(x) for x in a.pushes.split(",")]
    base = load_config(a.config)
    study = {"robustness.controllers": ["robust"], "robustness.push": pushes, "robustness.sensor": None,
             "robustness.mismatch": None, "robustness.walks": a.walks, "robustness.max_steps": a.max_steps,
             "robustness.seed": a.seed}
    payload = read_model_file(a.model)
    gait = Path(a.model).parent / "gait.h5"
    rows, record = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        files, scores = _model_files(base, payload, sections, a.cone, Path(tmp), variants)
        for v in variants:
            cfg = replace(base, **study, **{"controller.sections": None if v == "off" else list(sections)})
            out = Path(tmp) / v
            shutil.copy(gait, out / "gait.h5")
            t0 = time.perf_counter()
            summary = robustness_stage(cfg, out, model_path=files[v], jobs=2, plots=False)
            cells = {}
            for cell in summary["controllers"]["robust"]["push"]:
                cells[f"{cell['magnitude']:g}"] = {
                    "mfpt": cell["mean_steps_to_failure"], "interval": cell["ci95"], "falls": cell["falls"],
                    "steps": cell["steps_walked"], "failures": cell["failures"]}
            record[v] = {"cells": cells, "seconds": round(time.perf_counter() - t0, 1)}
            rows.append([v] + [_cell(c) for c in cells.values()])
            print(f"{v}: {record[v]}", flush=True)
    print_table(["variant"] + [f"robust, {p:g} N s" for p in pushes], rows)
    update_results(a.results, "within_step", {
        "config": a.config, "seed": a.seed, "sections": list(sections), "cone": a.cone,
        "walks": a.walks, "max_steps": a.max_steps, "map_scores": scores, "variants": record,
        "machine": finish(meta)})


if __name__ == "__main__":
    main()
