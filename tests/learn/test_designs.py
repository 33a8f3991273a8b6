"""Sampling designs (paper 4.2): sizes, boxes, determinism and the CSV points reader."""

from __future__ import annotations

import numpy as np
import pytest

from deadbeat_cli.config import SampleConfig
from deadbeat_cli.errors import UserError
from deadbeat_cli.learn.designs import grid_design, make_design, read_points, sample_box


def test_paper_grid_is_891_exact_points() -> None:
    x = make_design(SampleConfig())
    assert x.shape == (891, 3)
    assert len(np.unique(x[:, 0])) == 9 and len(np.unique(x[:, 1])) == 9 and len(np.unique(x[:, 2])) == 11
    np.testing.assert_array_equal(np.unique(x[:, 0]), np.round(np.arange(-15, -6) / 10, 12))
    assert {0.3, 0.45, 0.6} <= set(x[:, 1]) and {0.0, 0.1, 0.7, 1.0} <= set(x[:, 2])
    assert len(np.unique(x, axis=0)) == 891
    # speed varies slowest, push-off fastest
    assert x[0].tolist() == [-1.5, 0.2, 0.0] and x[1].tolist() == [-1.5, 0.2, 0.1]


def test_grid_of_other_box() -> None:
    x = grid_design(((-1.0, -0.5), (0.3, 0.4), (0.0, 0.2)), (0.25, 0.1, 0.1))
    assert x.shape == (3 * 2 * 3, 3)


@pytest.mark.parametrize("design", ["random", "lhs", "sobol"])
def test_scattered_designs_size_box_seed(design: str) -> None:
    sc = SampleConfig(design=design, n=50, seed=3, speed=(-1.4, -0.8), foot_placement=(0.25, 0.5),
                      push_off=(0.1, 0.9))
    x = make_design(sc)
    assert x.shape == (50, 3)
    for j, (lo, hi) in enumerate(sample_box(sc)):
        assert np.all(x[:, j] >= lo) and np.all(x[:, j] <= hi)
        assert x[:, j].max() - x[:, j].min() > 0.5 * (hi - lo)  # fills the box
    np.testing.assert_array_equal(x, make_design(sc))
    assert not np.array_equal(x, make_design(SampleConfig(design=design, n=50, seed=4)))


def test_lhs_is_stratified() -> None:
    x = make_design(SampleConfig(design="lhs", n=20, seed=0, speed=(-1.0, -0.5)))
    bins = np.floor((x[:, 0] + 1.0) / 0.5 * 20).astype(int)
    assert sorted(bins) == list(range(20))


def _csv(tmp_path, text: str):
    p = tmp_path / "pts.csv"
    p.write_text(text)
    return p


def test_points_read_in_order(tmp_path) -> None:
    p = _csv(tmp_path, "push_off,extra,mid_stance_speed,foot_placement\n0.18,x,-1.0,0.375\n"
                       "0,y,-1.3,0.5\n\n0.5,z,-0.8,0.2\n")
    x = read_points(p)
    np.testing.assert_array_equal(x, [[-1.0, 0.375, 0.18], [-1.3, 0.5, 0.0], [-0.8, 0.2, 0.5]])
    sc = SampleConfig(design="points")
    np.testing.assert_array_equal(make_design(sc, p), x)
    with pytest.raises(UserError, match="--points"):
        make_design(sc)


@pytest.mark.parametrize("text, match", [
    (None, "not found"),
    ("", "empty"),
    ("mid_stance_speed,foot_placement\n-1,0.3\n", "missing column.*push_off"),
    ("mid_stance_speed,foot_placement,push_off\n", "no data rows"),
    ("mid_stance_speed,foot_placement,push_off\n-1,0.3,0.1\n-1,abc,0.1\n", "line 3, column foot_placement"),
    ("mid_stance_speed,foot_placement,push_off\n-1,0.3,nan\n", "line 2, column push_off.*finite"),
    ("mid_stance_speed,foot_placement,push_off\n-1,0.3\n", "line 2, column push_off.*not a number"),
    ("mid_stance_speed,foot_placement,push_off\n0.0,0.3,0.1\n", "line 2, column mid_stance_speed"),
    ("mid_stance_speed,foot_placement,push_off\n-1,0.3,-0.1\n", "line 2, column push_off.*>= 0"),
])
def test_points_validation(tmp_path, text, match) -> None:
    p = tmp_path / "missing.csv" if text is None else _csv(tmp_path, text)
    with pytest.raises(UserError, match=match):
        read_points(p)
