"""``deadbeat sample``: Monte Carlo data of the step-to-step map (paper 4.2), parallel and resumable.

The design's rows are cut into chunks of ``sample.chunk_size``; each chunk is one task (in-process,
joblib/loky workers or a Dask cluster through joblib's dask backend). Each row's result depends only
on the row, so every backend gives the same file bit for bit.

Checkpointing: finished chunks land in ``<data>.partial/`` as ``chunk-NNNNNN.npz``, each written to a
temporary name and renamed (atomic), next to a ``manifest.json`` holding a fingerprint (SHA-256 of the
config YAML and the design's input rows). A run killed at any moment loses only the chunks in flight;
``resume=True`` checks the fingerprint and computes only the missing chunks. The final HDF5 file
appears complete (atomic rename) and then the checkpoint folder is removed.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import shutil
import tempfile
import time
import zipfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.progress import (
    TextColumn,
)
from threadpoolctl import threadpool_limits

from .. import __version__
from ..config import Config, closed_form, config_to_yaml
from ..errors import UserError
from ..io.atomic import atomic_path
from ..io.datasets import write_samples
from ..parallel import Runner, check_args, choose_mode, progress_bar
from ..parallel import executor as parallel_executor
from ..sim.batch import evaluate_points
from ..sim.build import build
from ..sim.step import FAILURE_NAMES
from .designs import make_design, sample_box

CHECKPOINT_FORMAT = "deadbeat-samples-checkpoint"
MANIFEST = "manifest.json"

Chunk = tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # i, next, failure, time, length


# ------------------------------------------------------------------------------ unit of work
@functools.lru_cache(maxsize=4)
def _built(cfg: Config) -> tuple[Any, Any]:
    return build(cfg)


def evaluate_chunk(cfg: Config, index: int, inputs: np.ndarray) -> Chunk:
    """Evaluate one chunk of rows (runs in a worker); the biped is built once per process."""
    bp, st = _built(cfg)
    v = evaluate_points(bp, st, inputs)
    return (index, np.asarray(v.next_speed, dtype=float), np.asarray(v.failure, dtype=np.int64),
            np.asarray(v.step_time, dtype=float), np.asarray(v.step_length, dtype=float))


# ------------------------------------------------------------------------------ checkpoint
def checkpoint_path(data: str | Path) -> Path:
    """The checkpoint folder of a samples file: ``samples.h5`` -> ``samples.h5.partial``."""
    data = Path(data)
    return data.with_name(data.name + ".partial")


def fingerprint(config_yaml: str, inputs: np.ndarray) -> str:
    """SHA-256 of the config YAML and the design's input rows (float64, little-endian)."""
    h = hashlib.sha256(b"deadbeat-samples-checkpoint-v1\0")
    h.update(config_yaml.encode())
    h.update(b"\0")
    h.update(np.ascontiguousarray(inputs, dtype="<f8").tobytes())
    return h.hexdigest()


def chunk_bounds(n: int, chunk_size: int) -> list[tuple[int, int]]:
    return [(s, min(s + chunk_size, n)) for s in range(0, n, chunk_size)]


