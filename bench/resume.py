"""Kill `deadbeat sample` part-way at several points and resume it: each equals an uninterrupted run.

    python bench/resume.py                              # 40 rows, killed after 1, 5, 10 and 15 chunks
    python bench/resume.py --n 80 --kill-after 2 20 38

The study behind tests/learn/test_sampling.py::test_kill_resume_equals_uninterrupted, which kills
a 16-row run once, after 3 of its 8 chunks. Here the same config (``sample.design: random``,
``chunk_size: 2``, ``simulation.simulator: reference``, seed 7) runs uninterrupted twice, in-process
(``--jobs 1``) and on 2 loky workers; then for each kill point the CLI starts with ``--jobs 1``, is
sent SIGKILL once that many chunks are checkpointed, must have left no samples file, and is resumed
with ``--resume --json``. Every array of the resumed file must equal the uninterrupted one's bit for
bit (NaN where NaN). Prints the chunks kept, rows resumed and computed, the resumed run's wall time
against the uninterrupted one's, and exits 1 on any mismatch. Writes the key "resume" of
bench/results.json.
"""

from __future__ import annotations

import argparse
import json
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from common import RESULTS, ROOT, finish, now, print_table, start, update_results

from deadbeat_cli.config import load_config, replace
from deadbeat_cli.io.datasets import read_samples
from deadbeat_cli.learn.sampling import checkpoint_path, sample_stage

FIELDS = ("inputs", "next_speed", "valid", "failure", "step_time", "step_length")
CONFIG = "sample:\n  chunk_size: 2\n  design: random\nsimulation:\n  simulator: reference\n"


def same(a, b) -> list[str]:
    """The fields that differ."""
    out = []
    for k in FIELDS:
        x, y = getattr(a, k), getattr(b, k)
        if x.dtype != y.dtype or not np.array_equal(x, y, equal_nan=x.dtype.kind == "f"):
            out.append(k)
    return out


def killed_and_resumed(yaml: Path, out: Path, n: int, seed: int, kill_after: int) -> dict:
    data = out / "samples.h5"
    ck = checkpoint_path(data)
    args = ["sample", "-c", str(yaml), "--n", str(n), "--seed", str(seed), "--jobs", "1", "--out", str(out),
            "--no-plots"]
    proc = subprocess.Popen([sys.executable, "-m", "deadbeat_cli.cli", *args], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    finished_first = False
    try:
        deadline = time.monotonic() + 600
        while len(list(ck.glob("chunk-*.npz"))) < kill_after:
            if proc.poll() is not None:
                finished_first = True
                break
            if time.monotonic() > deadline:
                raise RuntimeError(f"no {kill_after} chunks after 600 s")
            time.sleep(0.05)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    kept = len(list(ck.glob("chunk-*.npz")))
    left_target = data.exists()
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "deadbeat_cli.cli", *args, "--resume", "--json"], cwd=ROOT,
                       capture_output=True, text=True, timeout=1800)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(f"resume failed ({r.returncode}): {r.stderr.strip()}")
    summary = json.loads(r.stdout)
    return {"kill_after": kill_after, "chunks_kept": kept, "finished_before_kill": finished_first,
            "samples_file_left": left_target, "resumed": summary["resumed"], "computed": summary["computed"],
            "checkpoint_left": ck.exists(), "resume_wall_seconds": wall, "samples": read_samples(data)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=40, help="rows (chunks of 2)")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--kill-after", type=int, nargs="+", default=[1, 5, 10, 15], help="chunks")
    ap.add_argument("--results", default=str(RESULTS))
    args = ap.parse_args()
    machine = start("resume.py")
    failures = 0
    with tempfile.TemporaryDirectory(prefix="bench-resume-") as tmp:
        tmp = Path(tmp)
        yaml = tmp / "tiny.yaml"
        yaml.write_text(CONFIG)
        cfg = replace(load_config(yaml), **{"sample.n": args.n, "sample.seed": args.seed})
        base, walls = {}, {}
        for jobs in (1, 2):
            t0 = time.perf_counter()
            s = sample_stage(cfg, tmp / f"full-{jobs}", plots=False, jobs=jobs)
            walls[s["backend"]] = time.perf_counter() - t0
            base[s["backend"]] = read_samples(tmp / f"full-{jobs}" / "samples.h5")
            print(f"  uninterrupted, {s['backend']}: {walls[s['backend']]:.1f} s, {s['valid']} of "
                  f"{s['n']} valid", flush=True)
        ref = next(iter(base.values()))
        workers_differ = {b: same(ref, v) for b, v in base.items() if same(ref, v)}
        failures += len(workers_differ)
        rows, runs = [], []
        for k in args.kill_after:
            run = killed_and_resumed(yaml, tmp / f"killed-{k}", args.n, args.seed, k)
            diff = same(ref, run.pop("samples"))
            ok = (not diff and not run["samples_file_left"] and not run["checkpoint_left"]
                  and run["resumed"] + run["computed"] == args.n and run["resumed"] >= 2 * run["chunks_kept"])
            failures += not ok
            run.update(differs=diff, ok=ok)
            runs.append(run)
            rows.append([k, run["chunks_kept"], run["resumed"], run["computed"],
                         f"{run['resume_wall_seconds']:.1f}", ", ".join(diff) or "-", "yes" if ok else "NO"])
            print(f"  killed after {k} chunks: kept {run['chunks_kept']}, resumed {run['resumed']}, "
                  f"{'equal' if not diff else 'DIFFERS: ' + ', '.join(diff)}", flush=True)
    print_table(["kill after", "chunks kept", "rows resumed", "computed", "resume s (CLI)", "differs", "ok"],
                rows, title=f"{args.n} rows, reference simulator; uninterrupted: "
                      + ", ".join(f"{b} {w:.1f} s" for b, w in walls.items()))
    if workers_differ:
        print(f"uninterrupted runs differ between backends: {workers_differ}")
    machine = finish(machine)
    update_results(args.results, "resume", {"n": args.n, "seed": args.seed,
                                            "uninterrupted_wall_seconds": walls,
                                            "backends_differ": workers_differ, "runs": runs,
                                            "machine": machine, "date": now()})
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
