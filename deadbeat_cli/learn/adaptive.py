"""Adaptive design of the step-to-step map's samples: fewer simulations (or trials) for the same fit.

A sequential design in batches. Batch 0 is a small scrambled Sobol seed (``sample.seed_points``).
Every later batch of ``sample.batch_size`` rows is chosen from ``sample.candidates`` random points
of the box, using the map fitted so far (affine + GP of eq. 11 on the valid rows, ``learn/fitting``)
and the valid-region model fitted on every row (``sample.valid_region``, ``learn/viability``): by
default GPs of each step's failure margins (how far it kept from a flight or a short swing) times
an SVM for the other failures; ``svm``: the pass/fail SVM alone, which places the flight boundary
too roughly from 200 outcomes (measured in ``bench/adaptive_seeds.py``):

- **variance** rows: greedy maximisers of the expected reduction of the GP's posterior variance of
  the next speed integrated over the probably-valid region (the integrated mean-squared-error
  criterion of Sacks et al., Statistical Science 1989, weighted by P(valid) as in constrained
  sequential design), times the candidate's own P(valid) squared (VALID_POWER): a step that
  fails teaches the map nothing. The posterior variance does not depend on the observed values, so each pick
  updates the candidates' posterior covariance exactly by a rank-one downdate, and a batch is chosen
  without simulating it.
- **boundary** rows (``sample.boundary_fraction`` of a batch): on the inside of the classifier's
  boundary, P^2 (1 - P), times the distance to the nearest row: thin valid slivers that a smooth
  classifier fitted on a few rows rounds away are found only by asking there.

Until 12 rows are valid (too few to fit the map), batches are **space-filling**: greedy maximin
over the candidates, weighted by P(valid)^2 once the classifier can be fitted. The GP's
hyperparameters are optimised every ``sample.refit_every`` batches and kept fixed in between
(``theta``, stored with each batch). Every choice is a deterministic function of the rows so
far, the config and the stored hyperparameters, so a resumed run makes the same choices
(``learn/sampling``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import Config
from .designs import Box as Box3
from .designs import random_design, sample_box, sobol_design
from .fitting import fit_step_map
from .gp import Box, gp_per_speed
from .viability import MarginClassifier, ValidRegionClassifier, step_margins

#: code -> name of the ``chosen_by`` column of an adaptive samples file
CHOSEN_BY = {0: "seed", 1: "variance", 2: "boundary", 3: "space-filling"}
SEED, VARIANCE, BOUNDARY, SPACE_FILLING = 0, 1, 2, 3
#: the fit between batches needs this many valid rows (as ``deadbeat fit`` does)
MIN_VALID = 12
#: optimiser restarts of the GP hyperparameters between batches (the final fit uses fit.restarts)
REFIT_RESTARTS = 3
#: a variance pick's own P(valid) enters squared: a step that fails teaches the map nothing and costs
#: a fall (measured on the paper's robot, budget 200: power 1 spends 30-36 % of it on failed steps,
#: power 2 27-32 %, with the same accuracy)
VALID_POWER = 2.0
#: a boundary pick maximises P^BOUNDARY_POWER (1 - P) times the distance to the nearest row: the
#: inner side of the classifier's boundary (the weight peaks at P = 2/3 for power 2)
BOUNDARY_POWER = 2.0


@dataclass(frozen=True)
class Batch:
    """One batch of an adaptive design: its rows, why each was chosen, the GP's log-hyperparameters
    the choice was made with (empty for the seed and space-filling batches)."""

    inputs: np.ndarray  # (k, 3)
    criterion: np.ndarray  # (k,) NaN for the seed
    chosen_by: np.ndarray  # (k,) codes of CHOSEN_BY
    theta: np.ndarray  # (h,)


def _as_box(box3: Box3) -> Box:
    return Box(low=np.array([b[0] for b in box3], float), high=np.array([b[1] for b in box3], float))


def seed_batch(box3: Box3, n: int, seed: int) -> Batch:
    """Batch 0: the first ``n`` points of a scrambled Sobol sequence."""
    return Batch(sobol_design(box3, n, seed), np.full(n, np.nan), np.full(n, SEED, np.int64),
                 np.zeros(0))


def candidates(box3: Box3, n: int, seed: int, index: int) -> np.ndarray:
    """The candidate points of batch ``index``: uniform in the box, seeded by (seed, index)."""
    return random_design(box3, n, int(np.random.default_rng([seed, index]).integers(2**32)))


def _maximin(Z: np.ndarray, Zrows: np.ndarray, k: int,
             weight: np.ndarray | None = None) -> tuple[list[int], list[float]]:
    """Greedy picks maximising ``weight * distance to the nearest row or pick`` (unit box)."""
    d = np.full(len(Z), np.inf) if len(Zrows) == 0 else np.sqrt(
        ((Z[:, None, :] - Zrows[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
    w = np.ones(len(Z)) if weight is None else weight
    picks, values = [], []
    for _ in range(k):
        score = w * d
        i = int(np.argmax(score))
        picks.append(i)
        values.append(float(score[i]))
        d = np.minimum(d, np.sqrt(((Z - Z[i]) ** 2).sum(axis=1)))
    return picks, values


def variance_picks(model, C: np.ndarray, p_valid: np.ndarray, k: int,
                   speed_floor: float) -> tuple[list[int], list[float]]:
    """Greedy P(valid)-weighted integrated-variance picks among the candidates ``C`` (see module).

    ``model`` is a fitted StepMapModel; the GP's latent posterior covariance over the candidates is
    downdated by each pick; a pick's score is P(valid)^VALID_POWER times the weighted reduction of
    the integrated variance. Variances are in (rad/s)^2 of next speed (``gp.gp_per_speed``, with
    2 |F_bar| floored at ``speed_floor`` for the ``energy`` target).
    """
    gpr = model.gp.gpr_
    kern = gpr.kernel_.k1  # C * Matern/RBF, without the white-noise term
    Z = model.box.scale(C)
    V = np.linalg.solve(gpr.L_, kern(Z, gpr.X_train_).T)  # (n, m)
    S = kern(Z) - V.T @ V  # posterior covariance of the latent GP at the candidates
    y_std = float(np.ravel(gpr._y_train_std)[0])
    scale = y_std / gp_per_speed(model.predict(C, warn=False).mean, model.target, speed_floor)
    w = p_valid * scale**2
    own = p_valid**VALID_POWER
    picks, values = [], []
    for _ in range(k):
        d = np.maximum(np.diag(S), 1e-300)
        score = own * ((w @ (S * S)) / d)
        score[picks] = -np.inf
        i = int(np.argmax(score))
        picks.append(i)
        values.append(float(score[i]))
        u = S[:, i] / np.sqrt(d[i])
        S -= np.outer(u, u)
    return picks, values


def _pass_fail_region(cfg: Config, box: Box, X: np.ndarray, failure: np.ndarray):
    return ValidRegionClassifier(box, seed=cfg.fit.seed).fit(X, failure == 0)


def _margin_region(cfg: Config, box: Box, X: np.ndarray, failure: np.ndarray):
    return MarginClassifier(box, seed=cfg.fit.seed).fit(X, failure, step_margins(cfg, X))


#: sample.valid_region -> the valid-region model fitted on the rows so far (``learn.viability``)
VALID_REGION = {"svm": _pass_fail_region, "margins": _margin_region}


def next_batch(cfg: Config, X: np.ndarray, next_speed: np.ndarray, failure: np.ndarray, index: int,
               k: int, theta: np.ndarray | None) -> Batch:
    """Batch ``index`` (>= 1) of ``k`` rows from the rows so far (see the module docstring).

    ``theta``: the GP's log-hyperparameters of the previous batch (None or empty: none yet); they
    are re-optimised when ``(index - 1) % sample.refit_every == 0`` or when there are none.
    """
    sc, fc = cfg.sample, cfg.fit
    box3 = sample_box(sc)
    box = _as_box(box3)
    C = candidates(box3, sc.candidates, sc.seed, index)
    Z = box.scale(C)
    valid = failure == 0
    try:
        clf = VALID_REGION[sc.valid_region](cfg, box, X, failure)
        p = clf.probability(C)
    except ValueError:  # one outcome only (or < 2 of one): no boundary to learn yet
        clf, p = None, np.full(len(C), float(valid.mean()))
    if valid.sum() < MIN_VALID:  # too few to fit the map: spread out where steps likely work
        picks, values = _maximin(Z, box.scale(X), k, weight=p**VALID_POWER if clf else None)
        return Batch(C[picks], np.array(values), np.full(k, SPACE_FILLING, np.int64), np.zeros(0))
    refit = theta is None or len(theta) == 0 or (index - 1) % sc.refit_every == 0
    model = fit_step_map(X[valid], next_speed[valid], box, kernel=fc.kernel,
                         restarts=REFIT_RESTARTS, seed=fc.seed, target=fc.gp_target,
                         theta=None if refit else theta)
    n_boundary = int(round(sc.boundary_fraction * k)) if clf is not None else 0
    speed_floor = 0.5 * float(min(abs(box3[0][0]), abs(box3[0][1])))
    picks, values = variance_picks(model, C, p, k - n_boundary, speed_floor)
    codes = [VARIANCE] * len(picks)
    if n_boundary:
        zrows = np.vstack([box.scale(X), Z[picks]])
        b_picks, b_values = _maximin(Z, zrows, n_boundary, weight=p**BOUNDARY_POWER * (1.0 - p))
        picks, values, codes = picks + b_picks, values + b_values, codes + [BOUNDARY] * n_boundary
    return Batch(C[picks], np.array(values), np.array(codes, np.int64),
                 np.asarray(model.gp.gpr_.kernel_.theta, dtype=float))


def batch_sizes(budget: int, seed_points: int, batch_size: int) -> list[int]:
    """Rows per batch: the seed, then full batches, the last one trimmed to the budget."""
    sizes = [seed_points]
    left = budget - seed_points
    while left > 0:
        sizes.append(min(batch_size, left))
        left -= sizes[-1]
    return sizes
