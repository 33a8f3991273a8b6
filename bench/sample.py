"""Benchmark ``deadbeat sample`` (paper 4.2): steps per second on 1 and 2 jobs, and their ratio.

    python bench/sample.py                 # the paper's 891-point grid, plus the reference simulator
                                           # on 60 random points (1 and 2 jobs)
    python bench/sample.py --n 200         # 200 random points instead of the grid
    python bench/sample.py --config configs/paper.yaml --jobs 1 2 4 --ref-n 0

Main part: the config's simulator (the paper config: ``fast``) on the design, each job count in a
fresh temporary folder, after a warm-up that loads the compiled kernels. With the fast simulator the
whole grid is well under a second, so ``sample_stage`` runs it in-process whatever ``--jobs`` says
(``learn/sampling.py``: below ``WORKER_THRESHOLD_S`` of estimated work, workers cost more than they
save); the backend that ran is reported, and the largest job count is also run with the loky
workers forced, to show what they would cost.

Reference part (``--ref-n`` random points, seed 0, ``simulation.simulator: reference``, chunks of
``--ref-chunk-size`` rows): where one step costs ~0.4 s and parallel workers pay off. Job counts
above 1 always run on loky workers here (the in-process threshold is lifted), and the backend is
reported. Each loky run starts its workers afresh (the reusable executor is shut down after it), as
the CLI would.

Writes the numbers under the key "sample" of bench/results.json (read-modify-write; the other
benchmarks keep their keys).
"""

from __future__ import annotations

import argparse
import contextlib
import resource
import tempfile
import time
from collections.abc import Iterator

from common import RESULTS, ROOT, finish, now, print_table, start, update_results

import deadbeat_cli.learn.sampling as sampling
from deadbeat_cli.config import load_config, replace
from deadbeat_cli.learn.sampling import sample_stage


@contextlib.contextmanager
def workers_forced(on: bool) -> Iterator[None]:
    """Lift sample_stage's in-process threshold, so that jobs > 1 always run on workers."""
    old = sampling.WORKER_THRESHOLD_S
    if on:
        sampling.WORKER_THRESHOLD_S = 0.0
    try:
        yield
    finally:
        sampling.WORKER_THRESHOLD_S = old


def shutdown_workers() -> None:
    """Stop joblib's reusable loky executor (the next loky run starts its workers cold)."""
    with contextlib.suppress(Exception):
        from joblib.externals.loky import get_reusable_executor

        get_reusable_executor().shutdown(wait=True)


def cpu_seconds() -> float:
    """CPU time of this process and its reaped children (loky workers, once shut down)."""
    s, c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return s.ru_utime + s.ru_stime + c.ru_utime + c.ru_stime


def run(cfg, jobs: int, force_workers: bool = False) -> dict:
    c0 = cpu_seconds()
    with tempfile.TemporaryDirectory(prefix="bench-sample-") as tmp, workers_forced(force_workers):
        t0 = time.perf_counter()
        summary = sample_stage(cfg, tmp, jobs=jobs, plots=False)
        summary["wall_seconds"] = time.perf_counter() - t0
    if summary["backend"] not in ("in-process", "none"):
        shutdown_workers()
    summary["cpu_seconds"] = cpu_seconds() - c0  # includes the workers' start-up and the HDF5 write
    print(f"  {cfg.simulation.simulator}, jobs {jobs}: {summary['n']} steps in {summary['seconds']:.2f} s = "
          f"{summary['steps_per_second']:.1f} steps/s ({summary['backend']}; {summary['cpu_seconds']:.1f} "
          f"CPU s over {summary['wall_seconds']:.1f} wall s)", flush=True)
    return summary


def series(cfg, jobs_list: list[int], force_workers: bool) -> dict:
    """One run per job count: steps/s, seconds, backend, and the ratio to the smallest job count."""
    rates, seconds, walls, backends, cpus = {}, {}, {}, {}, {}
    summary: dict = {}
    for jobs in jobs_list:
        summary = run(cfg, jobs, force_workers and jobs > 1)
        rates[str(jobs)] = summary["steps_per_second"]
        seconds[str(jobs)] = summary["seconds"]
        walls[str(jobs)] = summary["wall_seconds"]
        backends[str(jobs)] = summary["backend"]
        cpus[str(jobs)] = summary["cpu_seconds"]
    base = rates.get(str(min(jobs_list)))
    return {"design": cfg.sample.design, "n": summary.get("n"), "simulator": cfg.simulation.simulator,
            "chunk_size": cfg.sample.chunk_size, "valid": summary.get("valid"),
            "steps_per_second": rates, "seconds": seconds, "wall_seconds": walls, "backend": backends,
            "cpu_seconds": cpus, "cpu_per_wall": {j: cpus[j] / walls[j] for j in walls},
            "ratio": {j: r / base for j, r in rates.items()} if base else {}}


