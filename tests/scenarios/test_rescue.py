"""The recovery after the foot-strike (issue 22): its maps (learn/rescue.py), its policy
(scenarios/rescue.py), the filter's validation gate, the decision by root finding outside the fit's
speeds, and their config fields."""

from __future__ import annotations

import math

import numpy as np
import pytest

from deadbeat_cli.config import config_from_dict, load_config, replace
from deadbeat_cli.control import filter as kalman
from deadbeat_cli.control.reference import phase_b_target
from deadbeat_cli.errors import ConfigError
from deadbeat_cli.learn.rescue import PUSH_RANGE, STALL, fit_logistic, sample_rescue
from deadbeat_cli.robustness.controllers import once_per_step, robust_config
from deadbeat_cli.scenarios.controllers import OutsideFitController, _exact_controller, make_controller
from deadbeat_cli.scenarios.rescue import RescuePolicy, fit_rescue_policy, rescue_legs
from deadbeat_cli.sim.build import build
from deadbeat_cli.sim.fast import CompiledPlant
from deadbeat_cli.sim.step import Failure
from tests.conftest import PAPER_YAML, ROOT

ROBUST = ROOT / "configs" / "robust.yaml"
GAIT = -1.1148
BOX_LOW, BOX_HIGH = np.array([-1.5, 0.2, 0.0]), np.array([-0.7, 0.6, 1.0])


@pytest.fixture(scope="module")
def robust_cfg():
    return load_config(ROBUST)


@pytest.fixture(scope="module")
def plant(robust_cfg):
    return CompiledPlant.of(*build(robust_cfg))


# ---------------------------------------------------------------------------- the maps
def test_logistic_separates_a_quadratic_boundary():
    rng = np.random.default_rng(0)
    x = rng.uniform(-1, 1, (600, 2))
    ok = x[:, 0] ** 2 + x[:, 1] ** 2 < 0.5  # a disc: needs the quadratic terms
    m = fit_logistic(x, ok)
    pred = np.array([m.probability(v) >= 0.5 for v in x])
    assert np.mean(pred == ok) > 0.95
    assert fit_logistic(x, np.ones(600, bool)).probability(x[0]) == 1.0
    assert fit_logistic(x, np.zeros(600, bool)).probability(x[0]) == 0.0


def test_samples_label_the_kept_and_the_recovered_step_as_the_plant_does(plant, robust_cfg):
    """The sampler's rows, re-drawn and re-simulated one by one: the state at the section and both
    labels (reached mid-stance faster than STALL) are the plant's."""
    legs = [(np.array(robust_cfg.controller.rescue.posture), robust_cfg.controller.rescue.duration)]
    t, n = 0.08, 40
    X, keep, rescue = sample_rescue(plant, t, n, BOX_LOW, BOX_HIGH, legs, seed=3)
    rng = np.random.default_rng(3)
    rows = rng.uniform(BOX_LOW, BOX_HIGH, (n, 3))
    pushes = np.column_stack([rng.uniform(*PUSH_RANGE, n), np.full(n, 0.5), rng.uniform(0.0, 0.3 + t, n)])
    states, k_lab, r_lab = [], [], []
    for (s, a, p), push in zip(rows, pushes, strict=True):
        th, thd = plant.mid_stance(s)
        seen = []
        kept = plant.step(th, thd, a, p, push=push, b_sections=(t,),
                          b_policy=lambda st, seen=seen: seen.append(np.r_[st.th, st.thd]))
        if not seen:
            continue
        taken = plant.step(th, thd, a, p, push=push, b_sections=(t,), b_policy=lambda st: legs)
        states.append(seen[0])
        k_lab.append(kept.ok and kept.next_speed < -STALL)
        r_lab.append(taken.ok and taken.next_speed < -STALL)
    np.testing.assert_array_equal(X, np.array(states))
    np.testing.assert_array_equal(keep, k_lab)
    np.testing.assert_array_equal(rescue, r_lab)
    assert keep.any() and (~keep).any() and (rescue & ~keep).any()  # the recovery saves some


