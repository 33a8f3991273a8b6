"""The HZD gait with its event-based update under the robustness study's disturbances (issue 32).

    python bench/hzd_study.py                      # 20 walks x 500 steps, seed 2026, the four cells
    python bench/hzd_study.py --walks 4 --max-steps 50

`hzd` is not (yet) a ``robustness.controllers`` entry: its plant is the ideal plant held on the
HZD constraints (``sim.hzd.ZeroDynamicsPlant``, Python, about 30 ms a step), not the study's plants.
This walks it with the study's own pieces: the disturbance draws of ``robustness.walks`` (the
same generators and seeds as ``bench/peers.py``; push times uniform in the HZD gait's own step),
the mismatched robots of ``walks.mismatched``, the closed loop ``robustness.walks.walk`` and the
counted MFPT of ``robustness.markov``; ``configs/robust.yaml``'s robustness section (push height,
the mismatch's pushes). Prints the table and writes ``hzd_study`` of bench/results.json.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from common import RESULTS, ROOT, finish, print_table, start, update_results
from joblib import Parallel, delayed

from deadbeat_cli.config import load_config
from deadbeat_cli.control.hzd import EventUpdate, orbit
from deadbeat_cli.learn.hzd_design import HZD_GAIT, load_gait
from deadbeat_cli.robustness.markov import counted_mfpt
from deadbeat_cli.robustness.walks import DISTURBANCES, mismatched, walk, walk_rng
from deadbeat_cli.sim.build import build
from deadbeat_cli.sim.hzd import ZeroDynamicsPlant, event_gains, orbit_speed

CELLS = (("push", 0, 8.0), ("push", 1, 16.0), ("sensor", 0, 0.2), ("mismatch", 0, 0.3))


def cell(d: str, index: int, m: float, walks: int, max_steps: int, seed: int, gait: str) -> dict:
    cfg = load_config(ROOT / "configs" / "robust.yaml")
    rc = cfg.robustness
    bp, _ = build(cfg)
    design = load_gait(gait, bp)
    model_plant = ZeroDynamicsPlant(bp, design)
    s_star, step_time = orbit_speed(model_plant, orbit(bp, design).mid_stance_speed)
    ctrl = EventUpdate.from_slopes(s_star, float(design.alpha[1, -1]), *event_gains(model_plant, s_star))
    ks, kp = ctrl.k_speed, ctrl.k_previous
    steps, failed, errors, reasons, energy, distance, peaks = [], [], [], {}, 0.0, 0.0, []
    for w in range(walks):
        draws = DISTURBANCES[d](rc, m, walk_rng(seed, d, index, w), max_steps, step_time)
        bp_w = bp if np.all(draws.scales == 1.0) else mismatched(bp, draws.scales)
        r = walk(ZeroDynamicsPlant(bp_w, design), ctrl, s_star, s_star, draws)
        steps.append(r.steps)
        failed.append(r.failed)
        errors.extend(r.errors.tolist())
        energy += float(np.nansum(r.energy))
        distance += float(r.step_length.sum())
        peaks.append(r.peak_torque)
        if r.failed:
            reasons[r.failure] = reasons.get(r.failure, 0) + 1
    c = counted_mfpt(np.array(steps), np.array(failed, dtype=bool))
    rms = float(np.sqrt(np.mean(np.square(errors)))) if errors else float("nan")
    good = len(errors)
    return {"disturbance": d, "magnitude": m, "speed": s_star, "gains": [ks, kp], **c,
            "rms_error_pct": 100 * rms / abs(s_star), "failures": reasons,
            "energy_per_step": energy / good if good else None,
            "cost_of_transport": energy / (bp.masses.sum() * bp.params.g * distance) if distance else None,
            "peak_torque": float(np.nanmax(peaks)) if peaks else None}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--walks", type=int, default=20)
    ap.add_argument("--max-steps", type=int, default=500)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--gait", default=str(HZD_GAIT), help="HZD gait file (default: the shipped one)")
    args = ap.parse_args()
    meta = start("hzd_study.py")
    t0 = time.perf_counter()
    out = Parallel(n_jobs=args.jobs)(delayed(cell)(d, i, m, args.walks, args.max_steps, args.seed, args.gait)
                                     for d, i, m in CELLS)
    seconds = time.perf_counter() - t0

    def mfpt(r: dict) -> str:
        lo, hi = r["ci95"]
        if r["falls"] == 0:
            return f"> {lo:.0f}"
        return f"{r['mean_steps_to_failure']:.3g} [{lo:.3g}, {hi:.3g}]"

    from deadbeat_cli.sim.step import FAILURE_NAMES

    rows = [[r["disturbance"], f"{r['magnitude']:g}", mfpt(r), f"{r['rms_error_pct']:.2f}",
             f"{r['energy_per_step']:.0f} / {r['cost_of_transport']:.3f} / {r['peak_torque']:.0f}",
             ", ".join(f"{FAILURE_NAMES[int(k)]} {v}" for k, v in r["failures"].items()) or "-"]
            for r in out]
    print_table(["disturbance", "m", "hzd MFPT", "RMS error %", "J / CoT / N m", "falls"], rows,
                title=f"hzd (ideal plant, event-based update), {args.walks} walks x {args.max_steps} steps, "
                      f"seed {args.seed}, {seconds:.0f} s")
    update_results(RESULTS, "hzd_study", {"machine": finish(meta), "walks": args.walks,
                                          "max_steps": args.max_steps, "seed": args.seed,
                                          "seconds": seconds, "cells": out, "table": rows})


if __name__ == "__main__":
    main()