class Checkpoint:
    """A folder of finished chunks plus ``manifest.json``; every file appears by atomic rename."""

    def __init__(self, folder: Path, manifest: dict[str, Any]) -> None:
        self.folder = folder
        self.manifest = manifest

    @classmethod
    def create(cls, folder: Path, manifest: dict[str, Any]) -> Checkpoint:
        """Create the folder with its manifest in one rename (never a folder without manifest)."""
        folder.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", suffix=".tmp", dir=folder.parent))
        try:
            (tmp / MANIFEST).write_text(json.dumps(manifest, indent=1))
            os.replace(tmp, folder)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return cls(folder, manifest)

    @classmethod
    def open(cls, folder: Path) -> Checkpoint:
        try:
            manifest = json.loads((folder / MANIFEST).read_text())
            if manifest.get("format") != CHECKPOINT_FORMAT:
                raise ValueError("format")
        except (OSError, ValueError, AttributeError):
            raise UserError(f"{folder}: not a readable sampling checkpoint; pass --force to discard "
                            "it and start over") from None
        return cls(folder, manifest)

    def chunk_file(self, i: int) -> Path:
        return self.folder / f"chunk-{i:06d}.npz"

    def _save(self, path: Path, index: int, result: Chunk, **arrays: np.ndarray) -> None:
        """One ``.npz`` (index, fingerprint, the results and ``arrays``), fsynced, by atomic rename."""
        _, nxt, fail, t, length = result
        with atomic_path(path) as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, index=np.int64(index), fingerprint=np.str_(self.manifest["fingerprint"]),
                         next_speed=nxt, failure=fail, step_time=t, step_length=length, **arrays)
                fh.flush()
                os.fsync(fh.fileno())

    def write(self, chunk: Chunk, inputs: np.ndarray) -> None:
        self._save(self.chunk_file(chunk[0]), chunk[0], chunk, inputs=inputs)

    def load(self, inputs: np.ndarray, bounds: list[tuple[int, int]]) -> dict[int, Chunk]:
        """The finished chunks that match the design; unreadable or stale chunk files are dropped."""
        for stale in self.folder.glob(".chunk-*.tmp.npz"):
            with contextlib.suppress(OSError):
                stale.unlink()
        done: dict[int, Chunk] = {}
        for i, (a, b) in enumerate(bounds):
            f = self.chunk_file(i)
            if not f.exists():
                continue
            try:
                with np.load(f, allow_pickle=False) as z:
                    ok = (int(z["index"]) == i and str(z["fingerprint"]) == self.manifest["fingerprint"]
                          and np.array_equal(z["inputs"], inputs[a:b]))
                    arrs = [z[k] for k in ("next_speed", "failure", "step_time", "step_length")]
                ok = ok and all(x.shape == (b - a,) for x in arrs)
            except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
                ok = False
            if ok:
                done[i] = (i, arrs[0].astype(float), arrs[1].astype(np.int64), arrs[2].astype(float),
                           arrs[3].astype(float))
            else:
                with contextlib.suppress(OSError):
                    f.unlink()
        return done

    def batch_file(self, i: int) -> Path:
        return self.folder / f"batch-{i:06d}.npz"

    def has_work(self) -> bool:
        """Whether any chunk or batch has been kept."""
        return any(self.folder.glob("chunk-*.npz")) or any(self.folder.glob("batch-*.npz"))

    def write_batch(self, batch: Any, result: Chunk) -> None:
        """Keep one simulated batch of an adaptive design (learn/adaptive.Batch) with its results."""
        self._save(self.batch_file(result[0]), result[0], result, inputs=batch.inputs,
                   criterion=batch.criterion, chosen_by=batch.chosen_by, theta=batch.theta)

    def load_batches(self, n_batches: int) -> list[tuple[Any, Chunk]]:
        """The finished batches 0, 1, ... up to the first missing or unreadable one (later files
        are dropped: the choices after a gap depend on it)."""
        from .adaptive import Batch

        for stale in self.folder.glob(".batch-*.tmp.npz"):
            with contextlib.suppress(OSError):
                stale.unlink()
        out: list[tuple[Any, Chunk]] = []
        for i in range(n_batches):
            f = self.batch_file(i)
            try:
                with np.load(f, allow_pickle=False) as z:
                    ok = int(z["index"]) == i and str(z["fingerprint"]) == self.manifest["fingerprint"]
                    arrs = {k: z[k] for k in z.files}
                k = len(arrs["inputs"])
                ok = ok and arrs["inputs"].ndim == 2 and arrs["inputs"].shape[1] in (3, 4) and all(
                    arrs[c].shape == (k,) for c in ("criterion", "chosen_by", "next_speed", "failure",
                                                    "step_time", "step_length"))
            except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
                ok = False
            if not ok:
                break
            out.append((Batch(arrs["inputs"], arrs["criterion"], arrs["chosen_by"], arrs["theta"]),
                        (i, arrs["next_speed"].astype(float), arrs["failure"].astype(np.int64),
                         arrs["step_time"].astype(float), arrs["step_length"].astype(float))))
        for f in self.folder.glob("batch-*.npz"):
            if int(f.stem.split("-")[1]) >= len(out):
                with contextlib.suppress(OSError):
                    f.unlink()
        return out

    def remove(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)


# ------------------------------------------------------------------------------ executors
@contextlib.contextmanager
def executor(cfg: Config, mode: str, jobs: int, scheduler: str | None) -> Iterator[Runner]:
    """``parallel.executor`` over :func:`evaluate_chunk` of ``cfg``: tasks ``(index, rows)``."""
    with parallel_executor(functools.partial(evaluate_chunk, cfg), mode, jobs, scheduler) as run:
        yield run