def test_samples_over_mismatched_robots_step_each_on_its_robot(plant, robust_cfg):
    """``controller.rescue.mismatch``: the fit stage's robots are the study's mismatched plants
    (scales within U(1 - m, 1 + m)), and the sampler steps row ``i`` on robot ``i % len``: its rows
    re-simulated one by one on that robot are the sampler's, and differ from the model's own."""
    from deadbeat_cli.stages.fit import MISMATCHED_ROBOTS, _mismatched_robots

    cfg = replace(robust_cfg, **{"controller.rescue.mismatch": 0.3})
    assert _mismatched_robots(cfg, plant, 0.0) == ()
    robots = _mismatched_robots(cfg, plant, 0.3)
    assert len(robots) == MISMATCHED_ROBOTS
    gait = cfg.nominal.foot_placement, cfg.nominal.push_off
    own = plant.step(*plant.mid_stance(GAIT), *gait).next_speed
    nxt = np.array([r.step(*r.mid_stance(GAIT), *gait).next_speed for r in robots])
    assert np.all(np.abs(nxt - own) > 1e-4) and nxt.std() > 1e-3  # 16 robots, each its own
    legs = [(np.array(cfg.controller.rescue.posture), cfg.controller.rescue.duration)]
    t, n = 0.06, 24
    X, keep, rescue = sample_rescue(plant, t, n, BOX_LOW, BOX_HIGH, legs, seed=5, robots=robots[:3])
    X0 = sample_rescue(plant, t, n, BOX_LOW, BOX_HIGH, legs, seed=5)[0]
    rng = np.random.default_rng(5)
    rows = rng.uniform(BOX_LOW, BOX_HIGH, (n, 3))
    pushes = np.column_stack([rng.uniform(*PUSH_RANGE, n), np.full(n, 0.5), rng.uniform(0.0, 0.3 + t, n)])
    states, k_lab = [], []
    for i, ((sp, a, p), push) in enumerate(zip(rows, pushes, strict=True)):
        robot = robots[i % 3]
        seen = []
        kept = robot.step(*robot.mid_stance(sp), a, p, push=push, b_sections=(t,),
                          b_policy=lambda st, seen=seen: seen.append(np.r_[st.th, st.thd]))
        if seen:
            states.append(seen[0])
            k_lab.append(kept.ok and kept.next_speed < -STALL)
    np.testing.assert_array_equal(X, np.array(states))
    np.testing.assert_array_equal(keep, k_lab)
    assert X.shape != X0.shape or np.abs(X - X0).max() > 1e-3


def test_recovery_maps_keep_an_undisturbed_step_and_recover_a_pushed_one(plant, robust_cfg):
    """Fitted on a few hundred steps per section: an undisturbed walk from the box's speeds is never
    recovered (the scenarios' steps stay as they were), and the step felled by -45 N s at 0.40 s
    is recovered and reaches mid-stance."""
    r = robust_cfg.controller.rescue
    rescue = replace(robust_cfg, **{"controller.rescue.sections": [0.04, 0.08, 0.12],
                                    "controller.rescue.samples": 400}).controller.rescue
    policy = fit_rescue_policy(plant, rescue, phase_b_target(robust_cfg.control), BOX_LOW, BOX_HIGH, seed=0)
    policy.keep_log = True
    p0 = robust_cfg.nominal.push_off
    for s in np.linspace(-1.4, -0.8, 5):
        th, thd = plant.mid_stance(s)
        plain = plant.step(th, thd, 0.375, p0)
        walked = plant.step(th, thd, 0.375, p0, b_sections=policy.sections, b_policy=policy)
        assert np.array_equal(plain.thd, walked.thd, equal_nan=True)
    assert policy.log and not any(d.rescued for d in policy.log)
    th, thd = plant.mid_stance(GAIT)
    push = np.array([-45.0, 0.5, 0.40])
    assert plant.step(th, thd, 0.375, p0, push=push).failure == Failure.FELL_BACKWARD
    saved = plant.step(th, thd, 0.375, p0, push=push, b_sections=policy.sections, b_policy=policy)
    assert saved.ok and saved.next_speed < -STALL
    assert any(d.rescued for d in policy.log)
    assert rescue_legs(r, phase_b_target(robust_cfg.control))[0][0] == r.posture


