"""Benchmark ``deadbeat sample`` (paper 4.2): steps per second on 1 and 2 jobs, and their ratio.

    python bench/sample.py                 # the paper's 891-point grid
    python bench/sample.py --n 200         # 200 random points instead
    python bench/sample.py --config configs/paper.yaml --jobs 1 2 4

Writes the numbers under the key "sample" of bench/results.json (read-modify-write; the other
benchmarks keep their keys).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import fcntl
import json
import os
import platform
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from deadbeat_cli.config import load_config, replace  # noqa: E402
from deadbeat_cli.io.atomic import write_text_atomic  # noqa: E402
from deadbeat_cli.learn.sampling import sample_stage  # noqa: E402


def update_results(path: Path, key: str, value: dict) -> None:
    """Read-modify-write ``path`` under an exclusive lock, replacing only ``key``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.with_name(path.name + ".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            data = json.loads(path.read_text()) if path.exists() else {}
            if not isinstance(data, dict):
                data = {}
        except (OSError, ValueError):
            data = {}
        data[key] = value
        write_text_atomic(path, json.dumps(data, indent=2, sort_keys=True) + "\n")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "paper.yaml"))
    ap.add_argument("--n", type=int, default=None, help="random points instead of the paper grid")
    ap.add_argument("--jobs", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--results", default=str(ROOT / "bench" / "results.json"))
    args = ap.parse_args()

    cfg = load_config(args.config)
    cfg = replace(cfg, **({"sample.design": "random", "sample.n": args.n} if args.n else
                          {"sample.design": "grid"}))
    rates: dict[str, float] = {}
    seconds: dict[str, float] = {}
    summary = {}
    for jobs in args.jobs:
        with tempfile.TemporaryDirectory(prefix="bench-sample-") as tmp:
            summary = sample_stage(cfg, tmp, jobs=jobs, plots=False)
        rates[str(jobs)] = summary["steps_per_second"]
        seconds[str(jobs)] = summary["seconds"]
        print(f"jobs {jobs}: {summary['n']} steps in {summary['seconds']:.1f} s = "
              f"{summary['steps_per_second']:.2f} steps/s ({summary['backend']})", flush=True)
    base = rates.get(str(min(args.jobs)))
    ratios = {j: r / base for j, r in rates.items()} if base else {}
    for j, r in ratios.items():
        print(f"speed-up with {j} jobs: {r:.2f}x")
    update_results(Path(args.results), "sample", {
        "design": cfg.sample.design, "n": summary.get("n"), "simulator": cfg.simulation.simulator,
        "steps_per_second": rates, "seconds": seconds, "ratio": ratios,
        "valid": summary.get("valid"), "cpu_count": os.cpu_count(), "python": platform.python_version(),
        "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    })


if __name__ == "__main__":
    main()
