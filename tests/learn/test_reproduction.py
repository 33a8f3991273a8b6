"""The README's reproduction numbers, pinned: the paper's grid and the fit on split seed 0.

A change that moves them (physics, failure detection, fit) fails here and must update the README's
tables from a new run. Tolerances: one test point (1/78) on the shares, 30 % on the RMSE. The same
check on all three split seeds of the README's table (~6 s a seed): ``python bench/reproduction.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

from deadbeat_cli.config import Config
from deadbeat_cli.learn.designs import grid_design, sample_box
from deadbeat_cli.learn.fitting import fit_and_score
from deadbeat_cli.learn.gp import Box
from deadbeat_cli.sim.build import build
from deadbeat_cli.sim.fast import evaluate_points_fast

#: README "Fit" table: seed -> (affine within 10 %, affine within 20 %, GP within 2 %, GP RMSE rad/s)
README_FIT = {0: (0.872, 0.962, 0.987, 0.00152), 1: (0.872, 0.936, 0.987, 0.00092),
              2: (0.885, 0.974, 1.000, 0.00022)}


@pytest.fixture(scope="module")
def grid_rows():
    cfg = Config()
    bp, st = build(cfg)
    x = grid_design(sample_box(cfg.sample), cfg.sample.grid_step)
    mv = evaluate_points_fast(bp, st, x)
    return x, mv


def test_grid_valid_count(grid_rows):
    _, mv = grid_rows
    assert len(mv.failure) == 891 and int(mv.valid.sum()) == 313


def fit_on_grid(x: np.ndarray, mv, seed: int):
    """affine + GP fit on the grid's valid rows, split ``seed`` (fit_and_score's result)."""
    X, y = x[mv.valid], mv.next_speed[mv.valid]
    box = np.array(sample_box(Config().sample), dtype=float)  # the samples file's box attribute
    return fit_and_score(X, y, Box(box[:, 0], box[:, 1]), seed=seed)


def readme_fit_misses(r, seed: int) -> list[str]:
    """The measures of fit ``r`` off README_FIT[seed] by more than the tolerances (none: it agrees)."""
    a10, a20, g2, rmse = README_FIT[seed]
    tol = 1.0 / 78 + 1e-9
    checks = {"affine test rows": r.affine_scores["n"] == 78,
              "affine within 10 %": abs(r.affine_scores["within_10pct"] - a10) <= tol,
              "affine within 20 %": abs(r.affine_scores["within_20pct"] - a20) <= tol,
              "affine + GP within 2 %": abs(r.affine_gp_scores["within_2pct"] - g2) <= tol,
              "affine + GP RMSE": 0.7 * rmse <= r.affine_gp_scores["rmse"] <= 1.3 * rmse}
    return [name for name, ok in checks.items() if not ok]


@pytest.mark.parametrize("seed", [0])  # fit.seed's default; seeds 1 and 2: bench/reproduction.py
def test_fit_accuracy_per_seed(grid_rows, seed):
    r = fit_on_grid(*grid_rows, seed)
    assert readme_fit_misses(r, seed) == [], (r.affine_scores, r.affine_gp_scores)
