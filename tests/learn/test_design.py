"""The swing-reference design (learn/design.py, ``deadbeat design``) and configs/robust.yaml."""

from __future__ import annotations

import numpy as np
import pytest

from deadbeat_cli.config import load_config, replace
from deadbeat_cli.learn.design import (
    push_edges,
    push_fall_rate,
    reference_params,
    search,
    speed_edge,
)
from deadbeat_cli.robot import resolve
from deadbeat_cli.sim.build import build
from deadbeat_cli.sim.gait import find_gait
from deadbeat_cli.sim.plant import make_plant
from deadbeat_cli.sim.step import FAILURE_NAMES
from tests.conftest import ROOT, run_cli

#: the paper's gait speed on this model (docs/gait.md) and the issue's torque budget (1.2 x 778 N m)
SPEED, BUDGET = -1.11479, 933.0


def test_search_returns_a_candidate_within_budget_at_speed(paper_cfg):
    res = search(resolve(paper_cfg), speed=SPEED, budget=BUDGET, sobol=2, refine=1, iterations=4, keep=1)
    best = res.best[0]
    assert best.feasible and best.score >= res.reference.score
    assert best.max_torque <= BUDGET
    assert abs(best.mid_stance_speed - SPEED) <= 0.01 * abs(SPEED)
    assert best.basin is not None and best.basin[0] <= SPEED <= best.basin[1]
    # the paper's reference: 0.106 rad/s from its swing-too-short edge (docs/robustness.md: 0.108 at
    # the nominal push-off), 1.5 mm of clearance (model notes: 1.6)
    ref = res.reference
    assert ref.fast_edge == pytest.approx(0.107, abs=0.003) and ref.fast_edge_failure == "swing_too_short"
    assert ref.clearance == pytest.approx(1.6e-3, abs=0.2e-3)
    assert ref.params == reference_params(paper_cfg)


def test_a_swing_clearance_rules_out_the_papers_reference(paper_cfg):
    """``--clearance``: the paper's reference (1.6 mm above the ground in phase A) is feasible at
    1 mm and infeasible at 5 mm, with the reason said; robust.yaml's designed swing passes 20 mm."""
    from deadbeat_cli.learn.design import evaluate_candidate

    cfg = resolve(paper_cfg)
    ok = evaluate_candidate(cfg, reference_params(cfg), speed=SPEED, budget=BUDGET, min_clearance=0.001)
    assert ok.feasible
    bad = evaluate_candidate(cfg, reference_params(cfg), speed=SPEED, budget=BUDGET, min_clearance=0.005)
    assert not bad.feasible and "clearance" in bad.reason and "under 5 mm" in bad.reason
    robust = resolve(load_config(ROOT / "configs" / "robust.yaml"))
    designed = evaluate_candidate(robust, reference_params(robust), speed=SPEED, budget=BUDGET,
                                  min_clearance=0.02)
    assert designed.feasible and designed.clearance > 0.02


def test_edges_agree_with_direct_bracketing_on_the_simulator(paper_cfg):
    cfg = resolve(paper_cfg)
    bp, st = build(cfg)
    plant = make_plant(bp, st)
    p = cfg.nominal.push_off
    edge, code = speed_edge(plant, SPEED, 0.375, p, -1)
    # the reference simulator (scipy), not the compiled one the edge was found on
    ref = make_plant(*build(replace(cfg, **{"simulation.simulator": "reference"})))
    v = ref.evaluate(np.array([[edge + 1e-3, 0.375, p], [edge - 1e-3, 0.375, p]]))
    assert v.failure[0] == 0 and FAILURE_NAMES[int(v.failure[1])] == FAILURE_NAMES[code] == "swing_too_short"
    # the push edge: just under it the pushed step walks, just over it fails
    th, thd = plant.mid_stance(SPEED)
    g = plant.step(th, thd, 0.375, p)
    assert g.ok
    pe = push_edges(plant, np.concatenate([th, thd]), 0.375, p, g.step_time, times=8)
    size, t, code = pe["forward"]
    for f, fails in ((0.97, False), (1.03, True)):
        r = plant.step(th, thd, 0.375, p, push=np.array([[f * size, 0.5, t]]))
        assert (not r.ok) == fails
    assert FAILURE_NAMES[code] == "swing_too_short"


