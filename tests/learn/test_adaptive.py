"""The adaptive design (learn/adaptive.py): the criterion's exact covariance downdate, the file's
provenance columns, interrupt and resume with the same choices, refusals."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from sklearn.gaussian_process import GaussianProcessRegressor

from deadbeat_cli.config import config_from_dict
from deadbeat_cli.errors import UserError
from deadbeat_cli.io.datasets import read_samples
from deadbeat_cli.learn import sampling
from deadbeat_cli.learn.adaptive import (
    BOUNDARY,
    CHOSEN_BY,
    SEED,
    VARIANCE,
    batch_sizes,
    variance_picks,
)
from deadbeat_cli.learn.fitting import fit_step_map
from deadbeat_cli.learn.gp import Box
from deadbeat_cli.learn.sampling import checkpoint_path, sample_stage
from tests.conftest import PAPER_YAML, run_cli

SMALL = {"sample.design": "adaptive", "sample.budget": 72, "sample.seed_points": 32,
         "sample.batch_size": 16, "sample.candidates": 256, "fit.restarts": 2}


def _cfg(**changes):
    d = yaml.safe_load(PAPER_YAML.read_text())
    for dotted, v in {**SMALL, **changes}.items():
        a, b = dotted.split(".")
        d[a][b] = v
    return d


def test_batch_sizes_fill_the_budget() -> None:
    assert batch_sizes(200, 32, 16) == [32] + [16] * 10 + [8]
    assert batch_sizes(32, 32, 16) == [32]
    assert sum(batch_sizes(1000, 24, 7)) == 1000


def test_each_pick_downdates_the_covariance_to_the_refitted_posterior() -> None:
    """The greedy criterion's rank-one downdate equals the posterior of the same GP (kernel fixed)
    refitted with the picked point added: the posterior variance does not depend on its value."""
    rng = np.random.default_rng(3)
    box = Box(np.array([-1.5, 0.2, 0.0]), np.array([-0.7, 0.6, 1.0]))
    X = box.low + rng.random((40, 3)) * (box.high - box.low)
    y = -1.0 + 0.3 * X[:, 0] + 0.2 * np.sin(4 * X[:, 1]) - 0.1 * X[:, 2] ** 2
    model = fit_step_map(X, y, box, restarts=0, target="speed")
    C = box.low + rng.random((60, 3)) * (box.high - box.low)
    p = rng.uniform(0.2, 1.0, len(C))
    picks, values = variance_picks(model, C, p, 2, speed_floor=0.35)
    assert len(set(picks)) == 2 and values[0] > 0

    gpr = model.gp.gpr_
    kern = gpr.kernel_

    def latent_var(Xtrain: np.ndarray) -> np.ndarray:
        g = GaussianProcessRegressor(kernel=kern, optimizer=None, normalize_y=False)
        g.fit(Xtrain, np.zeros(len(Xtrain)))
        _, cov = g.predict(box.scale(C), return_cov=True)
        return np.diag(cov) - kern.k2.noise_level  # predict adds the white-noise term

    y_std = float(np.ravel(gpr._y_train_std)[0])
    base = latent_var(gpr.X_train_)
    # the first pick maximises P(x) * sum_c P(c) s_c^2 cov(c, x)^2 / var(x), brute force
    _, cov = GaussianProcessRegressor(kernel=kern, optimizer=None).fit(
        gpr.X_train_, np.zeros(len(gpr.X_train_))).predict(box.scale(C), return_cov=True)
    cov -= np.eye(len(C)) * kern.k2.noise_level
    brute = p**2 * ((p * y_std**2) @ (cov * cov)) / np.diag(cov)
    assert picks[0] == int(np.argmax(brute))
    np.testing.assert_allclose(values[0], brute.max(), rtol=1e-6)
    # the second pick is the maximiser after conditioning on the first
    after = latent_var(np.vstack([gpr.X_train_, box.scale(C[picks[:1]])]))
    assert np.all(after <= base + 1e-9) and after[picks[0]] < 1e-6 * base[picks[0]]
    g = GaussianProcessRegressor(kernel=kern, optimizer=None).fit(
        np.vstack([gpr.X_train_, box.scale(C[picks[:1]])]), np.zeros(len(gpr.X_train_) + 1))
    _, cov1 = g.predict(box.scale(C), return_cov=True)
    cov1 -= np.eye(len(C)) * kern.k2.noise_level
    brute1 = p**2 * ((p * y_std**2) @ (cov1 * cov1)) / np.maximum(np.diag(cov1), 1e-300)
    brute1[picks[0]] = -np.inf
    assert picks[1] == int(np.argmax(brute1))


@pytest.fixture(scope="module")
def adaptive_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("adaptive")
    d = _cfg()
    sample_stage(config_from_dict(d), root, plots=False)
    return d, read_samples(root / "samples.h5")


def test_the_file_records_each_rows_batch_and_criterion(adaptive_run) -> None:
    d, s = adaptive_run
    assert s.n == 72 and s.attrs["design"] == "adaptive"
    batch, crit, by = s.extra["batch"], s.extra["criterion"], s.extra["chosen_by"]
    np.testing.assert_array_equal(batch, np.repeat([0, 1, 2, 3], [32, 16, 16, 8]))
    assert np.all(by[:32] == SEED) and np.all(np.isnan(crit[:32]))
    later = by[32:]
    assert set(later.tolist()) == {VARIANCE, BOUNDARY}
    assert np.all(np.isfinite(crit[32:])) and np.all(crit[32:] > 0)
    assert np.sum(by[32:48] == BOUNDARY) == 4  # sample.boundary_fraction 0.25 of 16
    assert np.all((s.inputs >= [-1.5, 0.2, 0.0]) & (s.inputs <= [-0.7, 0.6, 1.0]))
    # the adaptive rows fail less often than the space-filling seed does
    assert np.mean(~s.valid[32:]) < np.mean(~s.valid[:32])


def test_interrupted_run_resumes_with_the_same_choices(adaptive_run, tmp_path, monkeypatch) -> None:
    d, full = adaptive_run
    real = sampling.Checkpoint.write_batch
    calls = []

    def write_then_stop(self, batch, result):
        real(self, batch, result)
        calls.append(result[0])
        if len(calls) == 2:
            raise KeyboardInterrupt

    monkeypatch.setattr(sampling.Checkpoint, "write_batch", write_then_stop)
    cfg = config_from_dict(d)
    with pytest.raises(KeyboardInterrupt):
        sample_stage(cfg, tmp_path, plots=False)
    ck = checkpoint_path(tmp_path / "samples.h5")
    assert sorted(p.name for p in ck.glob("batch-*.npz")) == ["batch-000000.npz", "batch-000001.npz"]
    monkeypatch.setattr(sampling.Checkpoint, "write_batch", real)
    with pytest.raises(UserError, match="--resume"):
        sample_stage(cfg, tmp_path, plots=False)
    s = sample_stage(cfg, tmp_path, plots=False, resume=True)
    assert s["resumed"] == 48 and s["computed"] == 24
    got = read_samples(tmp_path / "samples.h5")
    np.testing.assert_array_equal(got.inputs, full.inputs)
    np.testing.assert_array_equal(got.failure, full.failure)
    for k in ("batch", "criterion", "chosen_by"):
        np.testing.assert_array_equal(got.extra[k], full.extra[k])
    assert json.loads(read_samples(tmp_path / "samples.h5").attrs["box"]) == [[-1.5, -0.7], [0.2, 0.6],
                                                                              [0.0, 1.0]]
    assert not ck.exists()


def test_chosen_by_names_are_stored(adaptive_run, tmp_path) -> None:
    import h5py

    d, _ = adaptive_run
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(_cfg(**{"sample.budget": 40})))
    r = run_cli("sample", "-c", str(tmp_path / "c.yaml"), "-o", str(tmp_path), "--no-plots", "--json")
    assert r.returncode == 0, r.stderr[-2000:]
    assert json.loads(r.stdout)["batches"] == 2
    with h5py.File(tmp_path / "samples.h5") as f:
        names = json.loads(f["chosen_by"].attrs["names"])
    assert {int(k): v for k, v in names.items()} == CHOSEN_BY


@pytest.mark.parametrize("args, needle", [
    (("--budget", "20"), "--budget (sample.budget): 20 is out of range; allowed: >= sample.seed_points (32)"),
    (("--design", "adaptive", "--points", "x.csv"), "--points needs --design points"),
    (("--budget", "100", "--design", "grid"), "--budget needs --design adaptive"),
])
def test_bad_adaptive_input_is_one_line_and_exit_2(tmp_path, args, needle) -> None:
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(_cfg()))
    r = run_cli("sample", "-c", str(tmp_path / "c.yaml"), "-o", str(tmp_path), "--no-plots", *args)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], r.stderr
    assert not (tmp_path / "samples.h5").exists()
    assert not checkpoint_path(tmp_path / "samples.h5").exists()


@pytest.mark.parametrize("design", ["adaptive", "sobol"])
def test_resume_with_every_row_done_runs_nothing(tmp_path, monkeypatch, design) -> None:
    """Killed after the last batch or chunk was kept but before the file was written: the resumed
    run computes nothing and starts no workers, whatever --jobs says."""
    cfg = config_from_dict(_cfg(**{"sample.design": design, "sample.n": 40, "sample.budget": 40}))
    real = sampling.write_samples

    def stop(*args, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(sampling, "write_samples", stop)
    with pytest.raises(KeyboardInterrupt):
        sample_stage(cfg, tmp_path, plots=False)
    assert checkpoint_path(tmp_path / "samples.h5").exists()
    monkeypatch.setattr(sampling, "write_samples", real)
    s = sample_stage(cfg, tmp_path, plots=False, resume=True, jobs=2)
    assert s["backend"] == "none" and s["computed"] == 0 and s["resumed"] == 40
    assert read_samples(tmp_path / "samples.h5").n == 40


def test_margins_need_the_fast_simulator(tmp_path) -> None:
    """The default valid-region model reads each step's margins from the compiled simulator; on
    the reference one it says so and how to choose the pass/fail model instead."""
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(_cfg(**{"simulation.simulator": "reference"})))
    r = run_cli("sample", "-c", str(tmp_path / "c.yaml"), "-o", str(tmp_path), "--no-plots")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip() == ("error: sample.valid_region: margins reads each step's margins from "
                                "the fast simulator without torque limits; set "
                                "sample.valid_region: svm"), r.stderr
    assert not (tmp_path / "samples.h5").exists()
