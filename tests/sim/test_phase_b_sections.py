"""Decisions after the foot-strike (sim/fast/sections.py, phase-B plan histories): a phase-B section
shows the policy the state and takes legs that re-plan the rest of phase B from the actual state.
Kept, nothing changes bit for bit; a re-plan to phase B's own quintic is the same step; a recovery
saves a step that a backward push after the strike fells; and the recovered step obeys the angular
momentum balance about the stance foot, with the momentum from an independent pinocchio model."""

from __future__ import annotations

import numpy as np
import pytest

from deadbeat_cli.config import load_config, replace
from deadbeat_cli.control.reference import phase_b_target
from deadbeat_cli.model.params import BipedParams
from deadbeat_cli.sim.build import build
from deadbeat_cli.sim.fast import CompiledPlant
from deadbeat_cli.sim.plant import ReferencePlant
from deadbeat_cli.sim.step import Failure
from tests.conftest import ROOT
from tests.sim.test_fast_sections import _fields

ROBUST = ROOT / "configs" / "robust.yaml"
GAIT = -1.1148  # robust.yaml's periodic gait
TIMES = tuple(round(0.01 * k, 2) for k in range(1, 26))


@pytest.fixture(scope="module")
def robust_cfg():
    return load_config(ROBUST)


@pytest.fixture(scope="module", params=("ideal", "computed-torque"))
def plant(request, robust_cfg):
    # (the plant steps sections under either tracking)
    return CompiledPlant.of(*build(replace(robust_cfg, **{"control.tracking": request.param})), work=True)


def _legs(cfg):
    r = cfg.controller.rescue
    return [(np.array(r.posture), r.duration)]


def test_keeping_the_plan_after_the_strike_is_no_sections_bit_for_bit(plant, robust_cfg) -> None:
    rng = np.random.default_rng(5)
    seen = []

    def keep(s):
        assert s.phase == "B"
        seen.append(s.time)
        return None

    for _ in range(3):
        th, thd = plant.mid_stance(rng.uniform(-1.4, -0.8))
        a, p = rng.uniform(0.3, 0.45), rng.uniform(0.1, 0.4)
        push = np.array([rng.normal(0, 15), 0.5, rng.uniform(0, 0.6)])
        for dense in (False, True):
            plain = plant.step(th, thd, a, p, push=push, dense=dense)
            kept = plant.step(th, thd, a, p, push=push, dense=dense, b_sections=TIMES, b_policy=keep)
            assert np.array_equal(_fields(plain), _fields(kept), equal_nan=True)
    assert seen


def test_replan_to_phase_b_own_quintic_is_the_same_step(plant, robust_cfg) -> None:
    """A quintic is fixed by its two ends: re-planned at 0.1 s from the state on the reference to
    the same target and end time, phase B is the same motion (to the integrator's tolerance)."""
    th, thd = plant.mid_stance(GAIT)
    plain = plant.step(th, thd, 0.375, robust_cfg.nominal.push_off)
    target = phase_b_target(robust_cfg.control)
    rest = robust_cfg.control.phase_b.duration - 0.1
    same = plant.step(th, thd, 0.375, robust_cfg.nominal.push_off, b_sections=(0.1,),
                      b_policy=lambda s: [(target, rest)])
    assert plain.ok and same.ok
    np.testing.assert_allclose(same.thd, plain.thd, atol=1e-9)
    np.testing.assert_allclose(same.step_time, plain.step_time, atol=1e-9)


def test_recovery_saves_a_step_felled_by_a_backward_push_after_the_strike(robust_cfg) -> None:
    plant = CompiledPlant.of(*build(robust_cfg), work=True)
    th, thd = plant.mid_stance(GAIT)
    a, p = 0.375, robust_cfg.nominal.push_off
    push = np.array([-45.0, 0.5, 0.40])  # 0.07 s after the strike (swing time 0.33 s)
    kept = plant.step(th, thd, a, p, push=push)
    assert kept.failure == Failure.FELL_BACKWARD
    asked = []

    def recover(s):
        asked.append(s.time)
        return _legs(robust_cfg) if s.time >= 0.08 else None

    saved = plant.step(th, thd, a, p, push=push, b_sections=TIMES, b_policy=recover)
    assert saved.ok and saved.next_speed < -0.3
    assert asked == [t for t in TIMES if t <= 0.08]  # one re-plan per step, none asked after it
    assert max(saved.peak_torque) <= 933.0