# ------------------------------------------------------------------------------ progress
class _Bar:
    """A rich progress bar on ``console`` (points done/total, valid so far, rate, ETA); no-op if None."""

    def __init__(self, console: Console | None, total: int, done: int, valid: int, label: str) -> None:
        self.t0 = time.perf_counter()
        self.computed = 0
        self.valid = valid
        self.progress = progress_bar(console, f"sample ({label})", "steps", total, done,
                                     TextColumn("{task.fields[valid]} valid"),
                                     TextColumn("{task.fields[rate]}"), valid=valid, rate="")

    def advance(self, n: int, valid: int) -> None:
        self.computed += n
        self.valid += valid
        if self.progress is not None:
            rate = self.computed / max(time.perf_counter() - self.t0, 1e-9)
            self.progress.update(self.progress.task_ids[0], advance=n, valid=self.valid,
                                 rate=f"{rate:.2f} steps/s")

    def close(self) -> None:
        if self.progress is not None:
            self.progress.stop()


# ------------------------------------------------------------------------------ the stage
#: rough cost of one step (s) per simulator (the compiled one under a robot's ``hardware:`` integrates
#: all of eq. 2 at a fixed timestep: about 40 ms), and the work below which workers are not worth it
STEP_SECONDS = {"fast": 2e-4, "fast+hardware": 0.04, "reference": 0.25}
WORKER_THRESHOLD_S = 2.0


def _estimated_seconds(cfg: Config, rows: int) -> float:
    sim = cfg.simulation.simulator
    key = sim if sim != "fast" or closed_form(sim, cfg.hardware, cfg.simulation.max_slip) else "fast+hardware"
    return rows * STEP_SECONDS.get(key, 0.25)


def _mode(cfg: Config, jobs: int, backend: str, scheduler: str | None, tasks: int, rows: int) -> str:
    """Where the work runs: ``none`` (nothing to do), ``in-process`` or the backend."""
    return choose_mode(jobs, backend, scheduler, tasks, _estimated_seconds(cfg, rows),
                       WORKER_THRESHOLD_S)


def _open_checkpoint(ck_path: Path, manifest: dict[str, Any], resume: bool, force: bool,
                     console: Console | None) -> tuple[Checkpoint, bool]:
    """The run's checkpoint and whether it continues an earlier one (see sample_stage)."""
    fp = manifest["fingerprint"]
    if ck_path.exists():
        if resume:
            ck = Checkpoint.open(ck_path)
            if ck.manifest.get("fingerprint") != fp:
                raise UserError(f"{ck_path} was made with a different config or design (fingerprint "
                                f"{str(ck.manifest.get('fingerprint'))[:12]} != {fp[:12]}); run with the "
                                "same config and flags, or pass --force without --resume to discard it")
            return ck, True
        if force:
            shutil.rmtree(ck_path)
            return Checkpoint.create(ck_path, manifest), False
        raise UserError(f"{ck_path} holds an interrupted run; pass --resume to continue it or "
                        "--force to discard it and start over")
    if resume and console is not None:
        console.log(f"no checkpoint at {ck_path}; starting from the beginning")
    return Checkpoint.create(ck_path, manifest), False


def _label(mode: str, jobs: int, scheduler: str | None) -> str:
    if mode in ("in-process", "none"):
        return mode
    return f"{mode}, {jobs} jobs" if scheduler is None else f"dask at {scheduler}"


def _drain(results: Iterator[Chunk], bounds: list[tuple[int, int]], on_chunk: Callable[[Chunk], None],
           bar: _Bar) -> None:
    """Consume finished chunks (checkpointing each through ``on_chunk``); close the generator."""
    try:
        for chunk in results:
            a, b = bounds[chunk[0]]
            on_chunk(chunk)
            bar.advance(b - a, int(np.sum(chunk[2] == 0)))
    finally:
        close = getattr(results, "close", None)
        if close is not None:
            close()


def _fixed_design(inputs: np.ndarray, bounds: list[tuple[int, int]], done: dict[int, Chunk],
                  ck: Checkpoint, run: Runner, bar: _Bar) -> list[Chunk]:
    """Evaluate the missing chunks of a design known in advance; returns every chunk in order."""
    def keep(chunk: Chunk) -> None:
        a, b = bounds[chunk[0]]
        ck.write(chunk, inputs[a:b])
        done[chunk[0]] = chunk

    tasks = [(i, inputs[a:b]) for i, (a, b) in enumerate(bounds) if i not in done]
    _drain(run(tasks), bounds, keep, bar)
    return [done[i] for i in range(len(bounds))]


