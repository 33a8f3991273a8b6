"""Benchmark one step (eqs. 9-10): steps per second of the reference and the fast simulator.

    python bench/step.py                    # 50 random valid inputs, paper config, both trackings
    python bench/step.py --n 20 --tracking ideal --no-cold

A second table times one step from a full mid-stance state (all ten states off the 1-D map's
section, as a closed loop meets them), reference ``simulate_step`` against the compiled plant's
``step`` with the peak torques and work on (what the scenarios use), with and without dense output,
on both tracking models; key "full_state" of the same results entry.

Both simulators run on the same random valid inputs (mid-stance speed, foot placement, push-off
drawn from the paper's sampling box, kept if the step succeeds). The fast simulator is timed after
a warm-up call; its compile time is reported separately: ``cold`` compiles in a fresh process with
an empty numba cache, ``first_call`` is the first call in this process (compiling, or loading the
cache). Times are process CPU times (the machine may be shared); wall times are kept alongside.
Writes the numbers under the key "step" of bench/results.json (read-modify-write under a lock; the
other benchmarks keep their keys).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from common import RESULTS, ROOT, finish, now, start, update_results

from deadbeat_cli.config import Config, load_config, replace
from deadbeat_cli.model.kinematics import Biped
from deadbeat_cli.model.params import BipedParams
from deadbeat_cli.sim.step import StepSettings, step_from_speed

_COLD = """
import time
t = time.perf_counter()
from deadbeat_cli.config import Config
from deadbeat_cli.model.kinematics import Biped
from deadbeat_cli.model.params import BipedParams
from deadbeat_cli.sim.step import StepSettings
from deadbeat_cli.sim.fast import evaluate_points_fast
cfg = Config()
evaluate_points_fast(Biped.from_params(BipedParams.from_config(cfg.model)), StepSettings.from_config(cfg),
                     [[-1.0928, 0.375, 0.18]])
print(time.perf_counter() - t)
"""


def cold_compile_seconds() -> float:
    """Import plus first call of the fast simulator in a fresh process with an empty numba cache."""
    with tempfile.TemporaryDirectory(prefix="bench-step-numba-") as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=tmp)
        out = subprocess.run([sys.executable, "-c", _COLD], env=env, cwd=ROOT, check=True,
                             capture_output=True, text=True)
    return float(out.stdout.strip().splitlines()[-1])


def valid_inputs(bp: Biped, st: StepSettings, cfg: Config, n: int, seed: int) -> np.ndarray:
    """``n`` random inputs from the sampling box whose step succeeds (screened with the fast simulator)."""
    from deadbeat_cli.sim.fast import evaluate_points_fast

    rng = np.random.default_rng(seed)
    box = np.array([cfg.sample.speed, cfg.sample.foot_placement, cfg.sample.push_off])
    rows: list[np.ndarray] = []
    while sum(len(r) for r in rows) < n:
        x = box[:, 0] + (box[:, 1] - box[:, 0]) * rng.random((4 * n, 3))
        rows.append(x[evaluate_points_fast(bp, st, x).valid])
    return np.concatenate(rows)[:n]


def _timed(fn) -> tuple[float, float]:
    w, c = time.perf_counter(), time.process_time()
    fn()
    return time.process_time() - c, time.perf_counter() - w


def bench_tracking(cfg: Config, tracking: str, n: int, seed: int, repeat: int) -> dict:
    from deadbeat_cli.sim.fast import evaluate_points_fast, fast_step_from_speed

    cfg = replace(cfg, **{"control.tracking": tracking})
    bp = Biped.from_params(BipedParams.from_config(cfg.model))
    st = StepSettings.from_config(cfg)
    x = valid_inputs(bp, st, cfg, n, seed)

    ref_speed = np.empty(n)

    def run_ref() -> None:
        for i, row in enumerate(x):
            ref_speed[i] = step_from_speed(bp, st, *row).next_speed

    def run_fast_steps() -> None:
        for _ in range(repeat):
            for row in x:
                fast_step_from_speed(bp, st, *row)

    def run_fast_batch() -> None:
        for _ in range(repeat):
            evaluate_points_fast(bp, st, x)

    cpu_ref, wall_ref = _timed(run_ref)
    cpu_step, wall_step = _timed(run_fast_steps)
    cpu_batch, wall_batch = _timed(run_fast_batch)
    fast_speed = evaluate_points_fast(bp, st, x).next_speed
    rate = {"reference": n / cpu_ref, "fast_step": n * repeat / cpu_step,
            "fast_batch": n * repeat / cpu_batch}
    res = {
        "n": n, "repeat_fast": repeat,
        "steps_per_second": rate,
        "steps_per_second_wall": {"reference": n / wall_ref, "fast_step": n * repeat / wall_step,
                                  "fast_batch": n * repeat / wall_batch},
        "us_per_step": {k: 1e6 / v for k, v in rate.items()},
        "ratio": {"fast_step": rate["fast_step"] / rate["reference"],
                  "fast_batch": rate["fast_batch"] / rate["reference"]},
        "max_abs_next_speed_diff": float(np.max(np.abs(fast_speed - ref_speed))),
    }
    print(f"[{tracking}] reference {rate['reference']:.2f} steps/s ({1e3 / rate['reference']:.1f} ms/step); "
          f"fast {rate['fast_step']:.0f} steps/s per call ({1e6 / rate['fast_step']:.0f} us), "
          f"{rate['fast_batch']:.0f} steps/s batched ({1e6 / rate['fast_batch']:.0f} us); "
          f"ratio {res['ratio']['fast_step']:.0f}x / {res['ratio']['fast_batch']:.0f}x; "
          f"max |d next speed| {res['max_abs_next_speed_diff']:.1e}", flush=True)
    return res


def full_state_inputs(plant, n: int, seed: int) -> list[tuple]:
    """``n`` mid-stance states with every actuated angle and rate off the 1-D map, with controls."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        th, thd = plant.mid_stance(rng.uniform(-1.3, -0.9))
        th = th + np.r_[0.02, 0.0, 0.03, 0.03, 0.03] * rng.uniform(-1, 1, 5)
        th[1] = -th[0]
        thd = thd + np.r_[0.1, 0.05, 0.1, 0.1, 0.1] * rng.uniform(-1, 1, 5)
        out.append((th, thd, rng.uniform(0.32, 0.42), rng.uniform(0.1, 0.3)))
    return out