def test_back_adds_a_leg_to_phase_b_target(robust_cfg):
    r = replace(robust_cfg, **{"controller.rescue.back": 0.1}).controller.rescue
    legs = rescue_legs(r, phase_b_target(robust_cfg.control))
    assert len(legs) == 2 and legs[1] == (tuple(phase_b_target(robust_cfg.control)), 0.1)


# ---------------------------------------------------------------------------- the gate
def test_gate_drops_the_prediction_beyond_its_standard_deviations():
    prior = kalman.Estimate(-1.1, 0.01)  # std 0.1, with R = 0.01: innovation std 0.141
    near = kalman.update(prior, -1.2, 0.1, gate=3.0)
    assert near.mean == pytest.approx(-1.15) and near.variance == pytest.approx(0.005)
    far = kalman.update(prior, -0.5, 0.1, gate=3.0)  # 4.2 std: a push
    assert far.mean == -0.5 and far.variance == pytest.approx(0.01)
    assert kalman.update(prior, -0.5, 0.1).mean == pytest.approx(-0.8)  # no gate: fused


# ---------------------------------------------------------------------------- outside the fit
def test_outside_the_fit_the_model_is_root_found(plant, robust_cfg):
    """From -0.2 rad/s (the fit's speeds are -1.5 to -0.7) one step reaches the gait on the model."""
    calls = []

    def fit(speed, ref, fixed=None, height=0.0):
        calls.append(speed)
        return None

    from deadbeat_cli.control.deadbeat import bounds_from_box

    exact = _exact_controller(robust_cfg, bounds_from_box(BOX_LOW, BOX_HIGH))
    c = OutsideFitController(fit, exact, (-1.5, -0.7))
    c(-1.0, GAIT)
    assert calls == [-1.0]
    d = c(-0.2, GAIT)
    assert calls == [-1.0]
    th, thd = plant.mid_stance(-0.2)
    r = plant.step(th, thd, d.foot_placement, d.push_off)
    assert r.ok and r.next_speed == pytest.approx(GAIT, abs=1e-6)


# ---------------------------------------------------------------------------- config
@pytest.mark.parametrize("key, value", [
    ("controller.filter_gate", -1.0), ("controller.outside_fit", "guess"),
    ("controller.rescue.sections", [0.0]), ("controller.rescue.duration", 0.0),
    ("controller.rescue.samples", 3), ("robustness.robust_outside_fit", "maybe"),
])
def test_bad_values_are_one_line_config_errors(key, value):
    *path, last = key.split(".")
    data: dict = {}
    node = data
    for p in path:
        node = node.setdefault(p, {})
    node[last] = value
    with pytest.raises(ConfigError) as e:
        config_from_dict(data)
    assert key in str(e.value) and "\n" not in str(e.value)


def test_a_config_with_a_rescue_needs_its_maps_in_the_model_file(robust_cfg):
    import types

    model = types.SimpleNamespace(box=types.SimpleNamespace(low=BOX_LOW, high=BOX_HIGH),
                                  section_policy=None, rescue_policy=None, margin_model=None)
    cfg = replace(robust_cfg, **{"controller.sections": None})
    with pytest.raises(ConfigError, match="controller.rescue.sections"):
        make_controller(model, cfg)


def test_only_robust_recovers_and_the_paper_has_none(robust_cfg):
    assert load_config(PAPER_YAML).controller.rescue.sections is None
    assert once_per_step(robust_cfg, "fit").controller.rescue.sections is None
    rc = robust_config(robust_cfg).controller
    assert rc.rescue.sections and rc.outside_fit == "exact"
    assert math.isclose(rc.rescue.duration, robust_cfg.controller.rescue.duration)


def test_policy_without_a_map_at_the_time_keeps_the_plan():
    pol = RescuePolicy({}, ((( 0.0, 0.0, 0.0, -0.5), 0.2),))
    from deadbeat_cli.sim.sections import SectionState

    s = SectionState(0, 0.05, np.zeros(5), np.zeros(5), math.nan, 0.2, False, np.zeros(5), np.zeros(5), "B")
    assert pol(s) is None and pol.sections == ()


