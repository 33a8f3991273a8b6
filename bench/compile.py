"""Benchmark a first run against a second one: a whole command with an empty numba cache (every
compiled kernel of ``sim/fast`` compiled), then again with the cache warm, and their ratio.

    python bench/compile.py                      # deadbeat run (the paper pipeline), one pair
    python bench/compile.py --repeat 3           # three pairs, medians
    python bench/compile.py --command gait       # deadbeat gait instead
    python bench/compile.py --profile            # and where the cold run's compile time went

Each pair runs in fresh temporary folders: ``deadbeat COMMAND --out DIR`` with ``NUMBA_CACHE_DIR``
an empty folder (cold), then the same command again on the same cache (warm; ``deadbeat run`` with
``--force``, so that every stage runs again). Both are fresh processes of the real entry point, timed
by wall clock (what a user waits) and by the children's CPU time (less sensitive to a shared
machine). ``--profile`` adds a third process, cold on a cache of its own, that listens to numba's
compile events (``numba.core.event``) and prints the kernels by exclusive compile seconds.

Writes the numbers under the key "compile" of bench/results.json (read-modify-write; the other
benchmarks keep their keys).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import RESULTS, ROOT, finish, now, print_table, start, update_results

#: the child of --profile: runs the CLI in-process with a listener on numba's compile events
_PROFILE = r"""
import collections, json, sys, time
from numba.core import event
excl = collections.Counter()
stack = []

class Compiles(event.Listener):
    def on_start(self, ev):
        stack.append([time.perf_counter(), 0.0])

    def on_end(self, ev):
        t0, child = stack.pop()
        dt = time.perf_counter() - t0
        f = ev.data["dispatcher"].py_func
        excl[f"{f.__module__}.{f.__qualname__}"] += dt - child
        if stack:
            stack[-1][1] += dt

event.register("numba:compile", Compiles())
from deadbeat_cli.cli import main
sys.argv = ["deadbeat", *sys.argv[1:]]
try:
    main()
except SystemExit:
    pass
print("PROFILE " + json.dumps(excl.most_common()), flush=True)
"""


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _timed(args: list[str], env: dict, script: str | None = None) -> tuple[float, float, str]:
    """(wall s, CPU s, stdout) of ``deadbeat ARGS`` in a fresh process (or of ``script`` with them)."""
    cmd = [sys.executable, *(["-c", script] if script else ["-m", "deadbeat_cli.cli"]), *args]
    c, w = _children_cpu(), time.perf_counter()
    out = subprocess.run(cmd, env=env, cwd=ROOT, capture_output=True, text=True)
    wall, cpu = time.perf_counter() - w, _children_cpu() - c
    if out.returncode != 0:
        sys.exit(f"deadbeat {' '.join(args)} failed ({out.returncode}):\n{out.stderr[-3000:]}")
    return wall, cpu, out.stdout


def _pair(command: list[str], warm_extra: list[str]) -> dict:
    with tempfile.TemporaryDirectory(prefix="bench-compile-") as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "numba"))
        args = [*command, "--out", str(Path(tmp) / "out")]
        cold_wall, cold_cpu, _ = _timed(args, env)
        warm_wall, warm_cpu, _ = _timed([*args, *warm_extra], env)
    return {"cold_s": cold_wall, "warm_s": warm_wall, "ratio": cold_wall / warm_wall,
            "cold_cpu_s": cold_cpu, "warm_cpu_s": warm_cpu, "ratio_cpu": cold_cpu / warm_cpu}


def _profile(command: list[str], top: int) -> dict:
    with tempfile.TemporaryDirectory(prefix="bench-compile-") as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "numba"))
        wall, _, stdout = _timed([*command, "--out", str(Path(tmp) / "out")], env, _PROFILE)
    import json

    excl = json.loads(next(line for line in stdout.splitlines() if line.startswith("PROFILE "))[8:])
    total = sum(s for _, s in excl)
    print_table(["kernel (exclusive compile time)", "s", "share"],
                [(name, f"{s:.2f}", f"{100 * s / total:.0f} %") for name, s in excl[:top]],
                title=f"cold {' '.join(command)}: {wall:.1f} s, of which compiling {total:.1f} s in "
                      f"{len(excl)} kernels (numba's own overloads included); the top {top}:")
    return {"wall_s": wall, "compile_s": total, "kernels": len(excl),
            "top": [[name, round(s, 3)] for name, s in excl[:top]]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--command", default="run", help="the deadbeat command (default: run)")
    ap.add_argument("--config", default=None, help="its --config (default: the packaged paper config)")
    ap.add_argument("--repeat", type=int, default=1, help="cold/warm pairs (medians reported)")
    ap.add_argument("--profile", action="store_true", help="also where the cold run's compile time went")
    ap.add_argument("--top", type=int, default=15, help="kernels listed by --profile")
    ap.add_argument("--results", default=str(RESULTS))
    args = ap.parse_args()

    machine = start("compile.py")
    command = [args.command, *(["--config", args.config] if args.config else [])]
    warm_extra = ["--force"] if args.command == "run" else []
    pairs = []
    for i in range(args.repeat):
        p = _pair(command, warm_extra)
        pairs.append(p)
        print(f"pair {i + 1}: cold {p['cold_s']:.1f} s, warm {p['warm_s']:.1f} s, ratio {p['ratio']:.2f} "
              f"(CPU {p['cold_cpu_s']:.1f} s / {p['warm_cpu_s']:.1f} s, {p['ratio_cpu']:.2f})", flush=True)
    med = {k: statistics.median(p[k] for p in pairs) for k in pairs[0]}
    print_table(["deadbeat " + " ".join(command), "cold", "warm", "cold / warm", "cold - warm"],
                [("wall s (median)", f"{med['cold_s']:.1f}", f"{med['warm_s']:.1f}", f"{med['ratio']:.2f}",
                  f"{med['cold_s'] - med['warm_s']:.1f}"),
                 ("CPU s (median)", f"{med['cold_cpu_s']:.1f}", f"{med['warm_cpu_s']:.1f}",
                  f"{med['ratio_cpu']:.2f}", f"{med['cold_cpu_s'] - med['warm_cpu_s']:.1f}")],
                title=f"{len(pairs)} cold/warm pair(s), each in fresh folders:")
    out = {"command": command, "warm_extra_args": warm_extra, "pairs": pairs, "median": med}
    if args.profile:
        out["profile"] = _profile(command, args.top)
    machine = finish(machine)
    out.update(machine=machine, date=now())
    update_results(Path(args.results), "compile", out)
    print(f"load average at end: {machine['load_average_end']}; wrote key 'compile' of {args.results}")


if __name__ == "__main__":
    main()
