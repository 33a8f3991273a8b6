"""``deadbeat sample`` (paper 4.2): exact points, kill and resume, Dask = loky, refusals, bad files."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from deadbeat_cli.config import load_config, replace
from deadbeat_cli.errors import DataFileError, UserError
from deadbeat_cli.io.datasets import SAMPLES_FORMAT, read_samples, write_samples
from deadbeat_cli.learn.sampling import Checkpoint, checkpoint_path, fingerprint, sample_stage
from deadbeat_cli.sim.batch import evaluate_points
from deadbeat_cli.sim.build import build

ROOT = Path(__file__).resolve().parents[2]
FIELDS = ("inputs", "next_speed", "valid", "failure", "step_time", "step_length")


def cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "deadbeat_cli.cli", "sample", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


def same(a, b) -> None:
    for k in FIELDS:
        x, y = getattr(a, k), getattr(b, k)
        assert x.dtype == y.dtype and np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), k


@pytest.fixture(scope="module")
def tiny_yaml(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("cfg") / "tiny.yaml"
    # the reference simulator: slow enough per step for worker processes and a kill part-way
    p.write_text("sample:\n  chunk_size: 2\n  design: random\nsimulation:\n  simulator: reference\n")
    return p


def _cfg(path: Path, **over):
    return replace(load_config(path), **over)


def test_points_design_exact_rows_in_order(tmp_path, tiny_yaml) -> None:
    rows = [[-1.0928, 0.375, 0.18], [-0.8, 0.55, 0.0], [-1.0928, 0.375, 0.18], [-1.3, 0.3, 0.6],
            [-2.5, 0.7, 2.0]]  # a repeat and a point outside the box are kept as given
    csv = tmp_path / "pts.csv"
    csv.write_text("mid_stance_speed,foot_placement,push_off\n"
                   + "".join(",".join(repr(v) for v in r) + "\n" for r in rows))
    r = cli("-c", str(tiny_yaml), "--points", str(csv), "--out", str(tmp_path), "--json", "--no-plots")
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["design"] == "points" and summary["n"] == 5
    s = read_samples(tmp_path / "samples.h5")
    np.testing.assert_array_equal(s.inputs, rows)
    bp, st = build(load_config(tiny_yaml))
    ref = evaluate_points(bp, st, np.array(rows[:2]))
    np.testing.assert_array_equal(s.next_speed[:2], ref.next_speed)
    np.testing.assert_array_equal(s.failure[:2], ref.failure)
    assert s.valid[0] and s.next_speed[0] == s.next_speed[2]
    assert summary["valid"] == int(s.valid.sum())
    assert summary["valid"] + sum(summary["failed_by_reason"].values()) == 5
    assert s.attrs["format"] == SAMPLES_FORMAT and s.attrs["design"] == "points"
    assert abs(s.attrs["impulse_scale"] - bp.params.impulse_scale) < 1e-12
    assert "chunk_size: 2" in s.attrs["config"]
    assert not checkpoint_path(tmp_path / "samples.h5").exists()

    bad = cli("-c", str(tiny_yaml), "--design", "points", "--out", str(tmp_path / "x"))
    assert bad.returncode == 2 and "--points" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1


def test_kill_resume_equals_uninterrupted(tmp_path, tiny_yaml) -> None:
    """Killed after 3 of 8 chunks, refused without --resume or with another seed, resumed: equal to
    an uninterrupted run on loky workers. More kill points on 40 rows: bench/resume.py."""
    out = tmp_path / "run"
    data = out / "samples.h5"
    ck = checkpoint_path(data)
    n, chunks = 16, 8  # chunk_size 2; the reference simulator, ~0.3 s a step
    args = ["-c", str(tiny_yaml), "--n", str(n), "--seed", "7", "--jobs", "1", "--out", str(out),
            "--no-plots"]
    proc = subprocess.Popen([sys.executable, "-m", "deadbeat_cli.cli", "sample", *args], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while len(list(ck.glob("chunk-*.npz"))) < 3:
            assert proc.poll() is None, "sampling finished before it could be killed"
            assert time.monotonic() < deadline
            time.sleep(0.05)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert not data.exists()
    n_done = len(list(ck.glob("chunk-*.npz")))
    assert 3 <= n_done < chunks

    again = cli(*args)
    assert again.returncode == 2 and "--resume" in again.stderr and "--force" in again.stderr
    other = cli(*args[:-1], "--seed", "8", "--resume")
    assert other.returncode == 2 and "different config or design" in other.stderr

    r = cli(*args, "--resume", "--json")
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["resumed"] >= 2 * n_done and summary["computed"] == n - summary["resumed"]
    assert not ck.exists()

    full = sample_stage(_cfg(tiny_yaml, **{"sample.n": n, "sample.seed": 7}), tmp_path / "full",
                        plots=False, jobs=2)  # loky workers: also checks loky == in-process
    assert full["backend"] == "loky"
    assert full["n"] == n and full["valid"] == summary["valid"]
    same(read_samples(data), read_samples(tmp_path / "full" / "samples.h5"))


@pytest.fixture(scope="module")
def loky_result(tmp_path_factory, tiny_yaml):
    out = tmp_path_factory.mktemp("loky")
    s = sample_stage(_cfg(tiny_yaml, **{"sample.n": 12, "sample.seed": 1}), out, jobs=2, plots=False)
    assert s["backend"] == "loky"
    return read_samples(out / "samples.h5")


def test_dask_local_cluster_equals_loky(tmp_path, tiny_yaml, loky_result) -> None:
    pytest.importorskip("distributed")
    s = sample_stage(_cfg(tiny_yaml, **{"sample.n": 12, "sample.seed": 1}), tmp_path, jobs=2,
                     backend="dask", plots=False)
    assert s["backend"] == "dask"
    same(read_samples(tmp_path / "samples.h5"), loky_result)


def test_dask_scheduler_cli_equals_loky(tmp_path, tiny_yaml, loky_result) -> None:
    distributed = pytest.importorskip("distributed")
    import logging

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None, silence_logs=logging.ERROR) as cluster:
        r = cli("-c", str(tiny_yaml), "--n", "12", "--seed", "1", "--backend", "dask", "--scheduler",
                cluster.scheduler_address, "--out", str(tmp_path), "--json")
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["backend"] == "dask" and len(summary["plots"]) == 2
    assert all(Path(p).is_file() for p in summary["plots"])
    same(read_samples(tmp_path / "samples.h5"), loky_result)


def test_force_and_refusals(tmp_path, tiny_yaml) -> None:
    cfg = _cfg(tiny_yaml, **{"sample.n": 2})
    sample_stage(cfg, tmp_path, plots=False)
    data = tmp_path / "samples.h5"
    before = data.read_bytes()
    with pytest.raises(UserError, match=r"samples\.h5 already exists.*--force"):
        sample_stage(cfg, tmp_path, plots=False)
    assert data.read_bytes() == before
    s = sample_stage(cfg, tmp_path, plots=False, force=True)
    assert s["n"] == 2 and s["backend"] == "in-process"

    r = cli("-c", str(tiny_yaml), "--n", "2", "--out", str(tmp_path), "--no-plots")
    assert r.returncode == 2 and "--force" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = cli("-c", str(tiny_yaml), "--n", "2", "--out", str(tmp_path), "--no-plots", "--data",
            str(tmp_path / "other.h5"), "--json")
    assert r.returncode == 0 and json.loads(r.stdout)["file"] == str(tmp_path / "other.h5")

    for kw, match in [({"jobs": 0}, "--jobs"), ({"backend": "spark"}, "--backend"),
                      ({"scheduler": "tcp://127.0.0.1:1"}, "--scheduler needs --backend dask"),
                      ({"points_file": tmp_path / "p.csv"}, "--points needs --design points")]:
        with pytest.raises(UserError, match=match):
            sample_stage(cfg, tmp_path / "new", **kw)

    # a stale checkpoint blocks a fresh run until --resume or --force
    cfg3 = _cfg(tiny_yaml, **{"sample.n": 3})
    ck = checkpoint_path(tmp_path / "c" / "samples.h5")
    Checkpoint.create(ck, {"format": "deadbeat-samples-checkpoint", "fingerprint": "0" * 64})
    with pytest.raises(UserError, match="--resume.*--force"):
        sample_stage(cfg3, tmp_path / "c", plots=False)
    with pytest.raises(UserError, match="different config"):
        sample_stage(cfg3, tmp_path / "c", plots=False, resume=True)
    assert sample_stage(cfg3, tmp_path / "c", plots=False, force=True)["n"] == 3
    assert not ck.exists()


def test_checkpoint_drops_damaged_chunks(tmp_path, tiny_yaml) -> None:
    x = np.array([[-1.0, 0.3, 0.1], [-1.1, 0.4, 0.2], [-1.2, 0.5, 0.3]])
    fp = fingerprint("cfg", x)
    ck = Checkpoint.create(tmp_path / "s.h5.partial", {"format": "deadbeat-samples-checkpoint",
                                                      "fingerprint": fp})
    bounds = [(0, 2), (2, 3)]
    ck.write((0, np.array([-1.0, np.nan]), np.array([0, 1]), np.ones(2), np.ones(2)), x[:2])
    ck.write((1, np.array([-1.2]), np.array([0]), np.ones(1), np.ones(1)), x[2:])
    assert sorted(ck.load(x, bounds)) == [0, 1]
    ck.chunk_file(1).write_bytes(ck.chunk_file(1).read_bytes()[:40])  # truncated
    (ck.folder / ".chunk-000002.npz.abc.tmp.npz").write_bytes(b"junk")  # a write cut by a kill
    done = ck.load(x, bounds)
    assert sorted(done) == [0] and not ck.chunk_file(1).exists()
    assert not list(ck.folder.glob(".*.tmp.npz"))
    assert sorted(ck.load(x + 1.0, bounds)) == []  # other inputs: stale


def _good_file(path: Path, n: int = 500) -> Path:
    rng = np.random.default_rng(0)
    fail = rng.integers(0, 3, n)
    nxt = np.where(fail == 0, rng.normal(size=n), np.nan)
    return write_samples(path, rng.normal(size=(n, 3)), nxt, fail, rng.random(n), rng.random(n),
                         {"design": "random", "seed": 0})


def test_read_samples_roundtrip_and_bad_files(tmp_path) -> None:
    good = _good_file(tmp_path / "good.h5")
    s = read_samples(good)
    assert s.n == 500 and s.inputs.shape == (500, 3) and s.valid.dtype == bool
    assert np.array_equal(s.valid, s.failure == 0) and np.all(np.isnan(s.next_speed[~s.valid]))
    assert s.failure_names[0] == "ok" and s.attrs["design"] == "random"

    raw = good.read_bytes()
    (tmp_path / "trunc.h5").write_bytes(raw[: len(raw) // 2])
    with h5py.File(good, "r") as f:
        off = f["next_speed"].id.get_chunk_info(0).byte_offset
    bad = bytearray(raw)
    bad[off + 20: off + 60] = bytes(40)
    (tmp_path / "corrupt.h5").write_bytes(bytes(bad))
    (tmp_path / "text.h5").write_text("hello\n")
    with h5py.File(tmp_path / "foreign.h5", "w") as f:
        f["inputs"] = np.zeros((3, 3))
    shutil.copy(good, tmp_path / "shape.h5")
    with h5py.File(tmp_path / "shape.h5", "a") as f:
        del f["step_time"]
        f["step_time"] = np.zeros(7)
    shutil.copy(good, tmp_path / "partial.h5")
    with h5py.File(tmp_path / "partial.h5", "a") as f:
        del f["failure"]
    for name, match in [("missing.h5", "not found"), ("trunc.h5", "truncated or corrupted"),
                        ("corrupt.h5", "truncated or corrupted"), ("text.h5", "truncated or corrupted"),
                        ("foreign.h5", "not a deadbeat samples file"), ("shape.h5", "step_time has shape"),
                        ("partial.h5", "missing dataset.*failure")]:
        with pytest.raises(DataFileError, match=match):
            read_samples(tmp_path / name)
