"""Decisions within the step (sim/fast/sections.py): a section stops phase A, a policy may re-plan
the rest of it from the actual state. Unused, nothing changes bit for bit; a re-planned reference is
continuous in position, rate and acceleration; a larger foot placement chosen at a section saves a
step that an early forward push makes too short."""

from __future__ import annotations

import numpy as np
import pytest

from deadbeat_cli.config import replace
from deadbeat_cli.sim.build import build
from deadbeat_cli.sim.fast import CompiledPlant
from deadbeat_cli.sim.fast.sections import N_SEC, _initial_vector, _replan_at, _section_state
from deadbeat_cli.sim.fast.tables import _N_PH
from deadbeat_cli.sim.fast.tracking import _controlled
from deadbeat_cli.sim.plant import ReferencePlant
from deadbeat_cli.sim.step import Failure

GAIT = -1.1148
TRACKINGS = ("ideal", "computed-torque")


@pytest.fixture(scope="module", params=TRACKINGS)
def plant(request, paper_cfg):
    return CompiledPlant.of(*build(replace(paper_cfg, **{"control.tracking": request.param})), work=True)


def _fields(r) -> np.ndarray:
    vals = [r.th, r.thd, r.step_time, r.swing_time, r.phase_b_time, r.step_length, r.impact_impulse,
            r.push_off_impulse, r.failure_time, r.peak_torque, r.joint_work, r.positive_work,
            r.push_off_work, int(r.failure)]
    if r.trajectory is not None:
        t = r.trajectory
        vals += [t.t, t.th, t.thd, t.torque]
    return np.concatenate([np.ravel(np.asarray(v, float)) for v in vals])


def test_keep_the_plan_is_no_sections_bit_for_bit(plant) -> None:
    rng = np.random.default_rng(3)
    seen = []

    def keep(s):
        seen.append(s.time)
        return None

    for _ in range(8):
        th, thd = plant.mid_stance(rng.uniform(-1.4, -0.8))
        a, p = rng.uniform(0.3, 0.5), rng.uniform(0.05, 0.4)
        push = np.array([rng.normal(0, 8), 0.5, rng.uniform(0, 0.3)])
        for dense in (False, True):
            plain = plant.step(th, thd, a, p, push=push, dense=dense)
            kept = plant.step(th, thd, a, p, push=push, dense=dense, sections=(0.025, 0.05, 0.075, 0.1),
                              policy=keep)
            assert np.array_equal(_fields(plain), _fields(kept), equal_nan=True)
    assert seen  # the policy was asked


def test_new_push_off_alone_is_the_step_with_that_push_off(plant) -> None:
    th, thd = plant.mid_stance(GAIT)
    plain = plant.step(th, thd, 0.375, 0.25)
    changed = plant.step(th, thd, 0.375, 0.18, sections=(0.05,), policy=lambda s: (s.foot_placement, 0.25))
    assert np.array_equal(_fields(plain), _fields(changed), equal_nan=True)


def test_section_after_the_foot_strike_is_skipped(plant) -> None:
    th, thd = plant.mid_stance(GAIT)
    asked = []
    plant.step(th, thd, 0.375, 0.18, sections=(0.1, 0.5), policy=lambda s: asked.append(s.time))
    assert asked == [0.1]


