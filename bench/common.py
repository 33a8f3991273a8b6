"""Helpers shared by the benchmarks in bench/: results file, machine block, tables.

The scripts run as ``python bench/NAME.py``, so this folder is first on ``sys.path`` and they import
``common`` directly; importing it also puts the repository root on ``sys.path`` (the package is
usually installed editable anyway).
"""

from __future__ import annotations

import datetime as _dt
import fcntl
import json
import os
import platform
import sys
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

RESULTS = ROOT / "bench" / "results.json"


def now() -> str:
    """UTC time stamp, seconds."""
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def update_results(path: str | Path, key: str, value: dict) -> None:
    """Read-modify-write ``path`` under an exclusive lock, replacing only ``key`` (atomic rename)."""
    from deadbeat_cli.io.atomic import write_text_atomic

    path = Path(path)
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


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return ""


def load_average() -> list[float] | None:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except (AttributeError, OSError):
        return None


def machine_info() -> dict:
    """What the numbers were measured on; call it at the start (the load average is then)."""
    import numpy as np

    return {
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "processor": platform.processor(),
        "cpu_model": _cpu_model(),
        "platform": platform.platform(),
        "load_average_start": load_average(),
    }


def print_machine(info: dict) -> None:
    la = info.get("load_average_start")
    la_s = " / ".join(f"{x:.2f}" for x in la) if la else "n/a"
    print(f"machine: {info['cpu_count']} CPUs, {info['cpu_model'] or '?'} "
          f"(platform.processor() = {info['processor']!r}), python {info['python']}, "
          f"numpy {info['numpy']}; load average at start (1/5/15 min) {la_s}", flush=True)


def start(script: str) -> dict:
    """Print and return the machine block (the first thing every benchmark does)."""
    info = machine_info()
    print(f"== bench/{script} ==")
    print_machine(info)
    return info


def finish(info: dict) -> dict:
    """The machine block with the load average at the end added."""
    return {**info, "load_average_end": load_average()}


def print_table(headers: Sequence[str], rows: Sequence[Sequence[object]], title: str | None = None) -> None:
    """A plain fixed-width table on stdout (first column left-aligned, the rest right-aligned)."""
    cells = [[str(h) for h in headers]] + [[str(c) for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]

    def fmt(r: list[str]) -> str:
        pairs = enumerate(zip(r, widths, strict=True))
        return "  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in pairs)

    if title:
        print(title)
    print(fmt(cells[0]))
    print("  ".join("-" * w for w in widths))
    for r in cells[1:]:
        print(fmt(r))
    print(flush=True)
