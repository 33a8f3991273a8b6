"""Benchmark learning from the robot's own steps (``controller.adapt``, learn/online.py).

    python bench/adapt.py [--model artifacts/model.joblib] [--steps 200]

A closed loop on the compiled plant (ideal tracking) whose torso COM is 20 % higher than the model's
(``plant: {torso: {com: 0.6}}``), from -0.9 rad/s toward the periodic gait, with and without
adaptation, measuring in the same run: the time of each decision plus its update (perf_counter
around ``controller(...)`` and ``observe(...)``, median and p99, the window full after 30 steps),
the plain decision's time, and each loop's error over its last 5 steps.

Writes the numbers under the key "adapt" of bench/results.json.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from common import RESULTS, ROOT, finish, now, print_table, start, update_results
from controller import fitted_model

from deadbeat_cli.config import load_config, replace
from deadbeat_cli.robot import resolve
from deadbeat_cli.robustness.walks import periodic_gait
from deadbeat_cli.scenarios.controllers import make_controller
from deadbeat_cli.sim.build import build, build_plant
from deadbeat_cli.sim.fast import CompiledPlant


def loop(controller, plant, start_speed: float, ref: float, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Errors (rad/s) and per-step seconds of decision + update."""
    s, errs, secs = start_speed, [], []
    observe = getattr(controller, "observe", None)
    for _ in range(steps):
        t0 = time.perf_counter()
        d = controller(s, ref, None)
        dt = time.perf_counter() - t0
        x = np.array([s, d.foot_placement, d.push_off])
        nxt = float(plant.steps(x).next_speed[0])
        if observe is not None:
            t1 = time.perf_counter()
            observe(x, nxt)
            dt += time.perf_counter() - t1
        errs.append(nxt - ref)
        secs.append(dt)
        s = nxt
    return np.array(errs), np.array(secs)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default=None)
    ap.add_argument("--steps", type=int, default=200)
    args = ap.parse_args()
    machine = start("adapt")
    cfg = resolve(replace(load_config(ROOT / "configs" / "paper.yaml"), **{"plant.torso.com": 0.6}))
    model, info, classifier = fitted_model(cfg, args.model)
    _, st = build(cfg)
    plant = CompiledPlant.of(build_plant(cfg), st)
    ref = periodic_gait(cfg)[0]
    rows, out = [], {"time": now(), "machine": machine, "model": info, "steps": args.steps,
                     "reference": ref}
    for adapt in (False, True):
        c = make_controller(model, replace(cfg, **{"controller.adapt": adapt}), classifier)
        loop(c, plant, -0.9, ref, 5)  # warm-up (a fresh controller below)
        c = make_controller(model, replace(cfg, **{"controller.adapt": adapt}), classifier)
        errs, secs = loop(c, plant, -0.9, ref, args.steps)
        us = secs[30:] * 1e6 if adapt else secs * 1e6
        last5 = float(np.max(np.abs(errs[-5:])) / abs(ref))
        out["adapt" if adapt else "plain"] = {"median_us": float(np.median(us)),
                                              "p99_us": float(np.percentile(us, 99)),
                                              "last5_max_rel_error": last5}
        rows.append(["adapt (decision + update)" if adapt else "plain decision",
                     f"{np.median(us):.0f}", f"{np.percentile(us, 99):.0f}", f"{100 * last5:.4f} %"])
    out["ratio_median"] = out["adapt"]["median_us"] / out["plain"]["median_us"]
    print_table(["controller", "median us", "p99 us", "last 5 steps, max error"], rows)
    print(f"adapt / plain (median time): {out['ratio_median']:.1f}x")
    out["machine"] = finish(machine)
    update_results(RESULTS, "adapt", out)
    return 0

if __name__ == "__main__":
    raise SystemExit(main())
