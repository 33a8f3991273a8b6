"""The swing reference of configs/terrain.yaml: a search for the largest foothold heights, up and
down, from which one step can hold the gait speed.

    python bench/terrain_design.py                    # 256 candidates, seed 1 (about 5 min)
    python bench/terrain_design.py --n 64 --seed 3

From configs/robust.yaml's reference (docs/robust-walking.md), a scrambled Sobol design over
``learn.design.PARAMETERS`` (each within half its range, centred on robust.yaml's value) and the
riser position ``simulation.riser`` in [0.4, 0.7] m. For each candidate on the compiled plant: the
push-off that makes -1.1148 rad/s periodic at foot placement 0.375 (eq. 16), the gait's peak joint
torque (<= 933 N m, 1.2x the paper's), then per foothold height level (2, 4, 5, ... 10 cm, up and
down, stopping at the first that fails) whether some (foot placement, push-off) on a 26 x 26 grid
of [0.2, 0.7] x [0, 1] gives a valid step within 1 % of the gait speed. The score is the smaller of
the up and down limits; the best candidates are then ranked by ``learn.design``'s margins
(speed edges, pushes; ``evaluate_candidate``). Prints the top five and writes the key
"terrain_design" of bench/results.json.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
from common import RESULTS, ROOT, finish, print_table, start, update_results
from scipy.stats import qmc

from deadbeat_cli.config import load_config
from deadbeat_cli.learn.design import (
    PARAMETERS,
    _push_off,
    evaluate_candidate,
    reference_params,
    with_params,
)
from deadbeat_cli.sim.build import build
from deadbeat_cli.sim.plant import make_plant

SPEED, ALPHA, BUDGET = -1.1148, 0.375, 933.0
LEVELS = (0.02, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.10)
GRID = np.array([[a, p] for a in np.linspace(0.2, 0.7, 26) for p in np.linspace(0.0, 1.0, 26)])


def hold_limits(cfg, params: dict[str, float], riser: float) -> dict | None:
    """The largest heights up and down from which one step holds the gait speed within 1 %."""
    try:
        c = with_params(cfg, params)
    except Exception:  # a parameter out of its config range
        return None
    bp, st = build(c)
    st = dataclasses.replace(st, riser=riser)
    plant = make_plant(bp, st)
    p = _push_off(plant, SPEED, ALPHA, (0.0, 1.0))
    if p is None:
        return None
    th, thd = plant.mid_stance(SPEED)
    g = make_plant(bp, st, metrics=True).step(th, thd, ALPHA, p)
    if not g.ok or np.nanmax(g.peak_torque) > BUDGET:
        return None
    lim = {}
    for sign, key in ((1, "up"), (-1, "down")):
        lim[key] = 0.0
        for lv in LEVELS:
            X = np.column_stack([np.full(len(GRID), SPEED), GRID, np.full(len(GRID), sign * lv)])
            v = plant.evaluate(X)
            if not np.any(v.valid & (np.abs(v.next_speed - SPEED) < 0.01 * abs(SPEED))):
                break
            lim[key] = lv
    return {**lim, "push_off": p, "peak_torque": float(np.nanmax(g.peak_torque)),
            "walking_speed": float(g.step_length / g.step_time)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=256)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--top", type=int, default=12, help="candidates ranked by the design's margins")
    args = ap.parse_args()
    meta = start("terrain_design.py")
    base = load_config(ROOT / "configs" / "robust.yaml")
    ref = reference_params(base)
    keys = list(PARAMETERS)
    t0 = time.perf_counter()
    found = []
    for u in qmc.Sobol(len(keys) + 1, seed=args.seed).random(args.n):
        params = {k: float(np.clip(ref[k] + (x - 0.5) * 0.5 * (PARAMETERS[k][1] - PARAMETERS[k][0]),
                                   *PARAMETERS[k])) for k, x in zip(keys, u[:-1], strict=True)}
        riser = 0.4 + 0.3 * float(u[-1])
        s = hold_limits(base, params, riser)
        if s is not None:
            found.append({"params": params, "riser": riser, **s})
    found.sort(key=lambda f: (min(f["up"], f["down"]), f["up"] + f["down"]), reverse=True)
    ranked = []
    for f in found[:args.top]:
        c = evaluate_candidate(base, f["params"], speed=SPEED, budget=BUDGET)
        ranked.append({**f, "design_score": c.score, "feasible": c.feasible, "reason": c.reason,
                       "fast_edge": c.fast_edge, "slow_edge": c.slow_edge,
                       "push_forward": c.push_forward, "push_backward": c.push_backward})
    ranked.sort(key=lambda f: (min(f["up"], f["down"]), f["design_score"]), reverse=True)
    print_table(["up (m)", "down (m)", "riser (m)", "torque (N m)", "design score", "push fwd/back (N s)"],
                [[f["up"], f["down"], f"{f['riser']:.3f}", f"{f['peak_torque']:.0f}",
                  f"{f['design_score']:.3f}", f"{f['push_forward']:.1f} / {f['push_backward']:.1f}"]
                 for f in ranked[:5]])
    update_results(RESULTS, "terrain_design", {"machine": finish(meta), "n": args.n, "seed": args.seed,
                                               "seconds": time.perf_counter() - t0,
                                               "feasible": len(found), "top": ranked[:5]})


if __name__ == "__main__":
    main()
