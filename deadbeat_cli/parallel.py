"""Where independent tasks run: in this process, on joblib's loky workers or on a Dask cluster.

One machinery for every study that cuts its work into tasks (``deadbeat sample``'s chunks and
batches, ``deadbeat robustness``'s cells). A task is ``(index, payload)``; ``work(index, payload)``
must be a picklable module-level function (or a ``functools.partial`` of one) and returns a result
that carries its index, so results can arrive in any order.
"""

from __future__ import annotations

import contextlib
import importlib.util
import logging
from collections.abc import Callable, Iterator
from typing import Any

from .errors import UserError

BACKENDS = ("loky", "dask")
DASK_HINT = "install the dask extra: pip install -e '.[dask]'"

Task = tuple[int, Any]
Runner = Callable[[list[Task]], Iterator[Any]]


def dask_available() -> bool:
    return all(importlib.util.find_spec(m) is not None for m in ("dask", "distributed"))


def check_args(jobs: int, backend: str, scheduler: str | None) -> None:
    """``--jobs``, ``--backend``, ``--scheduler``: one clear line each for bad values."""
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise UserError(f"--jobs: {jobs!r} is out of range; allowed: an integer >= 1")
    if backend not in BACKENDS:
        raise UserError(f"--backend: {backend!r} is not allowed; choose one of {', '.join(BACKENDS)}")
    if scheduler is not None and backend != "dask":
        raise UserError("--scheduler needs --backend dask")
    if backend == "dask" and not dask_available():
        raise UserError(f"--backend dask: dask is not installed; {DASK_HINT}")


def choose_mode(jobs: int, backend: str, scheduler: str | None, tasks: int, seconds: float,
                threshold: float = 2.0) -> str:
    """``none`` (nothing to do), ``in-process`` (one job, one task, or less than ``threshold``
    seconds of estimated work: starting workers would cost more) or the backend."""
    if not tasks:
        return "none"
    if scheduler is None and (jobs == 1 or tasks < 2 or (backend == "loky" and seconds < threshold)):
        return "in-process"
    return backend


@contextlib.contextmanager
def executor(work: Callable[[int, Any], Any], mode: str, jobs: int,
             scheduler: str | None) -> Iterator[Runner]:
    """A function that runs tasks ``(index, payload)`` through ``work`` and yields results in any order.

    ``mode``: in-process, loky or dask (a local cluster of ``jobs`` workers, or ``scheduler``). The
    workers (loky's reusable pool, the Dask client) live as long as the context, so successive
    batches reuse them.
    """
    if mode in ("in-process", "none"):
        yield lambda tasks: (work(i, x) for i, x in tasks)
        return
    from joblib import Parallel, delayed

    if mode == "loky":
        def run(tasks: list[Task]) -> Iterator[Any]:
            par = Parallel(n_jobs=min(jobs, len(tasks)), backend="loky",
                           return_as="generator_unordered", batch_size=1, pre_dispatch="2*n_jobs")
            return par(delayed(work)(i, x) for i, x in tasks)

        yield run
        return
    import distributed
    from joblib import parallel_config

    with contextlib.ExitStack() as stack:
        if scheduler:
            try:
                client = distributed.Client(scheduler, timeout="15s")
            except (OSError, TimeoutError, ValueError) as exc:
                raise UserError(f"--scheduler: cannot connect to the Dask scheduler at {scheduler!r} "
                                f"({exc.__class__.__name__}: {exc})") from None
        else:
            cluster = stack.enter_context(distributed.LocalCluster(
                n_workers=jobs, threads_per_worker=1, processes=True,
                host="127.0.0.1", dashboard_address=None, silence_logs=logging.ERROR))
            client = distributed.Client(cluster)
        stack.enter_context(client)
        stack.enter_context(parallel_config(backend="dask"))

        def run_dask(tasks: list[Task]) -> Iterator[Any]:
            par = Parallel(n_jobs=-1, return_as="generator_unordered", batch_size=1)
            return par(delayed(work)(i, x) for i, x in tasks)

        yield run_dask


def map_ordered(work: Callable[[int, Any], Any], payloads: list[Any], jobs: int,
                seconds: float = float("inf")) -> list[Any]:
    """``[work(i, payloads[i]) ...]`` in order, on ``jobs`` loky workers where :func:`choose_mode`
    says so (``seconds``: the estimated work); ``work`` as for :func:`executor`. Each task is
    seeded by its own index, so the results do not depend on where or in which order they ran."""
    mode = choose_mode(jobs, "loky", None, len(payloads), seconds)
    with executor(_indexed(work), mode, jobs, None) as run:
        done = dict(run(list(enumerate(payloads))))
    return [done[i] for i in range(len(payloads))]


class _indexed:
    """``work`` whose result travels with its task's index (results arrive in any order)."""

    def __init__(self, work: Callable[[int, Any], Any]):
        self.work = work

    def __call__(self, i: int, payload: Any) -> tuple[int, Any]:
        return i, self.work(i, payload)


def progress_bar(console: Any, label: str, unit: str, total: int, done: int, *columns: Any,
                 **fields: Any) -> Any:
    """A started rich progress bar of ``total`` ``unit`` on ``console`` (None: no bar, returns None):
    label, bar, done/total, ``columns`` (rich columns reading ``fields``), elapsed time and ETA.
    Its one task is ``bar.task_ids[0]``."""
    if console is None:
        return None
    from rich.progress import (  # noqa: PLC0415 (rich is imported only with a console)
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    bar = Progress(TextColumn(label, markup=False), BarColumn(), MofNCompleteColumn(), TextColumn(unit),
                   *columns, TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
                   console=console, transient=False)
    bar.add_task(label, total=total, completed=done, **fields)
    bar.start()
    return bar
