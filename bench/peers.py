"""The field's controllers beside the paper's (issue 32): robust, deadbeat, hlip and capture-point in
one robustness study, on the plant a config names.

    python bench/peers.py --config configs/robust.yaml --out artifacts/robust            # ideal plant
    python bench/peers.py --config configs/robust-mujoco.yaml --out artifacts/robust-mj  # MuJoCo

Needs ``deadbeat run`` on the same config in OUT first (its model file and gait). ``deadbeat
robustness`` (``robustness_stage``) on the config with the issue's four cells (push 8 and 16 N s,
sensor 0.2 rad/s, mismatch 0.3), ``--walks`` x ``--max-steps`` (20 x 500) and ``--seed``; the
study's files go to OUT/peers/. Prints the mean steps to failure and the RMS error tables and
writes the key ``peers_<simulator>_<tracking>`` of bench/results.json.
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
    ap.add_argument("--config", type=Path, default=ROOT / "configs" / "robust.yaml")
    ap.add_argument("--out", type=Path, default=ROOT / "artifacts" / "robust")
    ap.add_argument("--walks", type=int, default=20)
    ap.add_argument("--max-steps", type=int, default=500)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--controllers", default="robust,deadbeat,hlip,capture-point")
    ap.add_argument("--label", default="", help="appended to the results key and the study folder "
                    "(a second study on the same plant)")
    args = ap.parse_args()
    meta = start("peers.py")
    cfg = replace(load_config(args.config), **{
        "robustness.push": [8.0, 16.0], "robustness.sensor": [0.2], "robustness.mismatch": [0.3],
        "robustness.terrain": None, "robustness.walks": args.walks, "robustness.max_steps": args.max_steps,
        "robustness.seed": args.seed, "robustness.controllers": args.controllers.split(",")})
    work = args.out / ("peers" + (f"-{args.label}" if args.label else ""))
    work.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    s = robustness_stage(cfg, work, model_path=args.out / "model.joblib",
                         gait_path=args.out / "gait.h5", jobs=args.jobs, plots=True)
    seconds = time.perf_counter() - t0
    ctrls = list(s["controllers"])
    plant = s["plant"]["name"]
    print_table(["disturbance", "m", *ctrls], robustness_rows(s),
                title=f"mean steps to failure on the {plant} plant, {args.walks} walks x "
                      f"{args.max_steps} steps, seed {args.seed}, {seconds:.0f} s")
    rms = [[d, f"{m:g}", *(f"{s['controllers'][c][d][i]['rms_error_pct']:.2f}" for c in ctrls)]
           for d, mags in s["magnitudes"].items() for i, m in enumerate(mags)]
    print_table(["disturbance", "m", *ctrls], rms, title="RMS next-speed error (% of the gait speed)")

    def cell(r: dict) -> str:
        if r["energy_per_step"] is None:
            return "-"
        peak = "-" if r.get("peak_torque") is None else f"{r['peak_torque']:.0f}"
        return f"{r['energy_per_step']:.0f} / {r['cost_of_transport']:.3f} / {peak}"

    effort = [[d, f"{m:g}", *(cell(s["controllers"][c][d][i]) for c in ctrls)]
              for d, mags in s["magnitudes"].items() for i, m in enumerate(mags)]
    print_table(["disturbance", "m", *ctrls], effort,
                title="energy per step (J) / cost of transport / peak joint torque (N m)")
    key = f"peers_{cfg.simulation.simulator}_{cfg.control.tracking}"
    key += f"_{args.label}" if args.label else ""
    update_results(RESULTS, key, {
        "machine": finish(meta), "config": str(args.config), "plant": s["plant"], "walks": args.walks,
        "max_steps": args.max_steps, "seed": args.seed, "seconds": seconds, "controllers": ctrls,
        "mean_steps_to_failure": robustness_rows(s), "rms_error_pct": rms,
        "energy_cot_peak_torque": effort})
    shutil.copy(work / "robustness" / "report.md", work / "report.md")


if __name__ == "__main__":
    main()
