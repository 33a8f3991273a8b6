"""Assertions shared by the robustness tests: no partial files, complete artifacts, one-line errors."""

from __future__ import annotations

import csv
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from deadbeat_cli.io.lock import LOCK_NAME

ROOT = Path(__file__).resolve().parents[2]

#: the reference dataset of the suite (conftest ``ref_baseline``): rows and seed of the design
BASELINE_N = 16
BASELINE_SEED = 5

#: the temporary names of io.atomic (``.NAME.XXXX.tmp.SUFFIX``) and of checkpoint folders
TMP_GLOB = ".*.tmp*"


def tmp_leftovers(folder: Path) -> list[Path]:
    folder = Path(folder)
    return sorted(folder.rglob(TMP_GLOB)) if folder.exists() else []


def assert_complete(path: Path) -> None:
    """``path`` is a whole artifact: it opens and reads fully with the package's readers."""
    path = Path(path)
    name, suffix = path.name, path.suffix
    if name == LOCK_NAME:  # the writer lock a killed command leaves (the next command takes it over)
        text = path.read_text()
        if text:  # empty only if killed between creating and writing it
            assert json.loads(text)["pid"] > 0, f"{path}: a lock record without a pid"
    elif suffix == ".h5":
        import h5py

        with h5py.File(path, "r") as f:
            fmt = f.attrs.get("format")
        if fmt == "deadbeat-samples":
            from deadbeat_cli.io.datasets import read_samples

            read_samples(path)
        elif fmt == "deadbeat-gait":
            from deadbeat_cli.io.gaitfile import read_gait_metrics

            read_gait_metrics(path)
        else:
            raise AssertionError(f"{path}: unknown HDF5 format {fmt!r}")
    elif suffix == ".joblib":
        from deadbeat_cli.io.modelfile import load_step_map

        load_step_map(path)
    elif suffix == ".npz":  # a sampling checkpoint chunk
        with np.load(path, allow_pickle=False) as z:
            for k in z.files:
                z[k]
    elif suffix == ".csv":
        text = path.read_text()
        assert text.endswith("\n"), f"{path}: no final newline (cut short?)"
        rows = list(csv.reader(text.splitlines()))
        assert rows and all(len(r) == len(rows[0]) for r in rows), f"{path}: ragged rows"
    elif suffix in (".png", ".gif"):
        from PIL import Image, ImageSequence

        with Image.open(path) as im:
            im.verify()
        with Image.open(path) as im:
            for frame in ImageSequence.Iterator(im):
                frame.load()
    elif suffix == ".json":
        json.loads(path.read_text())
    elif suffix in (".md", ".yaml", ".txt"):
        path.read_text()
    else:
        raise AssertionError(f"{path}: no completeness check for {name}")


def assert_no_partial_files(folder: Path, *, allow_tmp: bool = False) -> list[Path]:
    """No temporary leftovers (unless ``allow_tmp``) and every other file complete; returns the files."""
    folder = Path(folder)
    if not folder.exists():
        return []
    leftovers = tmp_leftovers(folder)
    if not allow_tmp:
        assert not leftovers, f"temporary files left behind: {leftovers}"
    files = [p for p in sorted(folder.rglob("*")) if p.is_file() and p not in leftovers]
    for p in files:
        assert_complete(p)
    return files


def error_lines(stderr: str) -> list[str]:
    return [ln for ln in stderr.splitlines() if ln.strip()]


def assert_one_line_error(r: subprocess.CompletedProcess, code: int = 2, *must: str) -> str:
    """Exit ``code``, no traceback, exactly one non-empty stderr line naming every ``must``."""
    assert "Traceback" not in r.stderr, r.stderr[-3000:]
    assert r.returncode == code, (r.returncode, r.stderr[-3000:])
    lines = error_lines(r.stderr)
    assert len(lines) == 1, r.stderr
    for m in must:
        assert m in lines[0], (m, lines[0])
    return lines[0]


def assert_usage_error(r: subprocess.CompletedProcess, flag: str) -> None:
    """A flag typer/click itself rejects: exit 2, no traceback, one ``Error:`` line naming the flag."""
    assert "Traceback" not in r.stderr, r.stderr[-3000:]
    assert r.returncode == 2, (r.returncode, r.stderr[-3000:])
    errs = [ln for ln in error_lines(r.stderr) if re.match(r"(?i)\s*error\b", ln)]
    assert len(errs) == 1 and flag in errs[0], r.stderr


def popen_cli(*args: str, stderr_file: Path) -> subprocess.Popen:
    """``deadbeat ARGS`` in the background, stderr to a file (so the test can watch its progress)."""
    fh = open(stderr_file, "w")  # noqa: SIM115 - closed by the OS when the child exits
    try:
        # the child starts with SIGINT at its default, as from a terminal: a disposition of SIG_IGN
        # would be inherited from this process if a library in it had set one, and Python then
        # leaves Ctrl-C ignored (seen once in a full CI run, never in these tests alone)
        return subprocess.Popen([sys.executable, "-m", "deadbeat_cli.cli", *args], cwd=ROOT,
                                stdout=subprocess.DEVNULL, stderr=fh,
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    finally:
        fh.close()


def wait_for(proc: subprocess.Popen, cond, timeout: float = 120, what: str = "") -> None:
    """Poll ``cond()`` until true; fail if the process ends first or the time runs out."""
    deadline = time.monotonic() + timeout
    while not cond():
        if proc.poll() is not None:
            raise AssertionError(f"the command ended (exit {proc.returncode}) before {what}")
        if time.monotonic() > deadline:
            stop(proc, signal.SIGKILL)
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


def children(pid: int) -> list[int]:
    """Direct child processes of ``pid`` (from /proc)."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        if ppid == pid:
            out.append(int(d.name))
    return out


def alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def stop(proc: subprocess.Popen, sig: int, timeout: float = 60) -> int:
    """Send ``sig`` to the process (not its group) and wait for it; SIGKILL if it hangs."""
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        return proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        raise AssertionError(f"the command did not stop within {timeout} s of signal {sig}") from None


def reap(pids: list[int], timeout: float = 20) -> list[int]:
    """Wait for ``pids`` to exit; SIGKILL (by pid) any still running and return those."""
    deadline = time.monotonic() + timeout
    while any(alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    stray = [p for p in pids if alive(p)]
    for p in stray:
        try:
            os.kill(p, signal.SIGKILL)
        except ProcessLookupError:
            pass
    return stray
