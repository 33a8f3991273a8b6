"""Robot family: does `deadbeat run` with a config that sets only `model:` walk other bipeds?

    python bench/family.py [--robots 20] [--seed 0] [--jobs 2] [--out bench/family-runs]

Robot i of the family (``deadbeat_cli.robot.family_robot``) scales each segment of the paper's robot:
mass x U[0.2, 2], length x U[0.6, 1.4], COM at U[0.2, 0.8] of its link, inertia x U[0.1, 2]. For
each robot the whole pipeline runs (gait, grid samples, fit, the three scenarios) on a config that
is only its ``model:`` section: every other robot-dependent number is ``auto`` (robot.py). A robot
walks when all three scenarios have no failed step and a max error under 1 %; one with no periodic
gait, too few valid samples, or no room for the stepping stones is reported with the reason and
counts against the table. Writes ``bench/family-results.json`` and prints the table.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from joblib import Parallel, delayed

from deadbeat_cli.config import config_from_dict
from deadbeat_cli.errors import UserError
from deadbeat_cli.pipeline import run_pipeline
from deadbeat_cli.robot import family_robot

HERE = Path(__file__).resolve().parent
MAX_ERROR = 0.01


def run_robot(seed: int, index: int, out: Path) -> dict:
    """The pipeline on robot ``index``; a dict of what happened (never raises for a robot's fault)."""
    model = family_robot(seed, index)
    row: dict = {"index": index, "model": model}
    t0 = time.perf_counter()
    try:
        cfg = config_from_dict({"model": model})
        summary = run_pipeline(cfg, out / f"robot-{index:02d}", jobs=1, force=True,
                               log=lambda m: None, plots=False)
    except UserError as exc:  # no gait, too few valid samples, no room for stones, ...
        row.update(outcome="not walkable", reason=str(exc), seconds=time.perf_counter() - t0)
        return row
    stages = summary["stages"]
    if "error" in stages.get("gait", {}):
        row.update(outcome="no gait", reason=stages["gait"]["error"])
    scen = stages["scenarios"]["scenarios"]
    impossible = [s["error"] for s in scen.values() if "error" in s]
    if impossible:  # e.g. no room for the stepping stones: reported, counts against the table
        row.update(outcome="not walkable", reason=impossible[0], seconds=time.perf_counter() - t0)
        return row
    row["gait"] = {k: stages["gait"].get(k) for k in ("mid_stance_speed", "push_off", "eigenvalues")}
    row["valid_samples"] = stages["sample"]["valid"]
    row["fit_within_2pct"] = stages["fit"]["affine_gp"]["within_2pct"]
    row["classifier"] = {k: stages["fit"]["valid_classifier"].get(k)
                         for k in ("accuracy", "false_valid_rate")}
    row["scenarios"] = {n: {k: s[k] for k in ("max_rel_error", "mean_iterations", "max_iterations",
                                              "saturated_steps", "fell_back_steps", "iteration_cap_steps",
                                              "failed", "failure")} for n, s in scen.items()}
    ok = all(not s["failed"] and s["max_rel_error"] < MAX_ERROR and s["iteration_cap_steps"] == 0
             for s in scen.values())
    row.setdefault("outcome", "walked" if ok else "did not walk")
    row["worst_error"] = max(s["max_rel_error"] for s in scen.values())
    row["mean_iterations"] = max(s["mean_iterations"] for s in scen.values())
    row["max_iterations"] = max(s["max_iterations"] for s in scen.values())
    row["seconds"] = time.perf_counter() - t0
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, default=None, help="keep each robot's artifacts here")
    ap.add_argument("--results", type=Path, default=HERE / "family-results.json")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp)
        rows = Parallel(n_jobs=args.jobs)(delayed(run_robot)(args.seed, i, out) for i in range(args.robots))
    wall = time.perf_counter() - t0
    walked = [r for r in rows if r["outcome"] == "walked"]
    print(f"{'robot':>5} {'outcome':<14} {'gait s':>8} {'valid':>5} {'fit 2%':>6} {'worst err':>9} "
          f"{'iter mean/max':>13}  reason")
    for r in rows:
        g = r.get("gait", {})
        err = f"{100 * r['worst_error']:.3f} %" if "worst_error" in r else ""
        it = f"{r['mean_iterations']:.1f} / {r['max_iterations']}" if "mean_iterations" in r else ""
        print(f"{r['index']:>5} {r['outcome']:<14} {g.get('mid_stance_speed') or float('nan'):>8.4f} "
              f"{r.get('valid_samples', ''):>5} {100 * r.get('fit_within_2pct', float('nan')):>5.1f}% "
              f"{err:>9} {it:>13}  {r.get('reason', '')[:120]}")
    worst = max((r["worst_error"] for r in walked), default=float("nan"))
    print(f"\n{len(rows)} robots (seed {args.seed}): {len(walked)} walked every scenario within "
          f"{100 * MAX_ERROR:g} %; worst error among them {100 * worst:.3f} %; wall {wall:.0f} s "
          f"on {args.jobs} jobs")
    args.results.write_text(json.dumps({"seed": args.seed, "robots": rows, "wall_seconds": wall,
                                        "walked": len(walked)}, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
