"""The control-affine fit, the GP error model, and model files (paper 3.4, eq. 11)."""

from __future__ import annotations

import numpy as np
import pytest

from deadbeat_cli.errors import DataFileError
from deadbeat_cli.io.modelfile import MAGIC, load_step_map, read_model_file, write_model_file
from deadbeat_cli.learn.affine import ControlAffineModel
from deadbeat_cli.learn.fitting import accuracy, fit_and_score, fit_step_map, split_indices
from deadbeat_cli.learn.gp import Box

BOX = Box(low=np.array([-1.5, 0.2, 0.0]), high=np.array([-0.7, 0.6, 1.0]))


def _inputs(n: int, seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return BOX.low + rng.random((n, 3)) * (BOX.high - BOX.low)


def test_affine_recovers_known_coefficients():
    coef = np.array([0.3, 1.2, -0.4, 0.9, -0.5, 0.25, -1.1, 0.7, -0.2])
    X = _inputs(60)
    s, a, p = X.T
    y = (coef[0] + coef[1] * s + coef[2] * s**2 + (coef[3] + coef[4] * s + coef[5] * s**2) * a
         + (coef[6] + coef[7] * s + coef[8] * s**2) * p)
    m = ControlAffineModel().fit(X, y)
    np.testing.assert_allclose(m.coef_, coef, atol=1e-10)
    np.testing.assert_allclose(m.f(s) + m.g1(s) * a + m.g2(s) * p, y, atol=1e-10)
    np.testing.assert_allclose(m.predict(X), y, atol=1e-10)


def _smooth_map(X: np.ndarray) -> np.ndarray:
    s, a, p = X.T
    return -0.4 + 0.8 * s + 1.5 * a - 0.6 * p + 0.3 * np.sin(4 * a) * s + 0.2 * np.exp(-p) * s**2


def test_gp_beats_affine_on_smooth_nonlinear_data():
    X = _inputs(200)
    y = _smooth_map(X)
    res = fit_and_score(X, y, BOX, test_fraction=0.25, seed=0, kernel="matern52", restarts=3)
    assert res.affine_gp_scores["rmse"] < 0.2 * res.affine_scores["rmse"]
    assert res.affine_gp_scores["within_2pct"] >= res.affine_scores["within_2pct"]


def test_fast_gp_mean_equals_sklearn_predict():
    X = _inputs(120)
    y = _smooth_map(X)
    for kernel in ("rbf", "matern52"):
        model = fit_step_map(X, y, BOX, kernel=kernel, restarts=1, seed=0)
        Q = _inputs(50, seed=7)
        # one query at a time, as the controller asks
        ref = np.array([model.predict(q[None], warn=False).mean[0] for q in Q])
        fast = np.array([model.mean(*q) for q in Q])
        np.testing.assert_allclose(fast, ref, rtol=0, atol=1e-12)


def test_out_of_box_query_is_flagged():
    X = _inputs(60)
    model = fit_step_map(X, _smooth_map(X), BOX, restarts=0)
    with pytest.warns(UserWarning, match="outside the training box"):
        pred = model.predict(np.array([[-1.0, 0.4, 0.5], [-2.0, 0.4, 0.5]]))
    assert pred.in_box.tolist() == [True, False]


def test_accuracy_measures():
    true = np.array([-1.0, -1.0, -1.0, -1.0])
    pred = np.array([-1.01, -1.05, -1.15, -1.3])
    acc = accuracy(pred, true)
    assert acc["within_2pct"] == 0.25 and acc["within_10pct"] == 0.5
    assert acc["within_20pct"] == 0.75 and acc["max_abs_error"] == pytest.approx(0.3)


def test_split_is_seeded_and_disjoint():
    tr, te = split_indices(100, 0.25, 3)
    tr2, te2 = split_indices(100, 0.25, 3)
    assert np.array_equal(tr, tr2) and np.array_equal(te, te2)
    assert len(te) == 25 and not set(tr) & set(te) and len(set(tr) | set(te)) == 100


def test_model_file_roundtrip_and_refusals(tmp_path):
    X = _inputs(80)
    model = fit_step_map(X, _smooth_map(X), BOX, restarts=1)
    path = tmp_path / "model.joblib"
    write_model_file(path, {"affine": model.affine, "gp": model.gp, "gp_target": model.target,
                            "box_low": BOX.low,
                            "box_high": BOX.high})
    loaded, _ = load_step_map(path)
    Q = _inputs(30, seed=5)
    np.testing.assert_array_equal(loaded.predict(Q, warn=False).mean,
                                  model.predict(Q, warn=False).mean)
    # a file that is not ours: refused before anything is unpickled
    import joblib

    foreign = tmp_path / "foreign.joblib"
    joblib.dump({"affine": 1}, foreign)
    with pytest.raises(DataFileError, match="not a deadbeat model"):
        read_model_file(foreign)
    # truncated or altered payload: checksum mismatch
    raw = path.read_bytes()
    (tmp_path / "trunc.joblib").write_bytes(raw[: len(raw) - 100])
    with pytest.raises(DataFileError, match="truncated or altered"):
        read_model_file(tmp_path / "trunc.joblib")
    flipped = bytearray(raw)
    flipped[-50] ^= 0xFF
    (tmp_path / "flip.joblib").write_bytes(bytes(flipped))
    with pytest.raises(DataFileError, match="truncated or altered"):
        read_model_file(tmp_path / "flip.joblib")
    # an incompatible format version
    head, rest = raw[len(MAGIC):].split(b"\n", 1)
    bad = MAGIC + head.replace(b'"format_version": 1', b'"format_version": 99') + b"\n" + rest
    (tmp_path / "old.joblib").write_bytes(bad)
    with pytest.raises(DataFileError, match="format version 99"):
        read_model_file(tmp_path / "old.joblib")
    with pytest.raises(DataFileError, match="not found"):
        read_model_file(tmp_path / "missing.joblib")
