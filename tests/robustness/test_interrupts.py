"""Interrupted work: SIGINT or SIGKILL part-way through sample, fit and scenario.

Every target is either the previous complete file or absent, never partial. After SIGINT nothing
temporary is left behind (exit 130, one "interrupted" line). After SIGKILL the process cannot clean
up, so a leftover ``.NAME.XXXXXXXX.tmp.SUFFIX`` file (io.atomic's temporary name) is acceptable, but
the real target must be absent or complete. ``sample --resume`` after an interruption reuses every
finished chunk and gives the same dataset as an uninterrupted run.

Signals go to the command's own process only (not its group), as a terminal's Ctrl-C would not be
for the loky workers: the command must stop its workers itself.
"""

from __future__ import annotations

import json
import re
import signal
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from robustness_checks import (
    BASELINE_N,
    BASELINE_SEED,
    assert_complete,
    assert_no_partial_files,
    assert_one_line_error,
    children,
    popen_cli,
    reap,
    stop,
    tmp_leftovers,
    wait_for,
)

from deadbeat_cli.config import replace
from deadbeat_cli.io.datasets import read_samples
from deadbeat_cli.learn.sampling import checkpoint_path
from tests.conftest import run_cli

FIELDS = ("inputs", "next_speed", "valid", "failure", "step_time", "step_length")
ATOMIC_TMP = re.compile(r"^\.(?P<target>.+)\.[0-9a-f]{8}\.tmp(\.\w+)?$")


def same_dataset(a, b) -> None:
    for k in FIELDS:
        x, y = getattr(a, k), getattr(b, k)
        assert x.dtype == y.dtype and np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), k


def assert_only_atomic_leftovers(folder: Path) -> list[Path]:
    """After SIGKILL: any temporary file must be an io.atomic temporary (documented as acceptable)."""
    left = tmp_leftovers(folder)
    for p in left:
        if p.is_dir():  # a checkpoint folder being created: .samples.h5.partial.XXXX.tmp
            assert p.name.startswith(".") and ".partial." in p.name, p
        else:
            assert ATOMIC_TMP.match(p.name) or p.name.startswith(".chunk-"), p
    return left


# ------------------------------------------------------------------------------------ sample
def assert_stopped_cleanly(sig: int, rc: int, err: Path, out: Path) -> None:
    """SIGINT: exit 130, "interrupted", no traceback, no temporary file. SIGKILL: at most io.atomic's
    hidden temporaries are left; every real file is complete."""
    if sig == signal.SIGINT:
        assert rc == 130
        text = err.read_text()
        assert "Traceback" not in text and "interrupted" in text
        assert_no_partial_files(out)
    else:
        assert_only_atomic_leftovers(out)
        assert_no_partial_files(out, allow_tmp=True)


def _sample_args(cfg: Path, out: Path, jobs: int) -> list[str]:
    return ["sample", "-c", str(cfg), "--n", str(BASELINE_N), "--seed", str(BASELINE_SEED), "--jobs",
            str(jobs), "--out", str(out), "--no-plots"]


