"""One writer per output folder: an advisory lock file held for the life of a command.

``<folder>/.deadbeat.lock`` is created with ``O_CREAT | O_EXCL`` and holds JSON naming its owner
(pid, command, hostname, the pid's start time); the owner also keeps an ``flock`` on it, which the
kernel drops when the process dies. A lock whose flock is free, whose pid is gone or whose pid now
belongs to another process (different start time) is stale and is taken over; a live one is a
:class:`~deadbeat_cli.errors.UserError`. Re-entrant within one process; removed on exit.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import socket
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from ..errors import UserError

LOCK_NAME = ".deadbeat.lock"
#: a lock file still empty this long after its creation belongs to a creator that died
EMPTY_GRACE_S = 5.0
#: how long to retry a lock file that is being created or cleared by another process
BUSY_TIMEOUT_S = 10.0

_held: dict[Path, list[int]] = {}  # resolved folder -> [depth, descriptor], held by this process
_mutex = threading.Lock()


def _after_fork() -> None:
    """A forked child holds no lock of its own (its parent's stay the parent's)."""
    global _mutex
    _held.clear()
    _mutex = threading.Lock()


os.register_at_fork(after_in_child=_after_fork)


def process_start_time(pid: int) -> int | None:
    """The start time of ``pid`` (clock ticks after boot, /proc/<pid>/stat field 22); None if unknown."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
        return int(stat.rsplit(")", 1)[1].split()[19])  # fields 3.. follow the ")" closing comm
    except (OSError, IndexError, ValueError):
        return None


def _pid_alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    with contextlib.suppress(OSError, IndexError):  # a zombie has exited (and closed its files)
        if Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z":
            return False
    return True


def holder_alive(info: dict[str, Any]) -> bool:
    """Whether the process a lock record names still runs (another host's: assumed so)."""
    if info.get("hostname") != socket.gethostname():
        return True
    pid = info.get("pid")
    if not isinstance(pid, int) or not _pid_alive(pid):
        return False
    started, now = info.get("start_time"), process_start_time(pid)
    return started is None or now is None or started == now


def _try_flock(fd: int) -> bool:
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def _same_file(fd: int, path: Path) -> bool:
    """Whether ``path`` still names the file open on ``fd`` (not removed or replaced since)."""
    try:
        st, fst = os.stat(path), os.fstat(fd)
    except FileNotFoundError:
        return False
    return (st.st_dev, st.st_ino) == (fst.st_dev, fst.st_ino)


def _read_record(fd: int) -> dict[str, Any] | None:
    with contextlib.suppress(OSError, ValueError):
        info = json.loads(os.pread(fd, 1 << 16, 0))
        if isinstance(info, dict):
            return info
    return None


def _describe(info: dict[str, Any]) -> str:
    host = info.get("hostname")
    where = f" on {host}" if host != socket.gethostname() else ""
    return f"pid {info.get('pid')}{where}: {info.get('command') or '?'}"


def _clear_if_stale(folder: Path, path: Path, log: Callable[[str], None] | None) -> None:
    """Remove the existing lock file if its owner is gone; raise if it is alive; return to retry."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC)
    except FileNotFoundError:
        return  # released meanwhile
    try:
        free = _try_flock(fd)
        info = _read_record(fd)
        if not _same_file(fd, path):
            return  # released or replaced meanwhile
        if info is None:  # being created (or its creator died before writing it)
            if not free or time.time() - os.fstat(fd).st_mtime < EMPTY_GRACE_S:
                time.sleep(0.05)
                return
        elif not free and holder_alive(info):
            raise UserError(f"--out: {folder} is being written by another deadbeat process "
                            f"({_describe(info)}); wait for it to finish or use another --out folder")
        with contextlib.suppress(FileNotFoundError):
            path.unlink()
        if log is not None:
            who = "an unfinished lock file" if info is None else _describe(info)
            log(f"--out: {folder}: taking over a stale lock ({who}; that process is gone)")
    finally:
        os.close(fd)  # drops the flock taken above


def _acquire(folder: Path, path: Path, record: bytes, log: Callable[[str], None] | None) -> int:
    """Create the lock file, flock it and write the record; the open descriptor."""
    deadline = time.monotonic() + BUSY_TIMEOUT_S
    while time.monotonic() < deadline:
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY | os.O_CLOEXEC, 0o644)
        except FileExistsError:
            _clear_if_stale(folder, path, log)
            continue
        locked = _try_flock(fd)
        while not locked and time.monotonic() < deadline:
            time.sleep(0.01)  # another process is inspecting the fresh file; it lets go at once
            locked = _try_flock(fd)
        if locked and _same_file(fd, path):
            try:
                os.write(fd, record)
            except OSError:
                with contextlib.suppress(OSError):
                    path.unlink()
                os.close(fd)
                raise
            return fd
        os.close(fd)  # removed under us (taken for stale): start over, or time out
    raise UserError(f"--out: could not take the lock file {path} within {BUSY_TIMEOUT_S:g} s; remove it "
                    "if no deadbeat process is writing into that folder")


@contextlib.contextmanager
def folder_lock(folder: Path, command: str | None = None,
                log: Callable[[str], None] | None = None) -> Iterator[Path]:
    """Hold the writer lock of ``folder`` (created if missing) for the ``with`` block; the lock path.

    ``command`` is recorded for the message another process gets (default: ``sys.argv``); ``log``
    gets one line when a stale lock is taken over. Nested use in one process only counts.
    """
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        key = folder.resolve()
    except OSError as exc:
        raise UserError(f"--out: cannot create the folder {folder}: {exc.strerror or exc}") from None
    path = folder / LOCK_NAME
    with _mutex:
        if key in _held:
            _held[key][0] += 1
        else:
            record = json.dumps({"pid": os.getpid(), "command": command or " ".join(sys.argv),
                                 "hostname": socket.gethostname(),
                                 "start_time": process_start_time(os.getpid()),
                                 "since": time.strftime("%Y-%m-%dT%H:%M:%S%z")}) + "\n"
            try:
                _held[key] = [1, _acquire(folder, path, record.encode(), log)]
            except OSError as exc:
                raise UserError(f"--out: cannot write the lock file {path}: {exc.strerror or exc}") from None
    try:
        yield path
    finally:
        with _mutex:
            entry = _held.get(key)  # None in a child forked inside the block: the parent's lock
            if entry is not None:
                entry[0] -= 1
            if entry is not None and not entry[0]:
                fd = _held.pop(key)[1]
                if _same_file(fd, path):
                    with contextlib.suppress(OSError):
                        path.unlink()
                os.close(fd)  # drops the flock
