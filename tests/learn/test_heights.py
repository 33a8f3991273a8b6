"""The map in 4-D (issue 24, item 2): ``sample.height_range`` adds the next foothold's height as a
fourth input to the designs, the samples file, the control-affine part (drift ``h (b0 + b1 s)``)
and the GP; without it everything stays 3-D and as before."""

from __future__ import annotations

import numpy as np
import pytest

from deadbeat_cli.config import Config, replace
from deadbeat_cli.errors import UserError
from deadbeat_cli.io.datasets import read_samples, write_samples
from deadbeat_cli.learn.affine import ControlAffineModel, affine_features
from deadbeat_cli.learn.designs import make_design, read_points, sample_box
from deadbeat_cli.learn.fitting import accuracy, fit_step_map
from deadbeat_cli.learn.gp import Box
from deadbeat_cli.sim.build import build
from deadbeat_cli.sim.fast import CompiledPlant

H4 = {"sample.height_range": [-0.05, 0.05]}


@pytest.mark.parametrize("design", ["random", "lhs", "sobol"])
def test_designs_fill_the_4d_box_and_stay_3d_without_heights(design):
    flat = replace(Config(), **{"sample.design": design, "sample.n": 64})
    tall = replace(flat, **H4)
    assert len(sample_box(flat.sample)) == 3 and sample_box(tall.sample)[3] == (-0.05, 0.05)
    x3, x4 = make_design(flat.sample), make_design(tall.sample)
    assert x3.shape == (64, 3) and x4.shape == (64, 4)
    assert np.all(np.abs(x4[:, 3]) <= 0.05) and np.ptp(x4[:, 3]) > 0.05
    # the 3-D design is the one a config without the key always gave
    again = make_design(replace(Config(), **{"sample.design": design, "sample.n": 64}).sample)
    np.testing.assert_array_equal(x3, again)


def test_the_grid_refuses_heights_in_one_line():
    with pytest.raises(UserError, match="height_range: needs a random, lhs, sobol or adaptive"):
        make_design(replace(Config(), **H4).sample)


def test_points_and_samples_files_carry_the_height(tmp_path):
    csv = tmp_path / "p.csv"
    csv.write_text("mid_stance_speed,foot_placement,push_off,foothold_height\n-1.1,0.375,0.18,-0.02\n")
    assert read_points(csv).tolist() == [[-1.1, 0.375, 0.18, -0.02]]
    x = np.array([[-1.1, 0.375, 0.18, -0.02], [-1.0, 0.4, 0.2, 0.01]])
    write_samples(tmp_path / "s.h5", x, np.array([-1.2, np.nan]), np.array([0, 1]), np.ones(2),
                  np.ones(2), {"design": "points"})
    s = read_samples(tmp_path / "s.h5")
    np.testing.assert_array_equal(s.inputs, x)


def test_affine_heights_are_a_drift_and_a_flat_fit_refuses_them():
    x = np.array([[-1.1, 0.4, 0.2, 0.03]])
    assert affine_features(x).shape == (1, 11)
    np.testing.assert_array_equal(affine_features(x)[0, 9:], [0.03, 0.03 * -1.1])
    assert affine_features(x[:, :3]).shape == (1, 9)
    rng = np.random.default_rng(0)
    X3 = rng.uniform([-1.5, 0.2, 0.0], [-0.7, 0.6, 1.0], (40, 3))
    flat = ControlAffineModel().fit(X3, X3 @ [1.0, 0.3, -0.2])
    with pytest.raises(ValueError, match="fitted on flat ground"):
        flat.predict(x)
    assert flat.predict(np.c_[X3, np.zeros(40)]).tolist() == flat.predict(X3).tolist()


def test_a_4d_fit_predicts_held_out_steps_and_its_scalar_mean_agrees():
    cfg = replace(Config(), **{"simulation.simulator": "fast"})
    bp, st = build(cfg)
    plant = CompiledPlant.of(bp, st)
    cfg4 = replace(cfg, **{**H4, "sample.design": "sobol", "sample.n": 1024})
    X = make_design(cfg4.sample)
    mv = plant.evaluate(X)
    rng = np.random.default_rng(5)
    Xt = np.column_stack([rng.uniform(lo, hi, 600) for lo, hi in sample_box(cfg4.sample)])
    mt = plant.evaluate(Xt)
    assert mv.valid.sum() > 150 and np.any(mv.valid & (X[:, 3] > 0.01))
    box = Box(*np.array(sample_box(cfg4.sample)).T)
    model = fit_step_map(X[mv.valid], mv.next_speed[mv.valid], box, restarts=0)
    assert model.heights and model.gp.gpr_.kernel_.k1.k2.length_scale.shape == (4,)
    pred = model.predict(Xt[mt.valid], warn=False)
    acc = accuracy(pred.mean, mt.next_speed[mt.valid])
    assert acc["within_2pct"] >= 0.97, acc
    assert accuracy(pred.affine, mt.next_speed[mt.valid])["rmse"] > 5 * acc["rmse"]  # the GP's share
    for row, m in zip(Xt[mt.valid][:5], pred.mean[:5], strict=True):
        assert model.mean(*row) == pytest.approx(m, abs=1e-7)
    # 3-column rows are flat ground for a fit with heights
    flat = Xt[mt.valid][:5].copy()
    flat[:, 3] = 0.0
    np.testing.assert_allclose(model.predict(flat[:, :3], warn=False).mean,
                               model.predict(flat, warn=False).mean, rtol=0, atol=1e-12)
