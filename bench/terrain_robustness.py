"""Rough-terrain robustness of configs/terrain.yaml, long enough to count thousands of steps per fall.

    python bench/terrain_robustness.py --out artifacts/terrain          # after deadbeat run there
    python bench/terrain_robustness.py --out artifacts/terrain --walks 20 --max-steps 1000

``deadbeat robustness`` (``robustness_stage``) on configs/terrain.yaml with only the ``terrain`` and
``terrain_blind`` rows (push, sensor and mismatch set to null) and the given walks and cap: each
foothold N(0, m) m above the last, the controllers told the next foothold (terrain) or deciding as
if the ground were flat (terrain_blind), on the same ground. Prints the mean steps to failure and
RMS error tables and writes the key "terrain_robustness" of bench/results.json; the study's own
files go to OUT/robustness-terrain/.
"""

from __future__ import annotations

import argparse
import shutil
import time
from pathlib import Path

from common import RESULTS, ROOT, finish, print_table, start, update_results

from deadbeat_cli.config import load_config, replace
from deadbeat_cli.report import robustness_rows
from deadbeat_cli.robustness.study import robustness_stage


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "artifacts" / "terrain")
    ap.add_argument("--walks", type=int, default=20)
    ap.add_argument("--max-steps", type=int, default=1000)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--controllers", default="deadbeat,partial,linear,nominal,robust")
    args = ap.parse_args()
    meta = start("terrain_robustness.py")
    cfg = replace(load_config(ROOT / "configs" / "terrain.yaml"), **{
        "robustness.push": None, "robustness.sensor": None, "robustness.mismatch": None,
        "robustness.walks": args.walks, "robustness.max_steps": args.max_steps,
        "robustness.controllers": args.controllers.split(",")})
    work = args.out / "robustness-terrain"
    t0 = time.perf_counter()
    # the stage writes OUT/robustness/: run it in a folder of its own beside the model file
    work.mkdir(parents=True, exist_ok=True)
    s = robustness_stage(cfg, work, model_path=args.out / "model.joblib",
                         gait_path=args.out / "gait.h5", jobs=args.jobs, plots=True)
    seconds = time.perf_counter() - t0
    ctrls = list(s["controllers"])
    print_table(["disturbance", "m", *ctrls], robustness_rows(s),
                title=f"mean steps to failure, {args.walks} walks x {args.max_steps} steps")
    rms = [[d, f"{m:g}", *(f"{s['controllers'][c][d][i]['rms_error_pct']:.2f}" for c in ctrls)]
           for d, mags in s["magnitudes"].items() for i, m in enumerate(mags)]
    print_table(["disturbance", "m", *ctrls], rms, title="RMS next-speed error (% of the gait speed)")
    update_results(RESULTS, "terrain_robustness", {
        "machine": finish(meta), "walks": args.walks, "max_steps": args.max_steps, "seconds": seconds,
        "mean_steps_to_failure": robustness_rows(s), "rms_error_pct": rms})
    shutil.copy(work / "robustness" / "report.md", work / "report.md")


if __name__ == "__main__":
    main()
