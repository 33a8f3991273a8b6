"""Benchmark how sampling grows with the design size (paper 4.2), fast simulator, and the CLI end to end.

    python bench/growth.py                       # n = 100, 1,000, 10,000; CLI on the paper grid
    python bench/growth.py --sizes 100 1000 --repeat 1 --cli-runs 0

In-process (one job), ``sample.design: random``, seed 0, each run in a fresh temporary folder:

- ``sample_stage`` (perf_counter around the call: design, evaluation, checkpoint chunks, HDF5 file;
  and the stage's own ``seconds``, the evaluation loop);
- the raw ``evaluate_points`` on the same design rows;

each timed in wall time and in process CPU time, median of ``--repeat`` runs (rounds over the sizes)
after a warm-up (compiled kernels loaded). Reports the cost per point and the ratio
t(10,000) / t(1,000) (linear growth: about 10, at most 12). On a machine shared with other CPU-bound
jobs the wall-time ratio is biased upwards (the scheduler favours short bursts over a long run), so
the CPU-time ratio is reported alongside. As a check that does not depend on which rows a design
holds (failed steps are cheaper), the largest design is also evaluated in slices of the next size,
back to back with the single call: t(one call) / t(all slices) is 1 for linear growth.

CLI: ``deadbeat sample --jobs 2 --json --out TMP`` on the paper's 891-point grid, with a warm numba
cache: one run to warm, then ``--cli-runs`` timed runs (subprocess, wall time), median. The same
with ``--no-plots`` is reported alongside.

Writes the numbers under the key "growth" of bench/results.json (read-modify-write under a lock).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import RESULTS, ROOT, finish, now, print_table, start, update_results

from deadbeat_cli.config import load_config, replace
from deadbeat_cli.learn.designs import make_design
from deadbeat_cli.learn.sampling import sample_stage
from deadbeat_cli.sim.batch import evaluate_points
from deadbeat_cli.sim.build import build

MAX_RATIO = 12.0
CLI_TARGET_S = 3.0


def time_sample_stage(cfg) -> tuple[float, float, dict]:
    """(wall s, CPU s, summary) of one in-process ``sample_stage`` in a fresh folder."""
    with tempfile.TemporaryDirectory(prefix="bench-growth-") as tmp:
        t0, c0 = time.perf_counter(), time.process_time()
        summary = sample_stage(cfg, tmp, jobs=1, plots=False)
        return time.perf_counter() - t0, time.process_time() - c0, summary


def time_raw(bp, st, x) -> tuple[float, float]:
    """(wall s, CPU s) of ``evaluate_points`` on the rows ``x``."""
    t0, c0 = time.perf_counter(), time.process_time()
    evaluate_points(bp, st, x)
    return time.perf_counter() - t0, time.process_time() - c0


def deadbeat_exe() -> list[str]:
    exe = Path(sys.executable).with_name("deadbeat")
    if exe.exists():
        return [str(exe)]
    found = shutil.which("deadbeat")
    if found:
        return [found]
    return [sys.executable, "-c", "from deadbeat_cli.cli import main; main()"]


def time_cli(args: list[str]) -> tuple[float, dict]:
    """Wall time of one ``deadbeat sample ... --out TMP`` run (fresh folder) and its JSON summary."""
    with tempfile.TemporaryDirectory(prefix="bench-growth-cli-") as tmp:
        t0 = time.perf_counter()
        out = subprocess.run([*deadbeat_exe(), "sample", *args, "--out", tmp], cwd=ROOT, check=True,
                             capture_output=True, text=True, env=dict(os.environ))
        wall = time.perf_counter() - t0
    return wall, json.loads(out.stdout)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "paper.yaml"))
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 1000, 10_000])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=3, help="runs per size (median)")
    ap.add_argument("--cli-runs", type=int, default=3, help="timed CLI runs (0: skip the CLI)")
    ap.add_argument("--results", default=str(RESULTS))
    args = ap.parse_args()

    machine = start("growth.py")
    base = replace(load_config(args.config), **{"simulation.simulator": "fast", "sample.design": "random",
                                                "sample.seed": args.seed})
    bp, st = build(base)
    evaluate_points(bp, st, [[base.nominal.mid_stance_speed, base.nominal.foot_placement,
                              base.nominal.push_off]])  # warm-up: load the compiled kernels
    time_sample_stage(replace(base, **{"sample.n": 10}))  # warm-up: imports of the stage (h5py, ...)

    designs = {n: replace(base, **{"sample.n": n}) for n in args.sizes}
    inputs = {n: make_design(cfg.sample) for n, cfg in designs.items()}
    kinds = ("sample_stage", "sample_loop", "evaluate_points")
    runs = {n: {f"{k}_{c}": [] for k in kinds for c in ("wall", "cpu")} for n in args.sizes}
    summaries: dict[int, dict] = {}
    for _ in range(args.repeat):  # rounds over the sizes, so that a drifting load hits them alike
        for n, cfg in designs.items():
            w, c, summaries[n] = time_sample_stage(cfg)
            r = runs[n]
            r["sample_stage_wall"].append(w)
            r["sample_stage_cpu"].append(c)
            r["sample_loop_wall"].append(summaries[n]["seconds"])
            w, c = time_raw(bp, st, inputs[n])
            r["evaluate_points_wall"].append(w)
            r["evaluate_points_cpu"].append(c)
    sizes: dict[str, dict] = {}
    for n in args.sizes:
        med = {k: statistics.median(v) for k, v in runs[n].items() if v}
        sizes[str(n)] = {"n": n, "valid": summaries[n]["valid"], "backend": summaries[n]["backend"],
                         "seconds": med,
                         "us_per_point": {k: v / n * 1e6 for k, v in med.items()},
                         "runs": {k: v for k, v in runs[n].items() if v}}

    sliced = None
    ns = sorted(args.sizes)
    if len(ns) >= 2 and ns[-1] % ns[-2] == 0:
        big, small = ns[-1], ns[-2]
        x = inputs[big]
        one, parts = [], []
        for _ in range(args.repeat):
            one.append(time_raw(bp, st, x))
            sl = [time_raw(bp, st, x[i:i + small]) for i in range(0, big, small)]
            parts.append((sum(t[0] for t in sl), sum(t[1] for t in sl)))
        sliced = {"n": big, "slice": small}
        for j, c in enumerate(("wall", "cpu")):
            o, p = statistics.median(t[j] for t in one), statistics.median(t[j] for t in parts)
            sliced[c] = {"one_call_seconds": o, "slices_seconds": p, "ratio": o / p}

    rows = []
    for v in sizes.values():
        m, u = v["seconds"], v["us_per_point"]
        rows.append([f"{v['n']:,}", v["valid"], f"{m['sample_stage_wall']:.3f}",
                     f"{m['sample_stage_cpu']:.3f}", f"{u['sample_stage_wall']:.0f}",
                     f"{m['sample_loop_wall']:.3f}",
                     f"{m['evaluate_points_wall']:.3f}", f"{m['evaluate_points_cpu']:.3f}",
                     f"{u['evaluate_points_wall']:.0f}", f"{u['evaluate_points_cpu']:.0f}"])
    print()
    print_table(["n (random, seed 0)", "valid", "stage wall s", "stage CPU s", "us/pt wall", "loop wall s",
                 "eval wall s", "eval CPU s", "us/pt wall", "us/pt CPU"], rows,
                title=f"sampling growth: sample_stage (stage) and evaluate_points (eval), fast simulator, "
                      f"in-process, median of {args.repeat}")
    ratio = met = None
    if "1000" in sizes and "10000" in sizes:
        a, b = sizes["1000"]["seconds"], sizes["10000"]["seconds"]
        ratio = {k: b[k] / a[k] for k in a}
        met = {c: max(v for k, v in ratio.items() if k.endswith(c)) <= MAX_RATIO for c in ("wall", "cpu")}
        print("t(10,000) / t(1,000): "
              + ", ".join(f"{k.replace('_', ' ')} {v:.2f}" for k, v in ratio.items()))
        print(f"  linear: about 10; limit {MAX_RATIO:g}: "
              + ", ".join(f"{c} {'met' if ok else 'NOT met'}" for c, ok in met.items()))
    if sliced:
        k = sliced["n"] // sliced["slice"]
        print(f"evaluate_points on the {sliced['n']:,} rows, one call / {k} slices of {sliced['slice']:,}: "
              f"wall {sliced['wall']['one_call_seconds']:.3f} / {sliced['wall']['slices_seconds']:.3f} s = "
              f"{sliced['wall']['ratio']:.3f}, CPU {sliced['cpu']['one_call_seconds']:.3f} / "
              f"{sliced['cpu']['slices_seconds']:.3f} s = {sliced['cpu']['ratio']:.3f} (linear: 1)")

    cli = None
    if args.cli_runs > 0:
        cmd = ["--jobs", "2", "--json"]
        print(f"\nCLI: deadbeat sample {' '.join(cmd)} --out TMP (paper grid); warming up ...", flush=True)
        warm_wall, _ = time_cli(cmd)
        cli = {"command": "deadbeat sample --jobs 2 --json --out TMP", "warm_up_seconds": warm_wall}
        rows = []
        for label, extra in (("plots (as given)", []), ("--no-plots", ["--no-plots"])):
            runs, loop, summ = [], [], {}
            for _ in range(args.cli_runs):
                wall, summ = time_cli(cmd + extra)
                runs.append(wall)
                loop.append(summ.get("seconds", float("nan")))
            med = statistics.median(runs)
            key = "with_plots" if not extra else "no_plots"
            cli[key] = {"median_seconds": med, "runs": runs, "n": summ.get("n"),
                        "backend": summ.get("backend"), "sample_seconds": loop}
            rows.append([label, summ.get("n"), summ.get("backend"), f"{med:.2f}",
                         " ".join(f"{r:.2f}" for r in runs), " ".join(f"{r:.3f}" for r in loop)])
        print_table(["deadbeat sample --jobs 2 --json", "n", "backend", "median wall s", "runs",
                     "sampling s (json)"], rows,
                    title=f"CLI end to end, warm numba cache (warm-up run {warm_wall:.2f} s)")
        med = cli["with_plots"]["median_seconds"]
        print(f"target CLI < {CLI_TARGET_S:g} s: {med:.2f} s ({'met' if med < CLI_TARGET_S else 'NOT met'})")
        cli["target_seconds"] = CLI_TARGET_S
        cli["target_met"] = med < CLI_TARGET_S

    machine = finish(machine)
    update_results(args.results, "growth", {
        "design": "random", "seed": args.seed, "simulator": "fast", "jobs": 1, "repeat": args.repeat,
        "sizes": sizes, "ratio_10000_over_1000": ratio, "ratio_limit": MAX_RATIO, "sliced_check": sliced,
        "ratio_met": met,
        "cli": cli, "timing": "wall (perf_counter) and process CPU time (process_time), median of runs; "
                              "the CLI: wall time of the subprocess",
        "machine": machine, "date": now(),
    })
    print(f"load average at end: {machine['load_average_end']}; wrote key 'growth' of {args.results}")


if __name__ == "__main__":
    main()