def test_fast_steps_after_forward_pushes_are_not_recovered_on_the_computed_torque_plant(robust_cfg):
    """The maps are sampled over forward pushes too (``PUSH_RANGE``): steps that a forward push in
    phase A makes fast, and that reach mid-stance kept, are kept by the policy. (Maps sampled from
    pushes of at most 10 N s forward extrapolated to a fall there and recovered 19 of 75 such steps
    of this grid, a recovery whose next step lifted the stance foot in the robustness study.)"""
    cfg = replace(robust_cfg, **{"control.tracking": "computed-torque",
                                 "controller.rescue.sections": [0.04, 0.08, 0.12, 0.16, 0.2, 0.24],
                                 "controller.rescue.samples": 1000})
    ct = CompiledPlant.of(*build(cfg))
    policy = fit_rescue_policy(ct, cfg.controller.rescue, phase_b_target(cfg.control), BOX_LOW, BOX_HIGH,
                               seed=0)
    policy.keep_log = True
    kept_ok = 0
    for s in (-1.3, -1.13):
        th, thd = ct.mid_stance(s)
        for imp in (25.0, 30.0, 35.0):
            for at in (0.05, 0.1, 0.15):
                push = np.array([imp, 0.5, at])
                if not ct.step(th, thd, 0.375, 0.27, push=push).ok:
                    continue
                kept_ok += 1
                ct.step(th, thd, 0.375, 0.27, push=push, b_sections=policy.sections, b_policy=policy)
    assert kept_ok >= 10
    assert policy.log and not any(d.rescued for d in policy.log)


def test_off_the_section_the_model_is_root_found_from_the_state(robust_cfg):
    """After a recovery the next mid-stance holds the recovery's posture, off the 1-D map's section:
    the decision is root found on the model's compiled plant from that state and one step from it
    reaches the gait speed (to 1e-6); on the section, and for a two-step plan's later steps, the fit
    decides; the closed loop hands the controller the state it reads."""
    from deadbeat_cli.control.deadbeat import bounds_from_box
    from deadbeat_cli.learn.rescue import TakeRecovery
    from deadbeat_cli.scenarios.controllers import _FromState
    from deadbeat_cli.scenarios.loop import closed_loop

    cfg = replace(robust_cfg, **{"control.tracking": "computed-torque"})
    ct = CompiledPlant.of(*build(cfg))
    legs = rescue_legs(cfg.controller.rescue, phase_b_target(cfg.control))
    th, thd = ct.mid_stance(GAIT)
    r = ct.step(th, thd, 0.375, cfg.nominal.push_off, push=np.array([-40.0, 0.5, 0.42]), b_sections=(0.02,),
                b_policy=TakeRecovery(legs))
    assert r.ok
    bounds = bounds_from_box(BOX_LOW, BOX_HIGH)
    fs = _FromState(cfg, bounds)
    assert fs.off_section(r.th, r.thd) and not fs.off_section(*ct.mid_stance(float(r.thd[1])))
    calls = []

    def fit(speed, ref, fixed=None, height=0.0):
        calls.append(speed)
        from deadbeat_cli.control.deadbeat import Decision
        return Decision(0.375, cfg.nominal.push_off, "fit", 0, math.nan, 0.375, cfg.nominal.push_off,
                        True, False, False, 0.0)

    c = OutsideFitController(fit, None, (-1.5, -0.7), fs)
    s = float(r.thd[1])
    c.sees_state(r.th, r.thd)
    d = c(s, GAIT)
    assert calls == []
    nxt = ct.step(r.th, r.thd, d.foot_placement, d.push_off)
    assert nxt.ok and nxt.next_speed == pytest.approx(GAIT, abs=1e-6)
    c(-1.0, GAIT)  # another speed (a plan's second step): the fit
    assert calls == [-1.0]
    c.sees_state(*ct.mid_stance(s))
    c(s, GAIT)
    assert calls == [-1.0, s]
    seen = []
    c2 = OutsideFitController(fit, None, (-1.5, -0.7), fs)
    c2.sees_state = lambda th_, thd_: seen.append((th_.copy(), thd_.copy()))
    list(closed_loop(ct, c2, GAIT, [GAIT], noise=[0.01]))
    np.testing.assert_array_equal(seen[0][0], th)
    assert seen[0][1][1] == GAIT + 0.01
