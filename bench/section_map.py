"""The section map (learn/sections.py) and the section policy by sample size: held-out fit, the push it saves.

    python bench/section_map.py                          # samples 500 800 1500 3000, seed 2
    python bench/section_map.py --samples 800 1500 --seeds 2 3 4 5 --section 0.075

The study behind tests/scenarios/test_section_policy.py, whose fixture fits one policy from 1500
re-planned steps at the section 0.075 s (seed 2): 2.8 s on an idle 2-core machine, but its GP fit
slows down tenfold on a loaded one. Fewer steps are not a safe trim: with 800 (~110 GP points) seed
2 passes the tests' checks, but seeds 3 and 5 miss both the 95 % within 2 % and the saved push;
with 1500 every seed of 2..5 fits within 2 % and seeds 2, 3 and 4 also save the push (measured
2026-12-16). For each sample size and seed, on the paper's
compiled plant over the 1-D map's box (speed -1.5..-0.7, foot placement 0.2..0.6, push-off 0..1):
the fit's wall time and held-out scores (share of next speeds within 1 and 2 %, the largest error,
the classifier's cross-validated accuracy), and the tests' three checks on the gait at -1.1148 rad/s:
undisturbed the policy keeps the plan (asks nothing, the same next speed); after the forward push
16 N s at 0.05 s that makes the plan's swing too short it re-plans a larger foot placement that
lands the step within 2 % of the reference speed; a decision's median time. Writes the key
"section_map" of bench/results.json.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from common import RESULTS, finish, now, print_table, start, update_results

from deadbeat_cli.config import Config
from deadbeat_cli.scenarios.sections import fit_section_policy
from deadbeat_cli.sim.build import build
from deadbeat_cli.sim.fast import CompiledPlant
from deadbeat_cli.sim.sections import SectionState
from deadbeat_cli.sim.step import Failure

GAIT = -1.1148
LOW, HIGH = np.array([-1.5, 0.2, 0.0]), np.array([-0.7, 0.6, 1.0])
PUSH = np.array([16.0, 0.5, 0.05])


def checks(plant, policy, section: float) -> dict:
    """The tests' checks of a fitted policy (tests/scenarios/test_section_policy.py)."""
    th, thd = plant.mid_stance(GAIT)
    asked: list = []

    def pol(s):
        out = policy(s, GAIT)
        asked.append(out)
        return out

    plain = plant.step(th, thd, 0.375, 0.18)
    r = plant.step(th, thd, 0.375, 0.18, sections=policy.sections, policy=pol)
    keeps = asked == [None] and r.next_speed == plain.next_speed
    pushed_plain = plant.step(th, thd, 0.375, 0.18, push=PUSH)
    asked.clear()
    r = plant.step(th, thd, 0.375, 0.18, push=PUSH, sections=policy.sections, policy=pol)
    chosen = asked[0] if asked else None
    saved = bool(chosen is not None and chosen[0] > 0.375 and r.ok
                 and abs(r.next_speed - GAIT) < 0.02 * abs(GAIT))
    sec = plant.section_states(np.array([[GAIT, 0.375]]), section, PUSH[None, :])[0]
    s = SectionState(0, section, sec[:5], sec[5:10], 0.375, 0.18, False, th, thd)
    policy(s, GAIT)
    ts = []
    for _ in range(200):
        t0 = time.perf_counter()
        policy(s, GAIT)
        ts.append(time.perf_counter() - t0)
    return {"keeps_plan": bool(keeps), "push_fells_plain": pushed_plain.failure == Failure.SWING_TOO_SHORT,
            "push_saved": saved, "re_planned": None if chosen is None else [float(v) for v in chosen],
            "next_speed_pushed": float(r.next_speed), "decision_median_us": float(np.median(ts) * 1e6)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, nargs="+", default=[500, 800, 1500, 3000])
    ap.add_argument("--seeds", type=int, nargs="+", default=[2])
    ap.add_argument("--section", type=float, default=0.075, help="section time (s)")
    ap.add_argument("--results", default=str(RESULTS))
    args = ap.parse_args()
    machine = start("section_map.py")
    plant = CompiledPlant.of(*build(Config()))
    fit_section_policy(plant, (args.section,), LOW, HIGH, samples=50, seed=0)  # load the kernels
    runs, rows = [], []
    for n in args.samples:
        for seed in args.seeds:
            t0 = time.perf_counter()
            policy = fit_section_policy(plant, (args.section,), LOW, HIGH, samples=n, seed=seed)
            seconds = time.perf_counter() - t0
            sc = policy.maps[args.section].scores
            c = checks(plant, policy, args.section)
            runs.append({"samples": n, "seed": seed, "fit_seconds": seconds, "scores": sc, **c})
            rows.append([n, seed, f"{seconds:.1f}", sc["n_train"], sc["gp_points"],
                         f"{sc['valid_share']:.2f}",
                         f"{sc['within_1pct']:.3f}", f"{sc['within_2pct']:.3f}", f"{sc['max_rel_error']:.3f}",
                         f"{sc['classifier_cv_accuracy']:.3f}", "yes" if c["keeps_plan"] else "NO",
                         "yes" if c["push_saved"] else "NO", f"{c['decision_median_us']:.0f}"])
            print(f"  samples {n}, seed {seed}: {seconds:.1f} s, within 2 % {sc['within_2pct']:.3f}, "
                  f"push saved {c['push_saved']}", flush=True)
    print_table(["samples", "seed", "fit s", "train", "GP pts", "valid", "within 1%", "within 2%", "max err",
                 "clf acc", "keeps plan", "push saved", "decision us"], rows,
                title=f"section map at {args.section} s (tests: 1500 samples, seed 2; within 2 % >= 0.95)")
    machine = finish(machine)
    update_results(args.results, "section_map", {"section": args.section, "runs": runs, "machine": machine,
                                                 "date": now()})


if __name__ == "__main__":
    main()