def test_replanned_reference_is_continuous_at_the_section(plant) -> None:
    """The old and the new reference agree at the section in th_c, its rates and accelerations
    (the kernel), and the dense trajectory's torques have no jump there."""
    tab, cfg = plant.table, plant.settings
    th, thd = plant.mid_stance(GAIT)
    push = np.array([10.0, 0.5, 0.03])  # under computed torque the section state carries an error
    phh = np.empty((2, _N_PH))
    tsw = np.zeros(2)
    _initial_vector(cfg, th, thd, 0.375, phh[0])
    sec = np.empty(N_SEC)
    t = 0.075
    _section_state(tab, cfg, th, thd, phh, tsw, 1, t, push, sec)
    assert sec[-1] == 1.0
    _replan_at(cfg, sec, t, 0.45, 0.05, phh[1])
    q, qd, qdd = np.zeros(5), np.zeros(5), np.zeros(5)
    _controlled(t, phh[1], q, qd, qdd)
    ctrl = [0, 2, 3, 4]
    np.testing.assert_allclose(q[ctrl], sec[0:5][ctrl], atol=1e-14)
    np.testing.assert_allclose(qd[ctrl], sec[5:10][ctrl], atol=1e-13)
    np.testing.assert_allclose(qdd[ctrl], sec[10:15][ctrl], atol=1e-11)
    _controlled(0.2, phh[1], q, qd, qdd)  # on the new target at rest at phase A's reference end
    np.testing.assert_allclose(q[ctrl], [0.0, 0.45, 0.0, 0.0], atol=1e-14)
    np.testing.assert_allclose(np.r_[qd[ctrl], qdd[ctrl]], 0.0, atol=1e-12)

    r = plant.step(th, thd, 0.375, 0.18, push=push, dense=True, samples_per_phase=10_000,
                   sections=(t,), policy=lambda s: (0.45, s.push_off))
    assert r.ok
    tr = r.trajectory
    a = (tr.phase == 0) & (tr.t > t - 0.02) & (tr.t < t + 0.02)
    tt, tau, qc = tr.t[a], tr.torque[a], tr.th[a][:, ctrl]
    keep = np.r_[True, np.diff(tt) > 0]
    tt, tau, qc = tt[keep], tau[keep], qc[keep]
    dtau = np.abs(np.diff(tau, axis=0)) / np.diff(tt)[:, None]
    across = np.searchsorted(tt, t) - 1  # the interval that ends at the section
    assert dtau[across].max() <= 2.0 * np.delete(dtau, across, axis=0).max(axis=0).max()
    rate = np.gradient(qc, tt, axis=0)
    np.testing.assert_allclose(rate[1:-1], tr.thd[a][keep][1:-1][:, ctrl], atol=0.05)


def test_forward_push_saved_by_a_larger_foot_placement_at_a_section(paper_cfg) -> None:
    """16 N s forward at 0.05 s: the mid-stance plan's swing foot clips the ground (swing too short);
    re-planned at 0.075 s to 0.45 the step lands."""
    plant = CompiledPlant.of(*build(paper_cfg))
    th, thd = plant.mid_stance(GAIT)
    push = np.array([16.0, 0.5, 0.05])
    plain = plant.step(th, thd, 0.375, 0.18, push=push)
    assert plain.failure == Failure.SWING_TOO_SHORT
    saved = plant.step(th, thd, 0.375, 0.18, push=push, sections=(0.075,),
                       policy=lambda s: (0.45, s.push_off))
    assert saved.ok and saved.swing_time > 0.2


def test_batch_rows_match_single_steps(plant) -> None:
    x = np.array([[GAIT, 0.375, 0.45, 0.2], [-1.3, 0.4, 0.5, 0.1]])
    pushes = np.array([[12.0, 0.5, 0.04], [0.0, 0.5, 0.0]])
    out, sec = plant.section_rows(x, 0.075, pushes)
    for i in range(len(x)):
        th, thd = plant.mid_stance(x[i, 0])
        r = plant.step(th, thd, x[i, 1], 0.18, push=pushes[i], sections=(0.075,),
                       policy=lambda s, i=i: (x[i, 2], x[i, 3]))
        assert np.array_equal(out[i, 6:11], r.thd, equal_nan=True) or not r.ok
    states = plant.section_states(x[:, :2], 0.075, pushes)
    np.testing.assert_array_equal(states, sec)


def test_reference_backend_refuses_sections(biped) -> None:
    bp, st = biped
    th, thd = ReferencePlant(bp, st).mid_stance(GAIT)
    with pytest.raises(ValueError, match="simulator: fast"):
        ReferencePlant(bp, st).step(th, thd, 0.375, 0.18, sections=(0.05,), policy=lambda s: None)