def test_sigint_during_sample_keeps_finished_chunks_and_resume_equals_uninterrupted(
        tmp_path, narrow_yaml, ref_baseline) -> None:
    out = tmp_path / "run"
    data, ck = out / "samples.h5", checkpoint_path(out / "samples.h5")
    args = _sample_args(narrow_yaml, out, jobs=2)  # loky workers: the interrupt must stop them too
    proc = popen_cli(*args, stderr_file=tmp_path / "stderr.txt")
    try:
        wait_for(proc, lambda: len(list(ck.glob("chunk-*.npz"))) >= 2, what="two finished chunks")
        workers = children(proc.pid)
    finally:
        rc = stop(proc, signal.SIGINT)
    stderr = (tmp_path / "stderr.txt").read_text()
    assert rc == 130, stderr[-2000:]
    assert "Traceback" not in stderr and "interrupted" in stderr
    assert not reap(workers), "worker processes outlived the interrupted command"
    assert not data.exists()
    assert tmp_leftovers(out) == []
    kept = sorted(ck.glob("chunk-*.npz"))
    assert 2 <= len(kept) < BASELINE_N // 2
    assert_no_partial_files(out)  # every chunk file loads fully

    r = run_cli(*args, "--resume", "--json", timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    s = json.loads(r.stdout)
    assert s["resumed"] == 2 * len(kept), "finished chunks were recomputed (or lost)"
    assert s["computed"] == BASELINE_N - s["resumed"]
    same_dataset(read_samples(data), ref_baseline[0])
    assert not ck.exists()
    assert_no_partial_files(out)


def test_sigkill_during_sample_leaves_no_target_and_resumes(tmp_path, narrow_yaml, ref_baseline) -> None:
    out = tmp_path / "run"
    data, ck = out / "samples.h5", checkpoint_path(out / "samples.h5")
    args = _sample_args(narrow_yaml, out, jobs=1)
    proc = popen_cli(*args, stderr_file=tmp_path / "stderr.txt")
    try:
        wait_for(proc, lambda: len(list(ck.glob("chunk-*.npz"))) >= 1, what="a finished chunk")
    finally:
        stop(proc, signal.SIGKILL)
    assert not data.exists()  # the dataset is only ever renamed into place whole
    assert_only_atomic_leftovers(out)
    assert_no_partial_files(out, allow_tmp=True)

    r = run_cli(*args, timeout=120)  # a plain re-run does not silently discard or reuse the work
    assert_one_line_error(r, 2, "--resume", "--force")
    r = run_cli(*args, "--resume", "--json", timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert json.loads(r.stdout)["resumed"] >= 2
    same_dataset(read_samples(data), ref_baseline[0])
    assert not ck.exists()
    # a chunk's temporary file from the kill is removed by the resume; an HDF5 one would remain
    assert all(ATOMIC_TMP.match(p.name) for p in tmp_leftovers(out))


# ------------------------------------------------------------------------------------ fit
@pytest.fixture(scope="module")
def slow_fit_data(tmp_path_factory) -> Path:
    """sobol 2000 (fast simulator, < 1 s): fitting its ~860 valid rows with 10 restarts takes minutes."""
    from deadbeat_cli.config import Config
    from deadbeat_cli.learn.sampling import sample_stage

    out = tmp_path_factory.mktemp("slowfit")
    cfg = replace(Config(), **{"sample.design": "sobol", "sample.n": 2000})
    sample_stage(cfg, out, plots=False)
    return out / "samples.h5"


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"])
def test_signal_during_fit_keeps_previous_model(tmp_path, slow_fit_data, small_model, sig) -> None:
    out = tmp_path / "out"
    out.mkdir()
    previous = (small_model / "model.joblib").read_bytes()
    (out / "model.joblib").write_bytes(previous)
    cfg = tmp_path / "c.yaml"
    cfg.write_text("fit:\n  restarts: 10\n")
    err = tmp_path / "stderr.txt"
    proc = popen_cli("fit", "-c", str(cfg), "--data", str(slow_fit_data), "--out", str(out),
                     stderr_file=err)
    try:
        wait_for(proc, lambda: "fitting affine + GP" in err.read_text(), what="the fit to start")
        time.sleep(1.0)  # inside the GP's optimiser restarts
        assert proc.poll() is None, "the fit finished before it could be interrupted"
    finally:
        rc = stop(proc, sig)
    assert (out / "model.joblib").read_bytes() == previous, "the previous model was replaced or damaged"
    assert_complete(out / "model.joblib")
    assert_stopped_cleanly(sig, rc, err, out)
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == ["model.joblib"]


# ------------------------------------------------------------------------------------ scenario
def _tiny_gif(path: Path) -> bytes:
    frames = [Image.new("P", (8, 8), c) for c in (0, 1)]
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=100)
    return path.read_bytes()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"])
def test_signal_during_scenario_plots(tmp_path, small_model, fit_yaml, sig) -> None:
    out = tmp_path / "out"
    folder = out / "scenario-perturbation"
    folder.mkdir(parents=True)
    previous_gif = _tiny_gif(folder / "walk.gif")  # "the previous run's" animation
    err = tmp_path / "stderr.txt"
    proc = popen_cli("scenario", "perturbation", "-c", str(fit_yaml), "--model",
                     str(small_model / "model.joblib"), "--out", str(out), stderr_file=err)
    try:
        # steps.csv, then figure.png, then the GIF (several seconds): stop it while the GIF is made
        wait_for(proc, lambda: (folder / "figure.png").exists(), what="the scenario figure")
    finally:
        rc = stop(proc, sig)
    gif = folder / "walk.gif"
    assert gif.exists()
    if gif.read_bytes() != previous_gif:
        assert_complete(gif)  # it finished just in time: then it is the whole new animation
    for name in ("steps.csv", "figure.png"):
        assert_complete(folder / name)
    rows = (folder / "steps.csv").read_text().splitlines()
    assert rows[0].startswith("run,step,") and len(rows) >= 2
    assert_stopped_cleanly(sig, rc, err, out)


def test_interrupted_files_never_match_real_names(tmp_path) -> None:
    """The temporary name of io.atomic is hidden and never ends like the target (readers skip it)."""
    from deadbeat_cli.io.atomic import atomic_path

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(KeyboardInterrupt), atomic_path(tmp_path / "samples.h5") as tmp:
            assert ATOMIC_TMP.match(tmp.name) and tmp.name.startswith(".samples.h5.")
            assert tmp.parent == tmp_path and not tmp.name.endswith("samples.h5")
            tmp.write_bytes(b"half")
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


@pytest.mark.xfail(strict=True, reason="BUG: after SIGKILL of `sample --jobs 2` the loky workers and "
                   "resource trackers are orphaned and stay alive (idle) for loky's 300 s idle timeout")
def test_sigkill_during_parallel_sample_leaves_no_workers_behind(tmp_path, narrow_yaml) -> None:
    out = tmp_path / "run"
    ck = checkpoint_path(out / "samples.h5")
    proc = popen_cli(*_sample_args(narrow_yaml, out, jobs=2), stderr_file=tmp_path / "stderr.txt")
    try:
        wait_for(proc, lambda: len(list(ck.glob("chunk-*.npz"))) >= 2, what="two finished chunks")
        workers = children(proc.pid)
    finally:
        stop(proc, signal.SIGKILL)
    assert workers
    stray = reap(workers, timeout=6)  # (then kills, by pid, whatever is still running)
    assert not stray, f"{len(stray)} worker processes outlived the killed command"


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")  # the dropped interrupt
def test_a_ctrl_c_that_python_swallows_in_a_finalizer_still_interrupts_the_command() -> None:
    """A SIGINT whose KeyboardInterrupt is raised inside a finalizer is dropped by Python ("Exception
    ignored in ..."; seen in matplotlib's transforms while a scenario animates, and the command then
    exited 0): the command still ends as interrupted, exit 130."""
    import os

    import typer

    from deadbeat_cli.cli import _run

    class Dropped:
        def __del__(self):
            os.kill(os.getpid(), signal.SIGINT)

    finished = []

    def body() -> dict:
        Dropped()  # made and finalized at once: the KeyboardInterrupt is raised, and ignored, there
        finished.append(True)
        return {}

    with pytest.raises(typer.Exit) as stopped:
        _run(body, as_json=False)
    assert finished == [True]  # the body did run on past the swallowed interrupt
    assert stopped.value.exit_code == 130
