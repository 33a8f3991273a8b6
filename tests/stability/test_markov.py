"""Markov-chain and counted MFPT (Byl & Tedrake 2009), checked against closed forms and known laws."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from deadbeat_cli.robustness.markov import (
    Chain,
    bin_of,
    counted_mfpt,
    estimate_chain,
    mean_first_passage,
    metastable_mfpt,
    mfpt_from,
)


def _chain(Q, fail, edges=None) -> Chain:
    n = len(fail)
    edges = np.linspace(-2.0, -0.5, n + 1) if edges is None else edges
    return Chain(edges=edges, Q=np.array(Q, dtype=float), fail=np.array(fail, dtype=float),
                 counts=np.full(n, 100))


# --- exact answers on hand-built chains ----------------------------------------------------------


def test_single_bin_mfpt_is_one_over_p():
    p = 0.25
    c = _chain([[1 - p]], [p])
    assert mean_first_passage(c) == pytest.approx([4.0], rel=1e-12)
    assert metastable_mfpt(c) == pytest.approx(4.0, rel=1e-12)
    assert mfpt_from(c, -1.0) == pytest.approx(4.0, rel=1e-12)


def test_two_bin_mfpt_matches_cramers_rule_in_fractions():
    a, b, cc, d = Fraction(1, 2), Fraction(1, 4), Fraction(1, 3), Fraction(1, 3)
    # m1 = 1 + a m1 + b m2, m2 = 1 + c m1 + d m2  ->  Cramer's rule on (I - Q) m = 1
    det = (1 - a) * (1 - d) - b * cc
    m1 = ((1 - d) + b) / det
    m2 = ((1 - a) + cc) / det
    assert (m1, m2) == (Fraction(11, 3), Fraction(10, 3))
    c = _chain([[a, b], [cc, d]], [1 - a - b, 1 - cc - d])
    assert mean_first_passage(c) == pytest.approx([float(m1), float(m2)], rel=1e-12)
    # largest eigenvalue of [[1/2, 1/4], [1/3, 1/3]]: (trace + sqrt(trace^2 - 4 det)) / 2 = (5 + sqrt 13) / 12
    lam = (5 + math.sqrt(13)) / 12
    assert metastable_mfpt(c) == pytest.approx(1 / (1 - lam), rel=1e-12)


def test_three_bin_conveyor_counts_steps_to_the_edge():
    # 0 -> 1 -> 2 -> fall, deterministically: 3, 2, 1 steps; Q nilpotent so lambda = 0
    c = _chain([[0, 1, 0], [0, 0, 1], [0, 0, 0]], [0, 0, 1])
    assert mean_first_passage(c) == pytest.approx([3.0, 2.0, 1.0], rel=1e-12)
    assert metastable_mfpt(c) == pytest.approx(1.0, abs=1e-12)


def test_uniform_fall_probability_gives_one_over_p_everywhere():
    p = 0.1
    P = np.array([[0.2, 0.8, 0.0], [0.5, 0.0, 0.5], [0.0, 0.3, 0.7]])  # any stochastic matrix
    c = _chain((1 - p) * P, [p, p, p])
    assert mean_first_passage(c) == pytest.approx([10.0] * 3, rel=1e-10)
    assert metastable_mfpt(c) == pytest.approx(10.0, rel=1e-10)


def test_closed_set_is_infinite_and_the_rest_finite():
    # bin 0 maps to itself (never falls); bin 1 falls w.p. 1/2 else stays: 2 steps;
    # bin 2 goes to the trap or falls, 1/2 each: it may never fall, so inf; bin 3 -> bin 1: 1 + 2 = 3.
    Q = [[1, 0, 0, 0], [0, 0.5, 0, 0], [0.5, 0, 0, 0], [0, 1, 0, 0]]
    c = _chain(Q, [0, 0.5, 0.5, 0])
    m = mean_first_passage(c)
    assert np.isinf(m[0]) and np.isinf(m[2])
    assert m[[1, 3]] == pytest.approx([2.0, 3.0], rel=1e-12)
    assert metastable_mfpt(c) == math.inf


def test_two_bin_cycle_without_falls_is_infinite():
    c = _chain([[0, 1, 0], [1, 0, 0], [0, 0, 0.5]], [0, 0, 0.5])
    m = mean_first_passage(c)
    assert np.isinf(m[:2]).all() and m[2] == pytest.approx(2.0, rel=1e-12)
    assert metastable_mfpt(c) == math.inf  # eigenvalues +1 and -1


def test_chain_validates_and_is_read_only():
    with pytest.raises(ValueError, match="sum to 1"):
        _chain([[0.5]], [0.4])
    with pytest.raises(ValueError, match="increasing"):
        Chain(edges=np.array([0.0, 0.0]), Q=np.zeros((1, 1)), fail=np.ones(1), counts=np.ones(1))
    with pytest.raises(ValueError, match="shape"):
        Chain(edges=np.array([0.0, 1.0, 2.0]), Q=np.zeros((1, 1)), fail=np.ones(1), counts=np.ones(1))
    c = _chain([[0.5]], [0.5])
    with pytest.raises(ValueError):
        c.Q[0, 0] = 1.0


def test_bin_of_edges_and_outside():
    c = _chain([[0.5, 0], [0, 0.5]], [0.5, 0.5], edges=np.array([-2.0, -1.0, 0.0]))
    assert bin_of(c, -2.0) == 0
    assert bin_of(c, -1.0) == 1  # bins are [lo, hi)
    assert bin_of(c, 0.0) == 1  # ... except the last, closed on the right
    for bad in (-2.0001, 0.0001, math.nan, math.inf):
        with pytest.raises(ValueError, match="outside"):
            bin_of(c, bad)


# --- estimate_chain on a step map with a known transition law ------------------------------------


def test_estimate_chain_recovers_a_known_law():
    edges = np.linspace(-2.0, -0.5, 6)
    n, m, p, r = 5, 4000, 0.1, 0.3
    mids = (edges[:-1] + edges[1:]) / 2
    seen: list[np.ndarray] = []

    def step(s: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        # fall w.p. p; else w.p. r to the middle of the next bin (cyclically), else to the middle of its own
        seen.append(s.copy())
        i = np.clip(np.searchsorted(edges, s, side="right") - 1, 0, n - 1)
        u = rng.random(s.size)
        return np.where(u < p, np.nan, np.where(u < p + r, mids[(i + 1) % n], mids[i]))

    c = estimate_chain(step, edges, m, np.random.default_rng(7))
    assert len(seen) == n  # one vectorised call per bin
    for i, s in enumerate(seen):
        assert s.shape == (m,) and np.all((s >= edges[i]) & (s < edges[i + 1]))
    Q_true = np.zeros((n, n))
    for i in range(n):
        Q_true[i, i] += 1 - p - r
        Q_true[i, (i + 1) % n] += r
    se = np.sqrt(np.maximum(Q_true * (1 - Q_true), 1e-12) / m)
    assert np.all(np.abs(c.Q - Q_true) <= 5 * se)
    assert np.all(np.abs(c.fail - p) <= 5 * math.sqrt(p * (1 - p) / m))
    assert np.allclose(c.Q.sum(axis=1) + c.fail, 1.0)
    assert np.array_equal(c.counts, np.full(n, m))
    # every bin falls w.p. p whatever the moves: MFPT 1/p = 10 from each (rel. s.e. ~ 2% on 20 000 steps)
    assert mean_first_passage(c) == pytest.approx(np.full(n, 1 / p), rel=0.1)
    assert metastable_mfpt(c) == pytest.approx(1 / p, rel=0.1)


def test_estimate_chain_counts_leaving_the_range_as_a_fall():
    edges = np.array([-2.0, -1.0, 0.0])

    def step(s: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        # bin 0: half go just below edges[0], half land exactly on edges[0];
        # bin 1: half go just above edges[-1], half land exactly on edges[-1]
        half = np.arange(s.size) % 2 == 0
        if np.all(s < -1.0):
            return np.where(half, -2.0 - 1e-9, -2.0)
        return np.where(half, 1e-9, 0.0)

    c = estimate_chain(step, edges, 10, np.random.default_rng(0))
    assert c.fail == pytest.approx([0.5, 0.5])
    assert c.Q == pytest.approx(np.array([[0.5, 0.0], [0.0, 0.5]]))
    assert mean_first_passage(c) == pytest.approx([2.0, 2.0])


def test_estimate_chain_rejects_bad_input():
    edges = np.array([-2.0, -1.0])
    with pytest.raises(ValueError, match="shape"):
        estimate_chain(lambda s, rng: s[:-1], edges, 5, np.random.default_rng(0))
    with pytest.raises(ValueError, match="samples_per_bin"):
        estimate_chain(lambda s, rng: s, edges, 0, np.random.default_rng(0))
    with pytest.raises(ValueError, match="increasing"):
        estimate_chain(lambda s, rng: s, edges[::-1], 5, np.random.default_rng(0))


# --- counted MFPT from capped walks --------------------------------------------------------------


def _capped_walks(p: float, walks: int, cap: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    g = rng.geometric(p, size=walks)  # step on which each walk falls (1, 2, ...)
    return np.minimum(g, cap), g <= cap


def test_counted_mfpt_contains_true_value_and_covers_at_nominal_rate():
    p, walks, cap = 0.02, 2000, 200
    steps, failed = _capped_walks(p, walks, cap, np.random.default_rng(1))
    r = counted_mfpt(steps, failed)
    lo, hi = r["ci95"]
    assert lo < 1 / p < hi
    assert r["mean_steps_to_failure"] == pytest.approx(1 / p, rel=0.1)
    assert r["walks"] == walks and r["falls"] + r["censored"] == walks and r["censored"] > 0
    assert r["steps_walked"] == int(steps.sum())
    assert r["mean_steps_to_failure"] == pytest.approx(r["steps_walked"] / r["falls"])
    # the naive mean over falls ignores the censored walks: biased low
    assert r["mean_steps_counted"] == pytest.approx(float(steps[failed].mean()))
    assert r["mean_steps_counted"] < r["mean_steps_to_failure"]
    hits = 0
    for seed in range(200):
        lo, hi = counted_mfpt(*_capped_walks(p, walks, cap, np.random.default_rng(1000 + seed)))["ci95"]
        hits += lo < 1 / p < hi
    assert 0.90 <= hits / 200 <= 0.99


def test_counted_mfpt_interval_matches_closed_forms_for_one_fall():
    # k = 1, S = 100: rate_lo = chi2(0.025; 2) / 200 = -ln(0.975) / 100 -> hi = 100 / -ln(0.975);
    # rate_hi x = 2 S rate solves P(chi2_4 <= x) = 1 - e^{-x/2} (1 + x/2) = 0.975
    r = counted_mfpt(np.array([40, 60]), np.array([True, False]))
    lo, hi = r["ci95"]
    assert r["mean_steps_to_failure"] == 100.0
    assert hi == pytest.approx(100 / -math.log(0.975), rel=1e-9)
    x = 2 * 100 / lo
    assert 1 - math.exp(-x / 2) * (1 + x / 2) == pytest.approx(0.975, abs=1e-9)
    narrow = counted_mfpt(np.array([40, 60]), np.array([True, False]), confidence=0.8)["ci95"]
    assert lo < narrow[0] < narrow[1] < hi


def test_counted_mfpt_no_falls_gives_inf_and_a_lower_bound():
    r = counted_mfpt(np.full(10, 100), np.zeros(10, dtype=bool))
    assert r["mean_steps_to_failure"] == math.inf
    lo, hi = r["ci95"]
    # chi2(0.95; 2) / 2 = -ln(0.05) = ln 20
    assert lo == pytest.approx(1000 / math.log(20), rel=1e-9) and math.isfinite(lo)
    assert hi == math.inf
    assert r["falls"] == 0 and r["censored"] == 10 and r["steps_walked"] == 1000
    assert math.isnan(r["mean_steps_counted"])


def test_counted_mfpt_is_reproducible_with_a_seeded_rng():
    a = counted_mfpt(*_capped_walks(0.02, 500, 200, np.random.default_rng(42)))
    b = counted_mfpt(*_capped_walks(0.02, 500, 200, np.random.default_rng(42)))
    c = counted_mfpt(*_capped_walks(0.02, 500, 200, np.random.default_rng(43)))
    assert a == b
    assert a != c


def test_counted_mfpt_rejects_bad_input():
    with pytest.raises(ValueError):
        counted_mfpt(np.array([1, 2]), np.array([True]))
    with pytest.raises(ValueError):
        counted_mfpt(np.array([-1, 2]), np.array([True, False]))
    with pytest.raises(ValueError):
        counted_mfpt(np.array([0, 0]), np.array([False, False]))
    with pytest.raises(ValueError):
        counted_mfpt(np.array([1, 2]), np.array([True, False]), confidence=1.0)