def _adaptive_design(cfg: Config, sizes: list[int], batches: list[tuple[Any, Chunk]], ck: Checkpoint,
                     run: Runner, bar: _Bar) -> tuple[np.ndarray, list[Chunk], dict[str, np.ndarray]]:
    """The adaptive design (learn/adaptive.py) from its finished ``batches`` on, batch by batch,
    each checkpointed once simulated: a resumed run chooses the rest as it would have."""
    from .adaptive import next_batch, seed_batch

    sc = cfg.sample
    for index in range(len(batches), len(sizes)):
        if index == 0:
            batch = seed_batch(sample_box(sc), sizes[0], sc.seed)
        else:
            X = np.vstack([b.inputs for b, _ in batches])
            next_speed, failure = (np.concatenate([c[j] for _, c in batches]) for j in (1, 2))
            # the fits between batches are small (<= budget rows): one BLAS thread is as fast, does
            # not fight the simulation workers for the cores, and makes the choices independent of
            # the machine's thread count
            with threadpool_limits(limits=1, user_api="blas"):
                batch = next_batch(cfg, X, next_speed, failure, index, sizes[index],
                                   batches[-1][0].theta)
        bounds = chunk_bounds(len(batch.inputs), sc.chunk_size)
        parts: dict[int, Chunk] = {}
        _drain(run([(i, batch.inputs[a:b]) for i, (a, b) in enumerate(bounds)]), bounds,
               lambda c, parts=parts: parts.__setitem__(c[0], c), bar)
        result: Chunk = (index, *(np.concatenate([parts[i][j] for i in range(len(bounds))])
                                  for j in (1, 2, 3, 4)))  # type: ignore[assignment]
        ck.write_batch(batch, result)
        batches.append((batch, result))
    inputs = np.vstack([b.inputs for b, _ in batches])
    extra = {"batch": np.concatenate([np.full(len(b.inputs), c[0], np.int64) for b, c in batches]),
             "criterion": np.concatenate([b.criterion for b, _ in batches]),
             "chosen_by": np.concatenate([b.chosen_by for b, _ in batches])}
    return inputs, [c for _, c in batches], extra


