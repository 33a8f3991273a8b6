"""One writer per output folder (deadbeat_cli/io/lock.py): a live writer refuses a second one, in
the library and through the real `deadbeat` entry point (--force included); a killed one's lock is
stale and taken over; the lock is re-entrant within a process and removed on exit."""

from __future__ import annotations

import fcntl
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from deadbeat_cli.errors import UserError
from deadbeat_cli.io.lock import LOCK_NAME, folder_lock, process_start_time
from tests.conftest import ROOT, run_cli

HOLDER = """\
import sys, time
from pathlib import Path
from deadbeat_cli.io.lock import folder_lock
with folder_lock(Path(sys.argv[1]), sys.argv[2]):
    time.sleep(120)
"""


def _record(folder: Path) -> dict | None:
    try:
        return json.loads((folder / LOCK_NAME).read_text())
    except (OSError, ValueError):
        return None


@pytest.fixture
def holder(tmp_path):
    """Start another process holding the lock of tmp_path/out like a `deadbeat sample` would."""
    procs: list[subprocess.Popen] = []

    def start(command: str = "deadbeat sample --out out") -> tuple[subprocess.Popen, Path]:
        out = tmp_path / "out"
        p = subprocess.Popen([sys.executable, "-c", HOLDER, str(out), command], cwd=ROOT)
        procs.append(p)
        deadline = time.monotonic() + 30
        while (_record(out) or {}).get("pid") != p.pid:
            assert p.poll() is None and time.monotonic() < deadline, "the holder did not take the lock"
            time.sleep(0.02)
        return p, out

    yield start
    for p in procs:
        if p.poll() is None:
            p.kill()
        p.wait()


def _kill(p: subprocess.Popen) -> None:
    os.kill(p.pid, signal.SIGKILL)
    p.wait()


def test_live_writer_refused_then_killed_one_taken_over(holder):
    p, out = holder()
    with pytest.raises(UserError) as e, folder_lock(out, "deadbeat fit --out out"):
        pass
    msg = str(e.value)
    assert e.value.exit_code == 2 and "\n" not in msg
    assert f"pid {p.pid}: deadbeat sample --out out" in msg and str(out) in msg
    assert _record(out)["pid"] == p.pid  # the refused one left the holder's lock alone

    _kill(p)  # kill -9: no cleanup, the lock file stays behind
    assert _record(out)["pid"] == p.pid
    said: list[str] = []
    with folder_lock(out, "deadbeat fit --out out", log=said.append) as path:
        rec = _record(out)
        assert rec["pid"] == os.getpid() and rec["command"] == "deadbeat fit --out out"
        assert rec["hostname"] == socket.gethostname()
        assert rec["start_time"] == process_start_time(os.getpid())
    assert len(said) == 1 and "stale" in said[0] and f"pid {p.pid}" in said[0]
    assert not path.exists()


def test_reentrant_and_removed_on_exit(tmp_path):
    out = tmp_path / "new" / "out"  # created, parents too
    with folder_lock(out, "deadbeat run") as path:
        with folder_lock(tmp_path / "new" / "." / "out", "deadbeat sample"):  # same folder, resolved
            assert path.is_file()
        assert path.is_file() and _record(out)["command"] == "deadbeat run"
    assert not path.exists() and out.is_dir()
    with pytest.raises(RuntimeError), folder_lock(out):
        raise RuntimeError("boom")
    assert not path.exists()


def test_flock_pid_and_start_time_decide_liveness(tmp_path):
    """A record naming a live process is a live lock only while its flock is held and the pid's
    start time matches (a recycled pid is not the owner)."""
    sleeper = subprocess.Popen(["sleep", "60"])
    try:
        deadline = time.monotonic() + 10
        while process_start_time(sleeper.pid) is None and time.monotonic() < deadline:
            time.sleep(0.01)
        started = process_start_time(sleeper.pid)
        assert started is not None
        path = tmp_path / LOCK_NAME

        def plant(start_time: int, hold: bool) -> int | None:
            path.write_text(json.dumps({"pid": sleeper.pid, "command": "deadbeat gait",
                                        "hostname": socket.gethostname(), "start_time": start_time}))
            if not hold:
                return None
            fd = os.open(path, os.O_RDONLY)
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return fd

        fd = plant(started, hold=True)  # live
        with pytest.raises(UserError, match=f"pid {sleeper.pid}: deadbeat gait"), folder_lock(tmp_path):
            pass
        os.close(fd)
        for start_time, hold in ((started + 1, True), (started, False)):  # recycled pid; flock free
            fd = plant(start_time, hold)
            said: list[str] = []
            with folder_lock(tmp_path, log=said.append):
                assert _record(tmp_path)["pid"] == os.getpid()
            assert len(said) == 1 and f"pid {sleeper.pid}" in said[0]
            if fd is not None:
                os.close(fd)
    finally:
        sleeper.kill()
        sleeper.wait()


def test_cli_second_writer_refused(holder):
    """The real entry point, --force included, refuses before any work: exit 2, one line."""
    p, out = holder()
    r = run_cli("sample", "--out", str(out), "--force", timeout=120)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert f"pid {p.pid}: deadbeat sample --out out" in lines[0] and "being written" in lines[0]
    assert r.stdout == "" and sorted(f.name for f in out.iterdir()) == [LOCK_NAME]
    assert _record(out)["pid"] == p.pid and p.poll() is None


def test_cli_takes_over_a_killed_writers_lock(holder):
    """After kill -9 of the holder the next command gets past the lock to its own next error (no
    samples to fit: one line) and releases the lock it took over."""
    p, out = holder()
    _kill(p)
    assert (out / LOCK_NAME).exists()  # the killed holder's record is still there
    r = run_cli("fit", "--out", str(out), "--no-plots", timeout=120)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "samples.h5" in lines[0] and "being written" not in lines[0], r.stderr
    assert "Traceback" not in r.stderr and not (out / LOCK_NAME).exists()