def rows_of(label: str, s: dict) -> list[list[object]]:
    return [[label, j, s["n"], s["backend"][j], f"{s['seconds'][j]:.2f}", f"{s['steps_per_second'][j]:.1f}",
             f"{s['ratio'].get(j, float('nan')):.2f}x", f"{s['cpu_per_wall'][j]:.2f}"]
            for j in s["steps_per_second"]]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "paper.yaml"))
    ap.add_argument("--n", type=int, default=None, help="random points instead of the paper grid")
    ap.add_argument("--jobs", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--ref-n", type=int, default=60,
                    help="random points for the reference-simulator part (0: skip it)")
    ap.add_argument("--ref-chunk-size", type=int, default=5, help="rows per task in the reference part")
    ap.add_argument("--results", default=str(RESULTS))
    args = ap.parse_args()

    machine = start("sample.py")
    cfg = load_config(args.config)
    cfg = replace(cfg, **({"sample.design": "random", "sample.n": args.n} if args.n else
                          {"sample.design": "grid"}))
    if cfg.simulation.simulator == "fast":  # load the compiled kernels before timing
        from deadbeat_cli.sim.batch import evaluate_points
        from deadbeat_cli.sim.build import build

        bp, st = build(cfg)
        evaluate_points(bp, st, [[cfg.nominal.mid_stance_speed, cfg.nominal.foot_placement,
                                  cfg.nominal.push_off]])
    print(f"{cfg.sample.design} design, {cfg.simulation.simulator} simulator, sample_stage's default "
          f"backend choice (in-process below {sampling.WORKER_THRESHOLD_S:g} s of estimated work):",
          flush=True)
    main_series = series(cfg, args.jobs, force_workers=False)
    rows = rows_of(f"{cfg.simulation.simulator}, {cfg.sample.design}", main_series)
    forced = None
    top = max(args.jobs)
    if top > 1 and main_series["backend"][str(top)] == "in-process":
        print(f"the same with loky workers forced, {top} jobs:", flush=True)
        s = run(cfg, top, force_workers=True)
        forced = {"jobs": top, "backend": s["backend"], "seconds": s["seconds"],
                  "wall_seconds": s["wall_seconds"], "steps_per_second": s["steps_per_second"],
                  "cpu_seconds": s["cpu_seconds"]}
        base = main_series["steps_per_second"][str(min(args.jobs))]
        rows.append([f"{cfg.simulation.simulator}, {cfg.sample.design}, workers forced", top, s["n"],
                     s["backend"], f"{s['seconds']:.2f}", f"{s['steps_per_second']:.1f}",
                     f"{s['steps_per_second'] / base:.2f}x", f"{s['cpu_seconds'] / s['wall_seconds']:.2f}"])

    ref_series = None
    if args.ref_n > 0:
        ref_cfg = replace(cfg, **{"simulation.simulator": "reference", "sample.design": "random",
                                  "sample.n": args.ref_n, "sample.seed": 0,
                                  "sample.chunk_size": args.ref_chunk_size})
        est = sampling._estimated_seconds(ref_cfg, args.ref_n)
        print(f"reference simulator, {args.ref_n} random points (estimated {est:.0f} s of work), chunks of "
              f"{args.ref_chunk_size}, job counts > 1 on loky workers:", flush=True)
        ref_series = series(ref_cfg, args.jobs, force_workers=True)
        rows += rows_of("reference, random", ref_series)

    print()
    print_table(["simulator, design", "jobs", "n", "backend", "seconds", "steps/s", "vs fewest jobs",
                 "CPU/wall"], rows,
                title="deadbeat sample: steps per second (sampling loop, excluding the HDF5 write); "
                      "CPU/wall: CPU seconds of this process and its workers over the stage's wall time")
    for label, s in (("main", main_series), ("reference", ref_series)):
        if s:
            for j, r in s["ratio"].items():
                if j != str(min(args.jobs)):
                    print(f"{label}: speed-up with {j} jobs: {r:.2f}x ({s['backend'][j]})")

    machine = finish(machine)
    update_results(args.results, "sample", {
        **main_series, "forced_workers": forced, "reference": ref_series,
        "cpu_count": machine["cpu_count"], "python": machine["python"], "machine": machine, "date": now(),
    })
    print(f"load average at end: {machine['load_average_end']}; wrote key 'sample' of {args.results}")


if __name__ == "__main__":
    main()