def sample_stage(cfg: Config, out: str | Path, *, data: str | Path | None = None,
                 points_file: str | Path | None = None, jobs: int = 1, backend: str = "loky",
                 scheduler: str | None = None, resume: bool = False, force: bool = False,
                 plots: bool = True, console: Console | None = None) -> dict[str, Any]:
    """Sample the step-to-step map on the config's design (paper 4.2) into one HDF5 file.

    ``data`` defaults to ``out/samples.h5``. Refuses to overwrite it without ``force`` and to ignore a
    checkpoint without ``resume`` (continue it) or ``force`` (discard it). ``console`` shows a progress
    bar (None: quiet). Returns the summary dict of ``deadbeat sample --json``.
    """
    from ..robot import resolve

    check_args(jobs, backend, scheduler)
    cfg = resolve(cfg)
    sc = cfg.sample
    adaptive = sc.design == "adaptive"
    if points_file is not None and sc.design != "points":
        raise UserError(f"--points needs --design points (the design is {sc.design!r})")
    if adaptive and sc.valid_region == "margins":
        from .viability import margins_readable  # noqa: PLC0415 (sklearn only when adaptive)

        if not margins_readable(cfg):
            raise UserError("sample.valid_region: margins reads each step's margins from the "
                            "fast simulator without torque limits; set sample.valid_region: svm")
    if adaptive and sc.budget < sc.seed_points:
        raise UserError(f"--budget (sample.budget): {sc.budget} is out of range; allowed: >= "
                        f"sample.seed_points ({sc.seed_points}), the adaptive design's Sobol seed")
    out = Path(out)
    data = Path(data) if data is not None else out / "samples.h5"
    inputs = np.zeros((0, len(sample_box(sc)))) if adaptive else make_design(sc, points_file)
    n = sc.budget if adaptive else len(inputs)
    config_yaml = config_to_yaml(cfg)
    fp = fingerprint(config_yaml, inputs)
    if data.is_dir():
        raise UserError(f"{data} is a folder; --data must name a file")
    if data.exists() and not force:
        raise UserError(f"{data} already exists; pass --force to overwrite it")
    bounds = chunk_bounds(n, sc.chunk_size)
    manifest = {"format": CHECKPOINT_FORMAT, "fingerprint": fp, "n": n, "chunk_size": sc.chunk_size,
                "n_chunks": len(bounds), "design": sc.design, "version": __version__}
    ck, resumed = _open_checkpoint(checkpoint_path(data), manifest, resume, force, console)
    # what an earlier run finished, and the parallel work left (an adaptive design's unit of
    # parallel work is one batch)
    if adaptive:
        from .adaptive import batch_sizes

        sizes = batch_sizes(sc.budget, sc.seed_points, sc.batch_size)
        batches = ck.load_batches(len(sizes)) if resumed else []
        kept = [c for _, c in batches]
        tasks = len(chunk_bounds(sc.batch_size, sc.chunk_size)) if len(batches) < len(sizes) else 0
    else:
        done = ck.load(inputs, bounds) if resumed else {}
        kept = list(done.values())
        tasks = len(bounds) - len(done)
    resumed_rows = sum(len(c[1]) for c in kept)
    mode = _mode(cfg, jobs, backend, scheduler, tasks, n - resumed_rows)
    bar = _Bar(console, n, resumed_rows, int(sum(np.sum(c[2] == 0) for c in kept)),
               _label(mode, jobs, scheduler))

    t0 = time.perf_counter()
    extra: dict[str, np.ndarray] | None = None
    try:
        with executor(cfg, mode, jobs, scheduler) as run:
            if adaptive:
                inputs, parts, extra = _adaptive_design(cfg, sizes, batches, ck, run, bar)
            else:
                parts = _fixed_design(inputs, bounds, done, ck, run, bar)
    except BaseException:
        if not ck.has_work():  # nothing finished: leave no checkpoint to trip over
            ck.remove()
        raise
    finally:
        bar.close()
    seconds = time.perf_counter() - t0
    computed = n - resumed_rows

    next_speed, failure, step_time, step_length = (np.concatenate([p[j] for p in parts])
                                                   for j in (1, 2, 3, 4))
    if not np.any(failure == 0):  # a dataset that nothing can be fitted on: say why, keep nothing
        ck.remove()
        reasons = ", ".join(f"{name} {int(np.sum(failure == code))}" for code, name in FAILURE_NAMES.items()
                            if code != 0 and np.any(failure == code))
        raise UserError(f"model: no valid step anywhere in the sampled box ({n} steps: {reasons}); "
                        "the robot does not walk with these references and controls, or sample.speed, "
                        "sample.foot_placement and sample.push_off miss its gait")
    bp, _ = _built(cfg)
    attrs = {"config": config_yaml, "design": sc.design, "seed": int(sc.seed),
             "impulse_scale": float(bp.params.impulse_scale), "tracking": cfg.control.tracking,
             "simulator": cfg.simulation.simulator, "fingerprint": fp, "chunk_size": int(sc.chunk_size),
             "box": json.dumps([list(b) for b in sample_box(sc)])}
    if points_file is not None:
        attrs["points_file"] = str(points_file)
    extra_attrs = None
    if extra is not None:
        from .adaptive import CHOSEN_BY

        extra_attrs = {"chosen_by": {"names": json.dumps({str(k): v for k, v in CHOSEN_BY.items()})}}
    write_samples(data, inputs, next_speed, failure, step_time, step_length, attrs, extra, extra_attrs)
    ck.remove()

    files: list[str] = []
    if plots:
        from ..plots.samples import plot_next_speed, plot_valid_region

        stem = data.name[:-3] if data.name.endswith(".h5") else data.stem
        files.append(str(plot_valid_region(inputs, failure, data.with_name(f"{stem}-valid.png"))))
        files.append(str(plot_next_speed(inputs, next_speed, data.with_name(f"{stem}-next-speed.png"),
                                         push_off=cfg.nominal.push_off)))
    valid = int(np.sum(failure == 0))
    summary = {
        "n": n,
        "valid": valid,
        "failed_by_reason": {name: int(np.sum(failure == code))
                             for code, name in FAILURE_NAMES.items() if code != 0},
        "seconds": seconds,
        "steps_per_second": computed / seconds if computed and seconds > 0 else None,
        "computed": computed,
        "resumed": resumed_rows,
        "backend": mode,
        "jobs": jobs,
        "simulator": cfg.simulation.simulator,
        "file": str(data),
        "design": sc.design,
        "plots": files,
    }
    if extra is not None:
        summary["batches"] = int(extra["batch"].max()) + 1
    return summary
