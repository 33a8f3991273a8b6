"""How often does `--design adaptive --budget 200` reach issue 13's goal? Many seeds, two test files.

    python bench/adaptive_seeds.py [--seeds 0 1 ... 28] [--budget 200] [--jobs 2]
                                   [--tests 2000:12345 20000:777] [--valid-region margins|svm]
                                   [--known-valid 2000:4242]

The goal (issue 13): at least 99 % of a held-out file's valid steps within 2 % and RMSE under
0.0015 rad/s, with under 35 % of the design's steps failed. One adaptive run per seed (default
settings, fast simulator, ideal tracking), fitted like the pipeline (`fit_stage`,
`fit.test_fraction: 0`) and scored with `deadbeat fit --test-data`'s scoring on every test file
(`N:SEED`: N random steps drawn with that seed; 2000:12345 is `bench/designs.py`'s file, a
20,000-step file shows how much of a seed's score is the 2,000-step file's luck). The paper's
891-step grid is scored on the same files as the reference. Seeds run in `--jobs` processes, each
with one BLAS thread. Prints one row per seed and the pass counts; writes
`bench/adaptive-seeds-results.json` and `bench/adaptive-seeds.png` (RMSE per seed, both files).
`--valid-region svm` runs the design with the pass/fail classifier instead of the failure margins
(`sample.valid_region`; `bench/adaptive-seeds-svm*-results.json`).

`--known-valid N:SEED` is a diagnostic, not a design: the design's valid-region classifier is fitted
once on the outcomes of N random steps (seed SEED) and kept, instead of being refitted on the
design's own rows each batch. It measures how much of the goal's shortfall is the classifier's:
what the same criterion and GP reach when the valid region is known. Those N steps are not counted
in the budget.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
GOAL_WITHIN = 0.99
GOAL_RMSE = 0.0015
GOAL_FAILED = 0.35


def _know_valid_region(path: str) -> None:
    """Make the adaptive design use one classifier fitted on ``path``'s outcomes (``--known-valid``)."""
    import deadbeat_cli.learn.adaptive as adaptive
    from deadbeat_cli.config import Config
    from deadbeat_cli.io.datasets import read_samples
    from deadbeat_cli.learn.viability import ValidRegionClassifier

    known = read_samples(path)
    box = adaptive._as_box(adaptive.sample_box(Config().sample))
    fixed = ValidRegionClassifier(box).fit(known.inputs, known.valid)
    adaptive.VALID_REGION = {name: lambda *_: fixed for name in adaptive.VALID_REGION}


def _run(design: str, n: int, seed: int, tests: dict[str, str], tmp: str,
         known_valid: str | None = None, valid_region: str = "margins") -> dict:
    """Sample one design, fit it on every valid row, score it on every test file."""
    if str(HERE) not in sys.path:  # a joblib worker
        sys.path.insert(0, str(HERE))
    from designs import _fit, _sample
    from threadpoolctl import threadpool_limits

    from deadbeat_cli.config import Config, replace

    if known_valid is not None and design == "adaptive":
        _know_valid_region(known_valid)

    cfg = replace(Config(), **{"sample.design": design, "sample.n": n, "sample.budget": n,
                               "sample.seed": seed, "sample.valid_region": valid_region})
    folder = Path(tmp) / f"{design}-{n}-{seed}"
    with threadpool_limits(limits=1, user_api="blas"):
        data, sampled = _sample(cfg, folder)
        scores = {name: _fit(cfg, data, Path(path), folder) for name, path in tests.items()}
    return {"design": design, "simulations": n, "seed": seed,
            "failed_fraction": 1 - sampled["valid"] / sampled["n"],
            "sample_seconds": sampled["seconds"],
            "tests": {k: {m: v[m] for m in ("n", "within_2pct", "rmse", "max_abs_error")}
                      for k, v in scores.items()}}


