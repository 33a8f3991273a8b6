"""Walks on the compiled plant (robustness/walks.py), the compared controllers (robustness/controllers.py)
and the Markov chain's refinement, checked against the simulator and against closed forms."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from deadbeat_cli.config import replace
from deadbeat_cli.control.deadbeat import bounds_from_box
from deadbeat_cli.robot import resolve
from deadbeat_cli.robustness import walks as W
from deadbeat_cli.robustness.controllers import CONTROLLERS, LinearStepMap, Setting, linearise
from deadbeat_cli.robustness.markov import (
    Chain,
    counted_mfpt,
    estimate_chain,
    expected_visits,
    mfpt_from,
    refine_chain,
)
from deadbeat_cli.scenarios.controllers import load_model_for
from deadbeat_cli.sim.build import build
from deadbeat_cli.sim.fast import NO_PUSH, CompiledPlant


@pytest.fixture(scope="module")
def setting(small_model, paper_cfg):
    cfg = resolve(replace(paper_cfg, **{"fit.restarts": 1}))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model, payload = load_model_for(cfg, small_model / "model.joblib")
    bp, st = build(cfg)
    ref, step_time, _, _ = W.periodic_gait(cfg)
    s = Setting(cfg, model, payload.get("valid_classifier"), bp, st, ref,
                bounds_from_box(model.box.low, model.box.high))
    return s, CompiledPlant.of(bp, st, work=True), step_time


def _quiet(n: int) -> W.Draws:
    return W.Draws(np.zeros(n), np.tile(NO_PUSH, (n, 1)), np.ones(6))


def test_periodic_gait_is_a_fixed_point_of_the_simulated_map(setting) -> None:
    s, plant, step_time = setting
    a, p = s.cfg.nominal.foot_placement, s.cfg.nominal.push_off
    r = plant.steps(np.array([s.reference, a, p]))
    assert r.failure[0] == 0
    assert abs(r.next_speed[0] - s.reference) < 1e-10
    assert r.step_time[0] == pytest.approx(step_time, rel=1e-12)
    assert s.reference == pytest.approx(-1.1148, abs=1e-3)  # the gait of `deadbeat gait` (README)


def test_nominal_walk_from_the_gait_stays_on_it(setting) -> None:
    s, plant, _ = setting
    w = W.walk(plant, CONTROLLERS["nominal"](s), s.reference, s.reference, _quiet(30))
    assert (w.steps, w.failed) == (30, False)
    assert np.max(np.abs(w.errors)) < 1e-8  # the open-loop eigenvalue 0.75 damps round-off
    _, _, length, energy = W.periodic_gait(s.cfg)
    np.testing.assert_allclose(w.energy, energy, rtol=1e-6)
    np.testing.assert_allclose(w.step_length, length, rtol=1e-9)
    assert 100 < energy < 1000  # J per step: this robot's heavy legs swing through 0.7 rad


def test_walk_counts_the_step_it_falls_on(setting) -> None:
    s, plant, _ = setting
    start = -1.6  # the nominal controls step too short from here (swing too short)
    r = plant.steps(np.array([start, s.cfg.nominal.foot_placement, s.cfg.nominal.push_off]))
    assert r.failure[0] != 0
    w = W.walk(plant, CONTROLLERS["nominal"](s), start, s.reference, _quiet(10))
    assert (w.steps, w.failed, w.failure) == (1, True, int(r.failure[0]))
    assert w.errors.size == 0


def test_walk_with_a_controller_that_returns_nan_is_a_controller_failure(setting) -> None:
    s, plant, _ = setting
    nominal = CONTROLLERS["nominal"](s)

    def broken(speed, ref, fixed=None):
        d = nominal(speed, ref, fixed)
        return d.__class__(**{**d.__dict__, "push_off": math.nan})

    w = W.walk(plant, broken, s.reference, s.reference, _quiet(5))
    assert (w.steps, w.failed, w.failure) == (1, True, W.CONTROLLER_FAILED)


def test_disturbance_draws_depend_on_the_walk_not_the_controller(setting) -> None:
    s, _, step_time = setting
    rc = s.cfg.robustness
    for name, fn in W.DISTURBANCES.items():
        a = fn(rc, 0.1, W.walk_rng(7, name, 2, 3), 20, step_time)
        b = fn(rc, 0.1, W.walk_rng(7, name, 2, 3), 20, step_time)
        c = fn(rc, 0.1, W.walk_rng(7, name, 2, 4), 20, step_time)
        for x, y in ((a.noise, b.noise), (a.pushes, b.pushes), (a.scales, b.scales),
                     (a.heights, b.heights)):
            np.testing.assert_array_equal(x, y)
        random_part = {"push": "pushes", "sensor": "noise", "mismatch": "scales", "terrain": "heights",
                       "terrain_blind": "heights"}[name]
        assert not np.array_equal(getattr(a, random_part), getattr(c, random_part))
    # blind walks meet the look-ahead walks' ground, and only they are told nothing of it
    seen = W.terrain(rc, 0.02, W.walk_rng(7, "terrain", 1, 0), 50, step_time)
    blind = W.terrain_blind(rc, 0.02, W.walk_rng(7, "terrain_blind", 1, 0), 50, step_time)
    np.testing.assert_array_equal(seen.heights, blind.heights)
    assert seen.lookahead and not blind.lookahead
    assert seen.heights.std() == pytest.approx(0.02, rel=0.3)
    p = W.push(rc, 8.0, np.random.default_rng(0), 5000, step_time)
    assert p.pushes[:, 0].std() == pytest.approx(8.0, rel=0.05)
    assert np.all((p.pushes[:, 2] >= 0) & (p.pushes[:, 2] < step_time))
    assert np.all(p.pushes[:, 1] == rc.push_height)
    m = W.mismatch(rc, 0.2, np.random.default_rng(0), 5, step_time)
    assert np.all(np.abs(m.scales - 1) <= 0.2) and np.any(m.scales != 1)


def test_mismatched_plant_changes_the_gait_and_ones_keep_the_model(setting) -> None:
    s, plant, _ = setting
    assert W.plant_for(plant, s.bp, s.st, s.bp, np.ones(6)) is plant
    heavier = W.plant_for(plant, s.bp, s.st, s.bp, np.array([1.2, 1, 1, 1, 1, 1]))
    x = np.array([s.reference, s.cfg.nominal.foot_placement, s.cfg.nominal.push_off])
    assert abs(heavier.steps(x).next_speed[0] - s.reference) > 1e-3
    far = W.mismatched(s.bp, np.array([1, 1, 1, 5.0, 1, 1]))  # COM pushed past the torso's end
    assert far.params.c0 == s.bp.params.l0


def test_linearised_map_matches_the_simulator_near_the_gait(setting) -> None:
    s, plant, _ = setting
    a0, p0 = s.cfg.nominal.foot_placement, s.cfg.nominal.push_off
    lin = linearise(s.bp, s.st, s.reference, a0, p0)
    assert isinstance(lin, LinearStepMap)
    assert lin.j_speed == pytest.approx(0.754, abs=0.01)  # the gait's eigenvalue (README)
    for dx in ([0.01, 0, 0], [0, 0.005, 0], [0, 0, 0.01]):
        x = np.array([s.reference, a0, p0]) + dx
        sim = plant.steps(x).next_speed[0]
        assert lin.mean(*x) == pytest.approx(sim, abs=2e-4)


def test_linear_deadbeat_corrects_a_small_error_in_one_step(setting) -> None:
    s, plant, _ = setting
    ctrl = CONTROLLERS["linear"](s)
    for sign in (-1.0, 1.0):
        e = [abs(W.walk(plant, ctrl, s.reference + sign * d, s.reference, _quiet(1)).errors[0])
             for d in (0.03, 0.015)]
        assert e[0] < 3e-3 * abs(s.reference)
        assert 3.0 < e[0] / e[1] < 5.0  # second order: only the map's curvature is left


def test_partial_asks_for_a_fraction_of_the_error(setting) -> None:
    s, plant, _ = setting
    ctrl = CONTROLLERS["partial"](s)
    k = s.cfg.robustness.partial_gain
    start = s.reference + 0.1
    w = W.walk(plant, ctrl, start, s.reference, _quiet(1))
    assert w.errors[0] == pytest.approx(k * 0.1, abs=0.01)


def test_basin_is_the_run_around_the_reference() -> None:
    starts = np.linspace(-2, -0.5, 7)  # -2, -1.75, ..., -0.5
    rec = np.array([1, 0, 1, 1, 1, 0, 1], dtype=bool)
    assert W.basin(starts, rec, -1.0) == [-1.5, -1.0]
    assert all(math.isnan(x) for x in W.basin(starts, ~rec, -1.0))


# --- the Markov chain's refinement -----------------------------------------------------------


def test_expected_visits_of_one_bin_is_a_geometric_sum() -> None:
    q, H = 0.9, 50
    c = Chain(edges=[-2.0, -1.0], Q=[[q]], fail=[1 - q], counts=[10])
    assert expected_visits(c, 0, H) == pytest.approx([(1 - q ** H) / (1 - q)], rel=1e-12)


def test_refine_chain_keeps_an_exact_law_exact_and_samples_where_the_walker_lives() -> None:
    # a deterministic law on 4 bins: bin 1 <-> bin 2 forever, bins 0 and 3 fall
    edges = np.array([-2.0, -1.5, -1.0, -0.5, 0.0])

    def step(speeds, rng):
        out = np.full(len(speeds), np.nan)
        out[(speeds >= -1.5) & (speeds < -1.0)] = -0.75
        out[(speeds >= -1.0) & (speeds < -0.5)] = -1.25
        return out

    rng = np.random.default_rng(0)
    c = estimate_chain(step, edges, 3, rng)
    r = refine_chain(step, c, -1.25, 1000, 100, rng)
    np.testing.assert_array_equal(r.Q, c.Q)
    np.testing.assert_array_equal(r.fail, c.fail)
    assert r.counts.tolist() == [3, 503, 503, 3]  # 100 steps, 50 in each of the two bins
    assert mfpt_from(r, -1.25) == math.inf and mfpt_from(r, -1.75) == 1.0


def test_refinement_finds_a_rare_fall_where_the_walker_lives() -> None:
    # a walker that stays in one bin and falls there with probability 2 %, elsewhere never visited
    edges = np.linspace(-2.0, 0.0, 21)
    p = 0.02

    def step(speeds, rng):
        home = (speeds >= -1.1) & (speeds < -1.0)
        out = np.where(home, -1.05, -1.05 + 0 * speeds)
        out[home & (rng.random(len(speeds)) < p)] = np.nan
        return out

    est = []
    for seed in range(20):
        rng = np.random.default_rng(seed)
        c = estimate_chain(step, edges, 5, rng)
        est.append(mfpt_from(refine_chain(step, c, -1.05, 4000, 200, rng), -1.05))
    est = np.array(est)
    assert np.all(np.isfinite(est))
    assert np.median(est) == pytest.approx(1 / p, rel=0.15)


def test_markov_estimate_agrees_with_counted_walks_on_the_plant(setting) -> None:
    """Byl & Tedrake's estimate against walking until the fall, nominal controls under pushes of
    8 N s (falls every ~9 steps: frequent enough to count)."""
    s, plant, step_time = setting
    rc = s.cfg.robustness
    ctrl = CONTROLLERS["nominal"](s)
    steps, failed = [], []
    for i in range(150):
        d = W.push(rc, 8.0, W.walk_rng(1, "push", 0, i), 200, step_time)
        w = W.walk(plant, ctrl, s.reference, s.reference, d)
        steps.append(w.steps)
        failed.append(w.failed)
    counted = counted_mfpt(np.array(steps), np.array(failed))
    step = W.markov_step(plant, ctrl, s.reference, rc, "push", 8.0, step_time)
    rng = np.random.default_rng(3)
    chain = estimate_chain(step, np.linspace(*rc.markov_speed, rc.markov_bins + 1), 6, rng)
    chain = refine_chain(step, chain, s.reference, 1500, 200, rng)
    lo, hi = counted["ci95"]
    assert counted["falls"] > 100
    assert lo <= mfpt_from(chain, s.reference) <= hi
