"""Accuracy of the fitted map against the number of simulations, per sampling design.

    python bench/designs.py [--seeds 0 1 2] [--budgets 200 400 891] [--test-n 2000]
                            [--adaptive-seeds 5 6 7] [--adaptive-budgets 100 200 400]
                            [--only grid sobol random adaptive]

Every design samples the paper's box (fast simulator, ideal tracking); every fit is the pipeline's
(affine + GP, `fit_stage` with `fit.test_fraction: 0`, i.e. trained on all valid rows) and is
scored on one held-out file of `--test-n` random steps (seed 12345, never used by a design) with
`deadbeat fit --test-data`'s scoring. The grid has one size (891); sobol and random are drawn at
each budget for each seed; the adaptive design (`--design adaptive --budget N`, its default
settings) at each adaptive budget for seeds 5-10, which were not used while its defaults were
chosen (seeds 0-4 were). Each row records the failed fraction of the design and the wall time of
sampling it. `--only` reruns some designs and keeps the other rows of the results file. Prints a
table, writes `bench/designs-results.json` and `bench/designs.png` (within 2 % and RMSE against
simulations).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import warnings
from pathlib import Path

from deadbeat_cli.config import Config, replace
from deadbeat_cli.learn.sampling import sample_stage
from deadbeat_cli.stages import fit_stage

HERE = Path(__file__).resolve().parent
TEST_SEED = 12345
DESIGNS = ("grid", "sobol", "random", "adaptive")
MARKERS = {"grid": "s", "sobol": "o", "random": "^", "adaptive": "*"}


def _sample(cfg: Config, folder: Path) -> tuple[Path, dict]:
    s = sample_stage(cfg, folder, plots=False, force=True)
    return folder / "samples.h5", s


def _fit(cfg: Config, data: Path, test: Path, folder: Path) -> dict:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = fit_stage(replace(cfg, **{"fit.test_fraction": 0.0}), folder, data=data, test_data=test,
                      plots=False)
    return s["test_data"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--budgets", type=int, nargs="+", default=[200, 400, 891])
    ap.add_argument("--test-n", type=int, default=2000)
    ap.add_argument("--adaptive-seeds", type=int, nargs="+", default=[5, 6, 7, 8, 9, 10])
    ap.add_argument("--adaptive-budgets", type=int, nargs="+", default=[100, 200, 400])
    ap.add_argument("--only", nargs="+", choices=DESIGNS, default=list(DESIGNS))
    ap.add_argument("--results", type=Path, default=HERE / "designs-results.json")
    ap.add_argument("--plot", type=Path, default=HERE / "designs.png")
    args = ap.parse_args(argv)
    base = Config()
    kept = []
    if args.results.exists() and set(args.only) != set(DESIGNS):
        kept = [r for r in json.loads(args.results.read_text())["rows"] if r["design"] not in args.only]
    rows = []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        test, _ = _sample(replace(base, **{"sample.design": "random", "sample.n": args.test_n,
                                           "sample.seed": TEST_SEED}), tmp / "test")
        runs = [("grid", 891, 0)] + [(d, n, s) for d in ("sobol", "random") for n in args.budgets
                                     for s in args.seeds]
        runs += [("adaptive", n, s) for n in args.adaptive_budgets for s in args.adaptive_seeds]
        for design, n, seed in (r for r in runs if r[0] in args.only):
            cfg = replace(base, **{"sample.design": design, "sample.n": n, "sample.budget": n,
                                   "sample.seed": seed})
            folder = tmp / f"{design}-{n}-{seed}"
            data, sampled = _sample(cfg, folder)
            score = _fit(cfg, data, test, folder)
            row = {"design": design, "simulations": n, "seed": seed,
                   "failed_fraction": 1 - sampled["valid"] / sampled["n"],
                   "sample_seconds": sampled["seconds"], **score}
            rows.append(row)
            print(f"{design:8} n={n:5d} seed={seed}: failed {100 * row['failed_fraction']:4.1f} %, "
                  f"sampled in {sampled['seconds']:5.1f} s; valid test rows {score['n']}, within 2 % "
                  f"{100 * score['within_2pct']:5.1f} %, RMSE {score['rmse']:.5f}, classifier "
                  f"false-valid {100 * score['valid_classifier']['false_valid_rate']:.1f} %", flush=True)
    rows = kept + rows
    wall = time.perf_counter() - t0
    args.results.write_text(json.dumps({"test_n": args.test_n, "test_seed": TEST_SEED, "rows": rows,
                                        "wall_seconds": wall}, indent=1, default=str))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    for design, marker in MARKERS.items():
        pts = [r for r in rows if r["design"] == design]
        a1.scatter([r["simulations"] for r in pts], [100 * r["within_2pct"] for r in pts], marker=marker,
                   label=design)
        a2.scatter([r["simulations"] for r in pts], [r["rmse"] for r in pts], marker=marker, label=design)
    a1.set(xlabel="simulations", ylabel=f"% of {args.test_n} held-out steps' valid rows within 2 %")
    a2.set(xlabel="simulations", ylabel="RMSE (rad/s)", yscale="log")
    for a in (a1, a2):
        a.grid(alpha=0.3)
        a.legend()
    fig.tight_layout()
    fig.savefig(args.plot, dpi=120)
    print(f"wall {wall:.0f} s; wrote {args.results} and {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
