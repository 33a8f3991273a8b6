"""Benchmark a first run against a second one: a whole command with an empty numba cache (every
compiled kernel of ``sim/fast`` compiled), then again with the cache warm, and their ratio.

    python bench/compile.py                      # deadbeat run (the paper pipeline), one pair
    python bench/compile.py --repeat 3           # three pairs, medians
    python bench/compile.py --command gait       # deadbeat gait instead
    python bench/compile.py --profile            # and where the cold run's compile time went
    python bench/compile.py --record             # re-record sim/fast/kernels.json (the helper's signatures)

Each pair runs in fresh temporary folders: ``deadbeat COMMAND --out DIR`` with ``NUMBA_CACHE_DIR``
an empty folder (cold, as a user's first run: the compile helper of ``sim/fast/warmup.py`` on a
second core), the same cold without the helper (``DEADBEAT_PRECOMPILE=0``: one core compiling; its
outputs checked equal to the first's, bit for bit), then the first command again on its cache (warm;
``deadbeat run`` with ``--force``, so that every stage runs again). All are fresh processes of the
real entry point, timed by wall clock (what a user waits) and by the children's CPU time.
``--profile`` adds a process, cold on a cache of its own and without the helper, that listens to
numba's compile events (``numba.core.event``) and prints the kernels by exclusive compile seconds.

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


#: the child of --record: a cold ``deadbeat run`` in-process, then every kernel's signatures
_RECORD = r"""
import contextlib, json, sys
from deadbeat_cli.cli import main
from deadbeat_cli.sim.fast.warmup import dispatchers, encode
sys.argv = ["deadbeat", *sys.argv[1:]]
with contextlib.suppress(SystemExit), contextlib.redirect_stdout(sys.stderr):
    main()
print("RECORD " + json.dumps({k: [[encode(a) for a in sig] for sig in d.signatures]
                              for k, d in dispatchers().items() if d.signatures}), flush=True)
"""


def _record() -> None:
    """Write ``sim/fast/kernels.json``: the signatures of every kernel a cold ``deadbeat run`` (the
    paper's defaults) compiles, which the compile helper compiles on a first run (temporary file +
    rename)."""
    import json

    from deadbeat_cli.sim.fast.warmup import KERNELS_FILE

    with tempfile.TemporaryDirectory(prefix="bench-compile-") as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "numba"), DEADBEAT_PRECOMPILE="0")
        _, _, stdout = _timed(["run", "--out", str(Path(tmp) / "out")], env, _RECORD)
    sigs = json.loads(next(line for line in stdout.splitlines() if line.startswith("RECORD "))[7:])
    part = KERNELS_FILE.with_suffix(".json.partial")
    part.write_text(json.dumps(sigs, indent=1, sort_keys=True) + "\n")
    part.replace(KERNELS_FILE)
    print(f"recorded the signatures of {len(sigs)} kernels to {KERNELS_FILE}")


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


def _same_outputs(a: Path, b: Path) -> bool:
    """Whether two runs wrote the same gait and samples (every dataset, bit for bit)."""
    import h5py
    import numpy as np

    def datasets(f: h5py.File) -> dict:
        out = {}
        f.visititems(lambda k, v: out.__setitem__(k, v[()]) if isinstance(v, h5py.Dataset) else None)
        return out

    for name in ("gait.h5", "samples.h5"):
        if not (a / name).exists():
            continue
        with h5py.File(a / name) as fa, h5py.File(b / name) as fb:
            da, db = datasets(fa), datasets(fb)
            same = (np.array_equal(da[k], db[k], equal_nan=da[k].dtype.kind == "f") for k in da)
            if da.keys() != db.keys() or not all(same):
                return False
    return True


def _pair(command: list[str], warm_extra: list[str]) -> dict:
    """A cold run with the compile helper (sim/fast/warmup.py), a cold run without it (one core
    compiling, as before the helper), then a warm run on the first one's cache."""
    with tempfile.TemporaryDirectory(prefix="bench-compile-") as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "numba"), DEADBEAT_PRECOMPILE="1")
        alone = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "numba-alone"), DEADBEAT_PRECOMPILE="0")
        args = [*command, "--out", str(Path(tmp) / "out")]
        args_alone = [*command, "--out", str(Path(tmp) / "out-alone")]
        cold_wall, cold_cpu, _ = _timed(args, env)
        alone_wall, alone_cpu, _ = _timed(args_alone, alone)
        same = _same_outputs(Path(tmp) / "out", Path(tmp) / "out-alone")
        warm_wall, warm_cpu, _ = _timed([*args, *warm_extra], env)
    return {"cold_s": cold_wall, "warm_s": warm_wall, "ratio": cold_wall / warm_wall,
            "cold_cpu_s": cold_cpu, "warm_cpu_s": warm_cpu, "ratio_cpu": cold_cpu / warm_cpu,
            "cold_alone_s": alone_wall, "ratio_alone": alone_wall / warm_wall,
            "cold_alone_cpu_s": alone_cpu, "same_outputs": float(same)}


def _profile(command: list[str], top: int) -> dict:
    with tempfile.TemporaryDirectory(prefix="bench-compile-") as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "numba"), DEADBEAT_PRECOMPILE="0")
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
    ap.add_argument("--record", action="store_true", help="re-record sim/fast/kernels.json and stop")
    args = ap.parse_args()
    if args.record:
        return _record()

    machine = start("compile.py")
    command = [args.command, *(["--config", args.config] if args.config else [])]
    warm_extra = ["--force"] if args.command == "run" else []
    pairs = []
    for i in range(args.repeat):
        p = _pair(command, warm_extra)
        pairs.append(p)
        print(f"pair {i + 1}: cold {p['cold_s']:.1f} s (no compile helper {p['cold_alone_s']:.1f} s), "
              f"warm {p['warm_s']:.1f} s, ratio {p['ratio']:.2f} ({p['ratio_alone']:.2f}); CPU "
              f"{p['cold_cpu_s']:.1f} s / {p['warm_cpu_s']:.1f} s; same outputs: {bool(p['same_outputs'])}",
              flush=True)
    med = {k: statistics.median(p[k] for p in pairs) for k in pairs[0]}
    print_table(["deadbeat " + " ".join(command), "cold", "warm", "cold / warm", "cold - warm"],
                [("wall s (median)", f"{med['cold_s']:.1f}", f"{med['warm_s']:.1f}", f"{med['ratio']:.2f}",
                  f"{med['cold_s'] - med['warm_s']:.1f}"),
                 ("CPU s (median)", f"{med['cold_cpu_s']:.1f}", f"{med['warm_cpu_s']:.1f}",
                  f"{med['ratio_cpu']:.2f}", f"{med['cold_cpu_s'] - med['warm_cpu_s']:.1f}"),
                 ("wall s, no compile helper", f"{med['cold_alone_s']:.1f}", f"{med['warm_s']:.1f}",
                  f"{med['ratio_alone']:.2f}", f"{med['cold_alone_s'] - med['warm_s']:.1f}")],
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
