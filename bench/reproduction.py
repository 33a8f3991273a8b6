"""The README's reproduction numbers on all three split seeds: the grid's valid count and the fit.

    python bench/reproduction.py                # split seeds 0 1 2
    python bench/reproduction.py --seeds 1 2

The full version of tests/learn/test_reproduction.py, which checks split seed 0 only. The paper's
891-point grid on the compiled simulator (the default config) must give 313 valid steps; affine +
GP is fitted on them for each split seed (75 / 25 split, ``fit_and_score``'s defaults) and each
measure of the README's "Fit" table (README_FIT of that file) must agree within one test point of
78 on the shares and 30 % on the RMSE. Prints the table, pinned value beside measured, and exits 1
if any measure is off (then the README's tables need a new run: ``python scripts/fit_seeds.py``).
Writes the key "reproduction" of bench/results.json.
"""

from __future__ import annotations

import argparse
import sys
import time

from common import RESULTS, finish, now, print_table, start, update_results

from deadbeat_cli.config import Config
from deadbeat_cli.learn.designs import grid_design, sample_box
from deadbeat_cli.sim.build import build
from deadbeat_cli.sim.fast import evaluate_points_fast
from tests.learn.test_reproduction import README_FIT, fit_on_grid, readme_fit_misses


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=sorted(README_FIT), choices=sorted(README_FIT))
    ap.add_argument("--results", default=str(RESULTS))
    args = ap.parse_args()
    machine = start("reproduction.py")
    cfg = Config()
    bp, st = build(cfg)
    x = grid_design(sample_box(cfg.sample), cfg.sample.grid_step)
    mv = evaluate_points_fast(bp, st, x)
    n_valid = int(mv.valid.sum())
    bad = int(len(mv.failure) != 891 or n_valid != 313)
    print(f"grid: {n_valid} valid of {len(mv.failure)} (README: 313 of 891)", flush=True)
    rows, out = [], {}
    for seed in args.seeds:
        t0 = time.perf_counter()
        r = fit_on_grid(x, mv, seed)
        seconds = time.perf_counter() - t0
        misses = readme_fit_misses(r, seed)
        bad += bool(misses)
        a, g = r.affine_scores, r.affine_gp_scores
        a10, a20, g2, rmse = README_FIT[seed]
        rows.append([seed, f"{a['within_10pct']:.3f} ({a10:.3f})", f"{a['within_20pct']:.3f} ({a20:.3f})",
                     f"{g['within_2pct']:.3f} ({g2:.3f})", f"{g['rmse']:.5f} ({rmse:.5f})",
                     f"{seconds:.1f}", ", ".join(misses) or "-"])
        out[str(seed)] = {"affine": a, "affine_gp": g, "readme": README_FIT[seed], "misses": misses,
                          "fit_seconds": seconds}
        print(f"  seed {seed}: {seconds:.1f} s, {'agrees' if not misses else 'OFF: ' + ', '.join(misses)}",
              flush=True)
    print_table(["split seed", "affine 10 % (README)", "affine 20 %", "GP 2 %", "GP RMSE rad/s", "fit s",
                 "off"], rows, title="fit on the grid's valid rows, measured (README)")
    machine = finish(machine)
    update_results(args.results, "reproduction", {"grid_valid": n_valid, "grid_rows": len(mv.failure),
                                                  "seeds": out, "machine": machine, "date": now()})
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
