"""Determinism: the same config and seed give the same dataset and the same fit, bit for bit.

Datasets are compared array for array across separate runs and processes, ``--jobs 1`` (in-process)
and ``--jobs 2`` (loky workers), and the dask backend (a local cluster). The reference simulator on
16 rows in chunks of 2 is estimated above ``WORKER_THRESHOLD_S``, so the workers really start (the
JSON's ``backend`` says which executor ran). Fits with the same seed predict identically.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from robustness_checks import BASELINE_N, BASELINE_SEED, assert_no_partial_files

from deadbeat_cli.config import load_config, replace
from deadbeat_cli.io.datasets import read_samples
from deadbeat_cli.io.modelfile import load_step_map
from deadbeat_cli.learn.sampling import WORKER_THRESHOLD_S, _estimated_seconds
from deadbeat_cli.stages import fit_stage
from tests.conftest import run_cli

FIELDS = ("inputs", "next_speed", "valid", "failure", "step_time", "step_length")


def same_dataset(a, b) -> None:
    for k in FIELDS:
        x, y = getattr(a, k), getattr(b, k)
        assert x.dtype == y.dtype and x.shape == y.shape, k
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), k
    for k in ("fingerprint", "config", "design", "seed", "simulator", "box"):
        assert a.attrs[k] == b.attrs[k], k


def test_the_design_is_big_enough_for_workers(narrow_yaml, ref_baseline) -> None:
    cfg = replace(load_config(narrow_yaml), **{"sample.n": BASELINE_N})
    assert _estimated_seconds(cfg, BASELINE_N) >= WORKER_THRESHOLD_S
    s = ref_baseline[0]
    assert s.n == BASELINE_N and 0 < int(s.valid.sum()) < s.n  # both outcomes are compared


@pytest.mark.parametrize("jobs, backend, expected", [
    (1, "loky", "in-process"),
    (2, "loky", "loky"),
    (2, "dask", "dask"),
], ids=["jobs1", "loky-jobs2", "dask-jobs2"])
def test_same_seed_same_dataset(tmp_path, narrow_yaml, ref_baseline, jobs, backend, expected) -> None:
    if backend == "dask":
        pytest.importorskip("distributed")
    out = tmp_path / "out"
    r = run_cli("sample", "-c", str(narrow_yaml), "--n", str(BASELINE_N), "--seed", str(BASELINE_SEED),
                "--jobs", str(jobs), "--backend", backend, "--out", str(out), "--no-plots", "--json",
                timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    summary = json.loads(r.stdout)
    assert summary["backend"] == expected and summary["jobs"] == jobs
    assert summary["valid"] == ref_baseline[1]["valid"]
    same_dataset(read_samples(out / "samples.h5"), ref_baseline[0])
    assert_no_partial_files(out)


def test_other_seed_other_dataset(ref_baseline, narrow_yaml) -> None:
    """Control for the above: the seed does reach the design."""
    from deadbeat_cli.learn.designs import make_design

    cfg = replace(load_config(narrow_yaml), **{"sample.n": BASELINE_N, "sample.seed": BASELINE_SEED + 1})
    assert not np.array_equal(make_design(cfg.sample), ref_baseline[0].inputs)


# ------------------------------------------------------------------------------------ fit
GRID = np.array([[s, a, p] for s in np.linspace(-1.45, -0.75, 5) for a in np.linspace(0.25, 0.55, 4)
                 for p in np.linspace(0.05, 0.95, 4)])


def _predict(model_file):
    model, _ = load_step_map(model_file)
    pred = model.predict(GRID, warn=False)
    fast = np.array([model.mean(*x) for x in GRID[:8]])
    return pred.mean, pred.std, pred.affine, fast


def _fit(cfg, out, data):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fit_stage(cfg, out, data=data, plots=False)


def test_fit_same_seed_same_predictions(tmp_path, small_model) -> None:
    cfg_file = tmp_path / "fit.yaml"
    cfg_file.write_text("fit:\n  restarts: 2\n  seed: 3\n")  # random restarts: the seed matters
    cfg = load_config(cfg_file)
    data = small_model / "samples.h5"
    a = _fit(cfg, tmp_path / "a", data)
    b = _fit(cfg, tmp_path / "b", data)
    assert a["kernel"] == b["kernel"] and a["affine_gp"] == b["affine_gp"]
    r = run_cli("fit", "-c", str(cfg_file), "--data", str(data), "--out", str(tmp_path / "c"),
                "--no-plots", "--json", timeout=300)  # and in another process
    assert r.returncode == 0, r.stderr[-2000:]
    c = json.loads(r.stdout)
    assert c["kernel"] == a["kernel"] and c["affine_gp"] == a["affine_gp"]
    pa, pb, pc = (_predict(tmp_path / k / "model.joblib") for k in "abc")
    for x, y, z in zip(pa, pb, pc, strict=True):
        assert np.array_equal(x, y) and np.array_equal(x, z)

    other = _fit(replace(cfg, **{"fit.seed": 4}), tmp_path / "d", data)  # control: the seed is used
    assert not np.array_equal(_predict(tmp_path / "d" / "model.joblib")[0], pa[0]) or \
        other["affine_gp"] != a["affine_gp"]
