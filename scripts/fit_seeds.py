"""Fit accuracy over split seeds (the README's reproduction table): python scripts/fit_seeds.py FILE.

Fits affine and affine + GP on the valid rows of a samples file for split seeds 0, 1, 2 and both
GP targets, and prints the paper's measures on each test set.
"""

from __future__ import annotations

import argparse
import json

from deadbeat_cli.io.datasets import read_samples
from deadbeat_cli.learn.fitting import fit_and_score
from deadbeat_cli.learn.gp import Box
from deadbeat_cli.stages.fit import training_box


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("samples", nargs="?", default="artifacts/samples.h5")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--targets", nargs="+", default=["energy", "speed"])
    ap.add_argument("--restarts", type=int, default=10)
    args = ap.parse_args()
    s = read_samples(args.samples)
    X, y = s.inputs[s.valid], s.next_speed[s.valid]
    low, high = training_box(s)
    rows = []
    print(f"{args.samples}: {len(y)} valid rows of {len(s.valid)}")
    print(f"{'target':7} {'seed':>4} | {'affine 10%':>10} {'20%':>6} | {'GP 2%':>6} {'10%':>6} "
          f"{'rmse':>8} {'max err':>8}")
    for target in args.targets:
        for seed in args.seeds:
            r = fit_and_score(X, y, Box(low, high), seed=seed, restarts=args.restarts, target=target)
            a, g = r.affine_scores, r.affine_gp_scores
            print(f"{target:7} {seed:4d} | {a['within_10pct']:10.3f} {a['within_20pct']:6.3f} | "
                  f"{g['within_2pct']:6.3f} {g['within_10pct']:6.3f} {g['rmse']:8.5f} "
                  f"{g['max_abs_error']:8.5f}", flush=True)
            rows.append({"target": target, "seed": seed, "affine": a, "affine_gp": g})
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
