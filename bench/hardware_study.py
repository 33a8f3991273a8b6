"""What the controller needs from the hardware (issue 31): each ``hardware:`` item (and the floor's
friction) varied alone from ideal to poor on MuJoCo, the whole pipeline refitted on each cell's own
steps, then ``robust`` and ``deadbeat`` walked under 8 and 16 N s pushes.

    python bench/hardware_study.py                      # every item, 10 walks x 200 steps
    python bench/hardware_study.py --items latency,loop --walks 20 --max-steps 500
    python bench/hardware_study.py --config configs/hardware.yaml --ideal --as-configured --seed 52915 \
        --levels 'latency=20,50;loop=100,50;torque=400,300' \
        --key hardware_study_pushrate --figure docs/hardware-sensitivity-pushrate.png

Base: configs/robust-mujoco.yaml (the default contact, ideal hardware) with 1 ms pushes and no
recovery, as docs/hardware.md's table was measured (``--as-configured``: the config's own). Per
cell: ``deadbeat run`` (gait, 4,096 MuJoCo steps, fit, scenarios) into OUT/<item>-<level>/, then
``deadbeat robustness`` on the four cells (controller x push), seed ``--seed``. Prints the counted
MFPT table and the scenarios' max error per cell, writes the key ``hardware_study`` (``--key``) of
bench/results.json and the figure docs/hardware-sensitivity.png (``--figure``). A cell that is
finished (its cell.json) is not re-run.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

from common import RESULTS, ROOT, finish, print_table, start, update_results

from deadbeat_cli.config import load_config, replace
from deadbeat_cli.errors import UserError
from deadbeat_cli.pipeline import run_pipeline
from deadbeat_cli.report import _mfpt_cell
from deadbeat_cli.robustness.study import robustness_stage

#: item -> (label, config key, levels (ideal first), level labels)
ITEMS = {
    "latency": ("latency (ms)", "hardware.latency", [0.0, 0.001, 0.002, 0.005, 0.01],
                ["0", "1", "2", "5", "10"]),
    "loop": ("control loop (Hz)", "hardware.control_rate", [None, 1000.0, 500.0, 250.0],
             ["4000", "1000", "500", "250"]),
    "encoder": ("encoder resolution (rad)", "hardware.encoder_resolution", [0.0, 1e-5, 1e-4, 1e-3],
                ["ideal", "1e-5", "1e-4", "1e-3"]),
    "gyro": ("gyro noise (rad/s)", "hardware.gyro_noise", [0.0, 5e-4, 5e-3], ["0", "5e-4", "5e-3"]),
    "torque": ("torque limit (N m)", "hardware.torque_limit", [None, (933.0, 933.0), (780.0, 780.0),
                                                              (600.0, 600.0)], ["none", "933", "780", "600"]),
    "friction": ("floor friction", "mujoco.friction", [10.0, 2.0, 1.0, 0.6], ["10", "2", "1", "0.6"]),
}
CONTROLLERS = ("robust", "deadbeat")


def _levels(spec: str) -> dict:
    """``--levels``: ``ITEM=L1,L2;ITEM=...`` -> {item: (values, labels)}, each level as the item's
    config value (the torque limit on hips and knees alike; ``none``: no limit)."""
    out = {}
    for part in filter(None, (s.strip() for s in spec.split(";"))):
        item, _, text = part.partition("=")
        if item not in ITEMS or not text:
            raise SystemExit(f"--levels: {part!r}: expected ITEM=L1,L2 with ITEM one of {', '.join(ITEMS)}")
        labels = [s.strip() for s in text.split(",")]
        values = [None if s == "none" else (float(s), float(s)) if item == "torque" else
                  (float(s) / 1000.0 if item == "latency" else float(s)) for s in labels]
        out[item] = (values, labels)
    return out


def _cell(base, key: str, value, out: Path, args) -> dict:
    """One cell: the pipeline and the study on the base config with ``key = value``."""
    done = out / "cell.json"
    if done.is_file():
        return json.loads(done.read_text())
    cfg = replace(base, **{key: value})
    t0 = time.perf_counter()
    try:
        run = run_pipeline(cfg, out, jobs=args.jobs, log=lambda _m: None, plots=False)
    except UserError as e:  # not a step of the box walks: the gait cannot be tracked at all
        cell = {"key": key, "value": value, "valid_steps": 0, "scenario_max_error_pct": {},
                "counted_mfpt": {c: [None, None] for c in CONTROLLERS}, "failures": {"error": str(e)},
                "seconds": time.perf_counter() - t0, "fit_seconds": None}
        done.write_text(json.dumps(cell, default=str))
        return cell
    fit_s = time.perf_counter() - t0
    scen = {}
    for name, r in run["stages"].get("scenarios", {}).get("scenarios", {}).items():
        ok = isinstance(r, dict) and not r.get("failed") and r.get("max_rel_error") is not None
        scen[name] = 100.0 * r["max_rel_error"] if ok else None
    cfg = replace(cfg, **{"robustness.push": [8.0, 16.0], "robustness.sensor": None,
                          "robustness.mismatch": None, "robustness.terrain": None,
                          "robustness.walks": args.walks, "robustness.max_steps": args.max_steps,
                          "robustness.seed": args.seed, "robustness.controllers": list(CONTROLLERS)})
    try:
        s = robustness_stage(cfg, out, jobs=args.jobs, plots=False)
        mfpt = {c: [{"text": _mfpt_cell(r), "estimate": r["mean_steps_to_failure"], "falls": r["falls"]}
                    for r in s["controllers"][c]["push"]] for c in CONTROLLERS}
        falls = {c: [r["failures"] for r in s["controllers"][c]["push"]] for c in CONTROLLERS}
    except UserError as e:  # no gait to walk on (the reference speed fails at once)
        mfpt, falls = {c: [None, None] for c in CONTROLLERS}, {"error": str(e)}
    cell = {"key": key, "value": value, "valid_steps": run["stages"].get("sample", {}).get("valid"),
            "scenario_max_error_pct": scen, "counted_mfpt": mfpt, "failures": falls,
            "seconds": time.perf_counter() - t0, "fit_seconds": fit_s}
    done.write_text(json.dumps(cell, default=str))
    return cell


def _mfpt_text(m) -> str:
    return "-" if m is None else m["text"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--config", type=Path, default=ROOT / "configs" / "robust-mujoco.yaml")
    ap.add_argument("--out", type=Path, default=None,
                    help="the cells' folder (default artifacts/hardware-study-<config stem>[-ideal]: "
                         "finished cells are read back, so another base needs another folder)")
    ap.add_argument("--items", default=",".join(ITEMS))
    ap.add_argument("--walks", type=int, default=10)
    ap.add_argument("--max-steps", type=int, default=200)
    ap.add_argument("--seed", type=int, default=3132)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--as-configured", action="store_true",
                    help="walk the config's own pushes and recovery (default: 1 ms pushes and no "
                         "recovery, the basis docs/hardware.md's table was measured on)")
    ap.add_argument("--ideal", action="store_true",
                    help="the config's hardware: ideal and mujoco.friction 10, each item varied from there "
                         "(hardware.yaml's swing: docs/hardware.md)")
    ap.add_argument("--levels", default="",
                    help="levels past the issue's, e.g. 'latency=20,50;loop=100,50' (latency in ms, "
                         "loop in Hz, torque in N m), walked after the issue's levels of these items")
    ap.add_argument("--key", default="hardware_study", help="the key of bench/results.json")
    ap.add_argument("--figure", type=Path, default=ROOT / "docs" / "hardware-sensitivity.png")
    args = ap.parse_args()
    if args.out is None:
        args.out = ROOT / "artifacts" / f"hardware-study-{args.config.stem}{'-ideal' if args.ideal else ''}"
    meta = start("hardware_study.py")
    base = load_config(args.config)
    if args.ideal:
        base = replace(base, hardware={}, **{"mujoco.friction": 10.0})
    if not args.as_configured:  # robust-mujoco.yaml has since moved to 10 ms pushes and the recovery
        base = replace(base, **{"mujoco.push_pulse": 0.001, "controller.rescue.sections": None})
    rows, cells, t0 = [], {}, time.perf_counter()
    extra = _levels(args.levels)
    walked = {}  # item -> level labels, the issue's then --levels' (finished cells are read back)
    for item in args.items.split(","):
        label, key, levels, names = ITEMS[item]
        more_values, more_names = extra.get(item, ([], []))
        levels, names = [*levels, *more_values], [*names, *more_names]
        walked[item] = names
        for value, name in zip(levels, names, strict=True):
            c = _cell(base, key, value, args.out / f"{item}-{name}", args)
            cells[f"{item}={name}"] = c
            m = c["counted_mfpt"]
            errs = c["scenario_max_error_pct"].values()
            rows.append([label, name, c["valid_steps"],
                         *(_mfpt_text(m[ctl][i]) for ctl in CONTROLLERS for i in range(2)),
                         " / ".join("-" if v is None else f"{v:.2f}" for v in errs)])
            print(f"  {item}={name}: {c['seconds']:.0f} s", flush=True)
    print_table(["item", "level", "valid of 4096", "robust 8", "robust 16", "deadbeat 8", "deadbeat 16",
                 "scenarios max error %"], rows,
                title=f"counted MFPT (steps per fall) on MuJoCo, {args.walks} walks x {args.max_steps} "
                      f"steps, seed {args.seed}, {time.perf_counter() - t0:.0f} s")
    update_results(RESULTS, args.key, {"machine": finish(meta), "config": str(args.config),
                                       "ideal": args.ideal, "as_configured": args.as_configured,
                                       "walks": args.walks, "max_steps": args.max_steps, "seed": args.seed,
                                       "cells": cells, "table": rows})
    _figure(cells, args, walked)


def _figure(cells: dict, args, walked: dict) -> None:
    """Per item: steps per fall (top; a walk without a fall at the steps walked, a lower bound) and
    the scenarios' largest max error (bottom); a level where no gait exists is marked x."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    items = [i for i in ITEMS if i in walked]
    fig, axes = plt.subplots(2, len(items), figsize=(3.0 * len(items), 5.0), sharey="row", squeeze=False,
                             gridspec_kw={"height_ratios": [3, 2]})
    cap = args.walks * args.max_steps
    for col, item in enumerate(items):
        top, bottom = axes[0][col], axes[1][col]
        label, names = ITEMS[item][0], walked[item]
        x = range(len(names))
        for ctl, style in zip(CONTROLLERS, ("o-", "s--"), strict=True):
            for i, push in enumerate((8, 16)):
                ys = []
                for n in names:
                    m = cells.get(f"{item}={n}", {}).get("counted_mfpt", {}).get(ctl, [None, None])[i]
                    ys.append(math.nan if m is None else cap if m["falls"] == 0 else m["estimate"])
                top.plot(x, ys, style, label=f"{ctl}, {push} N s", alpha=0.8,
                         markersize=7 if i == 0 and ctl == CONTROLLERS[0] else 5)
        errs = [max((v for v in cells.get(f"{item}={n}", {}).get("scenario_max_error_pct", {}).values()
                     if v is not None), default=math.nan) for n in names]
        bottom.plot(x, errs, "k^-")
        bottom.axhline(0.5, color="0.6", lw=0.8, ls=":")
        gone = [k for k, n in enumerate(names) if all(
            m is None for ms in cells.get(f"{item}={n}", {}).get("counted_mfpt", {}).values() for m in ms)]
        for ax in (top, bottom):
            ax.set_yscale("log")
            ax.plot(gone, [ax.get_ylim()[0] * 1.3] * len(gone), "rx", markersize=9, mew=2,
                    label="no gait" if ax is top else None)
        bottom.set_xticks(x, names, fontsize=8)
        top.set_xticks(x, [])
        bottom.set_xlabel(label, fontsize=9)
    axes[0][0].set_ylabel(f"steps per fall ({cap:,} walked)")
    axes[1][0].set_ylabel("scenarios' max error (%)")
    axes[0][-1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(args.figure, dpi=110)
    print(f"wrote {args.figure}")


if __name__ == "__main__":
    main()