@pytest.mark.parametrize("flags, says", [
    (["--speed", "0.5"], "--speed"),
    (["--budget-torque", "0"], "--budget-torque"),
    (["--points", "0"], "--points"),
    (["--clearance", "-0.01"], "--clearance"),
    (["--objective", "speed"], "--objective"),
])
def test_bad_flags_one_line_exit_2(tmp_path, flags, says):
    r = run_cli("design", *flags, "--out", str(tmp_path), timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and says in r.stderr


def test_robust_yaml_walks_the_papers_speed_within_the_budget():
    cfg = resolve(load_config(ROOT / "configs" / "robust.yaml"))
    packaged = load_config(ROOT / "deadbeat_cli" / "configs" / "robust.yaml")
    assert packaged == load_config(ROOT / "configs" / "robust.yaml")
    bp, st = build(cfg)
    g = find_gait(bp, st, cfg.nominal.foot_placement, cfg.nominal.push_off,
                  speed_bracket=cfg.gait.speed_bracket)
    assert abs(g.mid_stance_speed - SPEED) <= 0.01 * abs(SPEED)
    assert np.nanmax(g.step.peak_torque) <= BUDGET


@pytest.mark.parametrize("tracking", ["ideal", "computed-torque"])
def test_friction_needed_is_the_cone_where_the_rigid_plant_starts_to_slip(tracking):
    """``friction_needed`` (from the dense trajectory's torques and eq. 1) against the rigid plant's
    own friction-cone guard (events in the integration): robust.yaml's gait step walks at 2 % above
    it and slips 2 % below; the candidate reports it."""
    from deadbeat_cli.learn.design import evaluate_candidate, friction_needed

    cfg = replace(load_config(ROOT / "configs" / "robust.yaml"), **{"control.tracking": tracking})
    bp, st = build(cfg)
    plant = make_plant(bp, st, metrics=True)
    a, p = cfg.nominal.foot_placement, cfg.nominal.push_off
    speed = find_gait(bp, st, a, p, speed_bracket=tuple(cfg.gait.speed_bracket)).mid_stance_speed
    g = plant.step(*plant.mid_stance(speed), a, p, dense=True, samples_per_phase=400)
    mu = friction_needed(bp, g.trajectory, g.impact_impulse)
    assert 0.5 < mu < 2.0, mu  # a pinned foot's push-off asks for more than a floor's 0.6-1.0
    for factor, walks in ((0.98, False), (1.02, True)):
        bp2, st2 = build(replace(cfg, **{"simulation.friction": factor * mu}))
        r = make_plant(bp2, st2).step(*plant.mid_stance(speed), a, p)
        assert r.ok == walks and (walks or FAILURE_NAMES[int(r.failure)] == "slip"), (factor, r.failure)
    cand = evaluate_candidate(cfg, reference_params(cfg), speed=speed, budget=np.inf)
    assert cand.friction_needed == pytest.approx(mu, rel=1e-3)


def test_the_push_fall_rate_is_the_fraction_of_pushed_steps_that_fail():
    """``push_fall_rate`` (what ``--objective push-rate`` scores) from the push-edge profile against
    the pushed gait step itself: 4,000 torso pushes N(0, 30) N s at uniform times, each stepped on the
    compiled plant; the fraction that fails is the profile's rate within sampling error and the
    profile's 32 times' discretisation."""
    cfg = resolve(load_config(ROOT / "configs" / "robust.yaml"))
    plant = make_plant(*build(cfg))
    p = cfg.nominal.push_off
    th, thd = plant.mid_stance(SPEED)
    g = plant.step(th, thd, 0.375, p)
    state = np.concatenate([th, thd])
    pe = push_edges(plant, state, 0.375, p, g.step_time, times=32)
    rng = np.random.default_rng(5)
    n = 4000
    pushes = np.column_stack([rng.normal(0.0, 30.0, n), np.full(n, 0.5), rng.uniform(0, g.step_time, n)])
    failed = plant.state_steps(np.repeat(state[None], n, axis=0), np.tile([0.375, p], (n, 1)),
                               pushes).failure != 0
    rate = push_fall_rate(pe["profile"], 30.0)
    se = np.sqrt(rate * (1 - rate) / n)
    assert 0.02 < rate < 0.6
    assert abs(failed.mean() - rate) < 3 * se + 0.02


def test_a_push_rate_search_keeps_the_swing_that_walks_pushes_best(paper_cfg):
    """``--objective push-rate``: every feasible candidate stepped is scored by its fall rate under
    16 N s pushes, not by the margins; the best falls least often of them, no more often than the
    config's own reference, and its score says its steps per fall."""
    from deadbeat_cli.learn.design import objective, push_rate_objective

    res = search(resolve(paper_cfg), speed=SPEED, budget=BUDGET, sobol=2, refine=1, iterations=4, keep=1,
                 score="push-rate")
    best, ref = res.best[0].summary(), res.reference.summary()
    feasible = [c for c in res.history if c.feasible]
    assert all(c.score == push_rate_objective(c) != objective(c) for c in feasible)
    assert best["push_steps_per_fall_16"] == max(c.summary()["push_steps_per_fall_16"] for c in feasible)
    assert best["push_steps_per_fall_16"] >= ref["push_steps_per_fall_16"]
    assert 10 ** best["score"] == pytest.approx(best["push_steps_per_fall_16"], rel=1e-9)
