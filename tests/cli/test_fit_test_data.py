"""`deadbeat fit --test-data FILE`: scoring a fit on samples it never saw (issue: adaptive sampling)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from deadbeat_cli.config import config_from_dict
from deadbeat_cli.io.datasets import read_samples
from deadbeat_cli.learn.sampling import sample_stage
from tests.conftest import PAPER_YAML, run_cli


def _paper(**changes) -> dict:
    d = yaml.safe_load(PAPER_YAML.read_text())
    d["fit"]["restarts"] = 5  # 1 restart can land in a degenerate optimum (length scales ~1e-3)
    for dotted, v in changes.items():
        a, b, *c = dotted.split(".")
        (d[a][b] if c else d[a]).__setitem__(c[0] if c else b, v)
    return d


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    root = tmp_path_factory.mktemp("testdata")
    train = _paper(**{"sample.design": "sobol", "sample.n": 400})
    test = _paper(**{"sample.design": "random", "sample.n": 300, "sample.seed": 11})
    other = _paper(**{"sample.design": "random", "sample.n": 50, "model.torso.mass": 40.0})
    paths = {}
    for name, d in (("train", train), ("test", test), ("other", other)):
        (root / f"{name}.yaml").write_text(yaml.safe_dump(d))
        sample_stage(config_from_dict(d), root / name, plots=False)
        paths[name] = root / name / "samples.h5"
    return root, paths


def _fit(root, paths, config="train", *extra):
    return run_cli("fit", "--config", str(root / f"{config}.yaml"), "--data", str(paths["train"]),
                   "--out", str(root / "fit"), "--no-plots", "--json", *extra)


def test_scores_on_the_separate_file(files):
    root, paths = files
    r = _fit(root, paths, "train", "--test-data", str(paths["test"]))
    assert r.returncode == 0, r.stderr[-2000:]
    d = json.loads(r.stdout)
    td = d["test_data"]
    test = read_samples(paths["test"])
    assert td["n"] == int(test.valid.sum()) > 50 and td["n_samples"] == 300
    assert set(td) >= {"n", "within_2pct", "within_10pct", "rmse", "max_abs_error"}
    assert 0.9 <= td["within_2pct"] <= 1.0 and 0 < td["rmse"] < 0.01
    assert td["max_abs_error"] >= td["rmse"]
    vc = td["valid_classifier"]
    assert 0.85 < vc["accuracy"] <= 1.0 and 0 <= vc["false_valid_rate"] < 0.1
    # the internal split is still scored too
    assert d["affine_gp"]["n"] == d["n_test"] > 0


def test_test_fraction_zero_trains_on_every_row(files, tmp_path):
    root, paths = files
    d = _paper(**{"fit.test_fraction": 0})
    (root / "all.yaml").write_text(yaml.safe_dump(d))
    r = _fit(root, paths, "all", "--test-data", str(paths["test"]))
    assert r.returncode == 0, r.stderr[-2000:]
    s = json.loads(r.stdout)
    n_valid = int(read_samples(paths["train"]).valid.sum())
    assert s["n_test"] == 0 and s["n_train"] == n_valid and s["affine"] == {}
    assert s["test_data"]["n"] > 50 and np.isfinite(s["test_data"]["rmse"])
    r = _fit(root, paths, "all")  # nothing left to score on
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines()[-1].startswith("error: fit.test_fraction: 0")


def test_a_test_file_of_another_robot_is_refused(files):
    root, paths = files
    r = _fit(root, paths, "train", "--test-data", str(paths["other"]))
    assert r.returncode == 2 and r.stdout == "" and "Traceback" not in r.stderr
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith("error: --test-data:") and "another model" in last