def _passes(row: dict, test: str) -> bool:
    s = row["tests"][test]
    return (s["within_2pct"] >= GOAL_WITHIN and s["rmse"] < GOAL_RMSE
            and row["failed_fraction"] < GOAL_FAILED)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=list(range(29)))
    ap.add_argument("--budget", type=int, default=200)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--tests", nargs="+", default=["2000:12345", "20000:777"])
    ap.add_argument("--valid-region", choices=("margins", "svm"), default="margins",
                    help="sample.valid_region of the adaptive runs")
    ap.add_argument("--known-valid", metavar="N:SEED", default=None,
                    help="diagnostic: the design's classifier fitted once on N random steps")
    ap.add_argument("--results", type=Path, default=HERE / "adaptive-seeds-results.json")
    ap.add_argument("--plot", type=Path, default=HERE / "adaptive-seeds.png")
    args = ap.parse_args(argv)
    import numpy as np
    from designs import _sample
    from joblib import Parallel, delayed

    from deadbeat_cli.config import Config, replace

    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        def random_file(spec: str) -> str:
            n, seed = (int(x) for x in spec.split(":"))
            path, _ = _sample(replace(Config(), **{"sample.design": "random", "sample.n": n,
                                                   "sample.seed": seed}), Path(tmp) / f"random-{spec}")
            return str(path)

        tests = {spec: random_file(spec) for spec in args.tests}
        known = None if args.known_valid is None else random_file(args.known_valid)
        runs = [("grid", 891, 0)] + [("adaptive", args.budget, s) for s in args.seeds]
        rows = Parallel(n_jobs=args.jobs)(delayed(_run)(d, n, s, tests, tmp, known,
                                                        args.valid_region) for d, n, s in runs)
    wall = time.perf_counter() - t0
    grid, rows = rows[0], rows[1:]
    print("seed  failed  " + "  ".join(f"{t:>12} w2 / RMSE" for t in tests))
    for r in [grid] + rows:
        label = "grid" if r["design"] == "grid" else f"{r['seed']:4d}"
        cells = "  ".join(f"{100 * r['tests'][t]['within_2pct']:6.2f} % / {r['tests'][t]['rmse']:.5f}"
                          f"{' ' if _passes(r, t) else '*'}" for t in tests)
        print(f"{label:>4}  {100 * r['failed_fraction']:5.1f} %  {cells}")
    summary = {}
    for t in tests:
        rmse = np.array([r["tests"][t]["rmse"] for r in rows])
        summary[t] = {"passed": int(sum(_passes(r, t) for r in rows)), "seeds": len(rows),
                      "rmse_median": float(np.median(rmse)), "rmse_max": float(rmse.max()),
                      "within_2pct_min": float(min(r["tests"][t]["within_2pct"] for r in rows)),
                      "grid_rmse": grid["tests"][t]["rmse"]}
        print(f"{t}: {summary[t]['passed']}/{len(rows)} seeds meet the goal; RMSE median "
              f"{summary[t]['rmse_median']:.5f}, max {summary[t]['rmse_max']:.5f} (grid "
              f"{summary[t]['grid_rmse']:.5f}); within 2 % at least "
              f"{100 * summary[t]['within_2pct_min']:.2f} %")
    failed = [r["failed_fraction"] for r in rows]
    print(f"failed steps {100 * min(failed):.1f}-{100 * max(failed):.1f} %; wall {wall:.0f} s")
    args.results.write_text(json.dumps({"budget": args.budget, "tests": list(tests),
                                        "valid_region": args.valid_region,
                                        "known_valid": args.known_valid, "grid": grid,
                                        "rows": rows, "summary": summary, "wall_seconds": wall},
                                       indent=1))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 3.6))
    seeds = [r["seed"] for r in rows]
    for k, t in enumerate(tests):
        ax.plot(seeds, [r["tests"][t]["rmse"] for r in rows], "o*"[k % 2],
                label=f"adaptive {args.budget} ({args.valid_region}"
                      f"{'' if known is None else ', valid region known'}), test {t}")
        ax.axhline(grid["tests"][t]["rmse"], ls=":", color=f"C{k}", label=f"grid (891), test {t}")
    ax.axhline(GOAL_RMSE, color="k", lw=1, label="goal")
    ax.set(xlabel="seed", ylabel="RMSE (rad/s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(args.plot, dpi=120)
    print(f"wrote {args.results} and {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