def test_reference_backend_refuses_phase_b_sections(biped) -> None:
    bp, st = biped
    th, thd = ReferencePlant(bp, st).mid_stance(-1.09)
    with pytest.raises(ValueError, match="simulator: fast"):
        ReferencePlant(bp, st).step(th, thd, 0.375, 0.18, b_sections=(0.05,), b_policy=lambda s: None)


def test_bad_legs_are_refused(robust_cfg) -> None:
    plant = CompiledPlant.of(*build(robust_cfg))
    th, thd = plant.mid_stance(GAIT)
    for legs in ([], [(np.zeros(3), 0.2)], [(np.zeros(4), 0.0)], [(np.full(4, np.nan), 0.2)]):
        with pytest.raises(ValueError, match="phase-B section"):
            plant.step(th, thd, 0.375, 0.27, b_sections=(0.05,), b_policy=lambda s, legs=legs: legs)


def test_recovered_phase_b_obeys_the_momentum_balance_by_pinocchio(robust_cfg) -> None:
    """Under ideal tracking the joint torques are internal and the ground force acts at the stance
    foot, so the angular momentum about the foot changes by gravity's moment alone,
    ``dH/dt = -M g x_com``; H and the COM from pinocchio (tests/model/test_pinocchio.py's chain), along
    the dense phase B of a pushed, recovered step, across the re-plan."""
    pin = pytest.importorskip("pinocchio")
    from tests.model.test_pinocchio import T, build_pinocchio

    params = BipedParams.from_config(robust_cfg.model)
    model, _ = build_pinocchio(params)
    data = model.createData()
    plant = CompiledPlant.of(*build(robust_cfg))
    th, thd = plant.mid_stance(GAIT)
    push = np.array([-45.0, 0.5, 0.40])
    r = plant.step(th, thd, 0.375, robust_cfg.nominal.push_off, push=push, dense=True,
                   samples_per_phase=4000, b_sections=(0.08,), b_policy=lambda s: _legs(robust_cfg))
    assert r.ok
    tr = r.trajectory
    b = (tr.phase == 1) & (tr.t > 0.40 + 0.005)  # after the push (an impulse: H jumps there)
    t, q5, qd5 = tr.t[b], tr.th[b], tr.thd[b]
    keep = np.r_[True, np.diff(t) > 1e-12]
    t, q5, qd5 = t[keep], q5[keep], qd5[keep]
    H, xc = np.empty(len(t)), np.empty(len(t))
    total = float(sum(model.inertias[i].mass for i in range(1, model.njoints)))
    for k in range(len(t)):
        q = T @ np.r_[0.0, 0.0, q5[k]]
        v = T @ np.r_[0.0, 0.0, qd5[k]]
        pin.computeCentroidalMomentum(model, data, q, v)
        pin.centerOfMass(model, data, q, v)
        c, vc = data.com[0], data.vcom[0]
        H[k] = data.hg.angular[2] + total * (c[0] * vc[1] - c[1] * vc[0])
        xc[k] = c[0]
    gravity = -total * params.g * xc
    integral = np.r_[0.0, np.cumsum(0.5 * (gravity[1:] + gravity[:-1]) * np.diff(t))]
    span = np.ptp(H)
    assert span > 1.0  # the balance is not trivially met
    np.testing.assert_allclose(H - H[0], integral, atol=1e-4 * span)  # measured: 1e-6
    assert t[0] < 0.33 + 0.08 < t[-1]  # the re-plan lies inside the checked stretch