def bench_full_state(cfg: Config, case: str, overrides: dict, n: int, seed: int, repeat: int) -> dict:
    from deadbeat_cli.sim.plant import make_plant

    cfg = replace(cfg, **overrides)
    bp = Biped.from_params(BipedParams.from_config(cfg.model))
    ref = make_plant(bp, StepSettings.from_config(replace(cfg, **{"simulation.simulator": "reference"})))
    fast = make_plant(bp, StepSettings.from_config(replace(cfg, **{"simulation.simulator": "fast"})),
                      metrics=True)
    rows = full_state_inputs(ref, n, seed)
    ref_out: list = []
    fast.step(*rows[0], dense=True)  # warm-up (compile or load the cache)

    cpu_ref, _ = _timed(lambda: ref_out.extend(ref.step(*r) for r in rows))
    cpu_fast, _ = _timed(lambda: [fast.step(*r) for _ in range(repeat) for r in rows])
    cpu_dense, _ = _timed(lambda: [fast.step(*r, dense=True) for _ in range(repeat) for r in rows])
    fast_out = [fast.step(*r) for r in rows]
    pairs = list(zip(ref_out, fast_out, strict=True))
    flags = sum(a.failure == b.failure for a, b in pairs)
    diffs = [np.max(np.abs(np.r_[a.th - b.th, a.thd - b.thd])) for a, b in pairs if a.ok]
    rate = {"reference": n / cpu_ref, "fast": n * repeat / cpu_fast, "fast_dense": n * repeat / cpu_dense}
    res = {"n": n, "ok": len(diffs), "flags_equal": flags, "steps_per_second": rate,
           "us_per_step": {k: 1e6 / v for k, v in rate.items()},
           "ratio": {"fast": rate["fast"] / rate["reference"],
                     "fast_dense": rate["fast_dense"] / rate["reference"]},
           "max_abs_state_diff": float(max(diffs)) if diffs else None}
    print(f"[full state, {case}] reference {1e3 / rate['reference']:.0f} ms/step; compiled "
          f"{1e6 / rate['fast']:.0f} us ({res['ratio']['fast']:.0f}x), dense {1e6 / rate['fast_dense']:.0f}"
          f" us ({res['ratio']['fast_dense']:.0f}x); flags equal {flags}/{n}, {len(diffs)} walked, "
          f"max |d state| {res['max_abs_state_diff']:.1e}", flush=True)
    return res


FULL_STATE_CASES = {
    "ideal": {"control.tracking": "ideal"},
    "computed-torque": {"control.tracking": "computed-torque"},
    "computed-torque, reference_start rest": {"control.tracking": "computed-torque",
                                              "control.reference_start": "rest"},
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "paper.yaml"))
    ap.add_argument("--n", type=int, default=50, help="number of random valid inputs")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=20, help="repetitions of the fast runs")
    ap.add_argument("--tracking", nargs="+", default=["ideal", "computed-torque"],
                    choices=["ideal", "computed-torque"])
    ap.add_argument("--no-cold", action="store_true", help="skip the cold-compile measurement")
    ap.add_argument("--results", default=str(RESULTS))
    args = ap.parse_args()

    machine = start("step.py")
    cfg = load_config(args.config) if Path(args.config).exists() else Config()
    cold = None if args.no_cold else cold_compile_seconds()
    t = time.perf_counter()
    from deadbeat_cli.sim.fast import evaluate_points_fast

    evaluate_points_fast(Biped.from_params(BipedParams.from_config(cfg.model)), StepSettings.from_config(cfg),
                         [[cfg.nominal.mid_stance_speed, cfg.nominal.foot_placement, cfg.nominal.push_off]])
    first = time.perf_counter() - t
    print(f"fast simulator: cold compile {'skipped' if cold is None else f'{cold:.1f} s'}, "
          f"first call in this process {first:.2f} s", flush=True)
    out = {"compile_seconds": {"cold": cold, "first_call": first}}
    for tracking in args.tracking:
        out[tracking] = bench_tracking(cfg, tracking, args.n, args.seed, args.repeat)
    out["full_state"] = {case: bench_full_state(cfg, case, ov, args.n, args.seed, args.repeat)
                         for case, ov in FULL_STATE_CASES.items()
                         if ov["control.tracking"] in args.tracking}
    machine = finish(machine)
    out.update(cpu_count=machine["cpu_count"], python=machine["python"],
               timing="process CPU time, single thread", machine=machine, date=now())
    update_results(Path(args.results), "step", out)
    print(f"load average at end: {machine['load_average_end']}; wrote key 'step' of {args.results}")


if __name__ == "__main__":
    main()
