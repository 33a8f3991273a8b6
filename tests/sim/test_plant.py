"""One plant, two backends (sim/plant.py): the compiled backend against the reference one from any
mid-stance state (all ten states off the 1-D map's section), on both tracking models.

Agreement asked for by the realistic-plant issue: equal flags, next state within 1e-7. The peak
torques and the joints' work are computed on different time grids (the reference integrator's
points, the compiled event-check grid), so they agree to the grids' resolution.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from deadbeat_cli.config import Config, replace
from deadbeat_cli.sim.build import build
from deadbeat_cli.sim.plant import ReferencePlant, make_plant
from deadbeat_cli.sim.step import StepSettings

CFG = Config()
CASES = {
    "ideal": {},
    "computed-torque matched": {"control.tracking": "computed-torque"},
    "computed-torque rest": {"control.tracking": "computed-torque", "control.reference_start": "rest"},
}
STATE_TOL = 1e-7


def _plants(case: str):
    cfg = replace(CFG, **CASES[case])
    bp, st = build(cfg)
    ref = make_plant(bp, StepSettings.from_config(replace(cfg, **{"simulation.simulator": "reference"})))
    fast = make_plant(bp, StepSettings.from_config(replace(cfg, **{"simulation.simulator": "fast"})),
                      metrics=True)
    return ref, fast


def _random_states(plant, n: int, seed: int):
    """Mid-stance states (th0 + th1 = 0) with every actuated angle and all five rates off the 1-D map."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        th, thd = plant.mid_stance(rng.uniform(-1.3, -0.9))
        th = th + np.r_[0.03, 0.0, 0.04, 0.04, 0.04] * rng.uniform(-1, 1, 5)
        th[1] = -th[0]
        thd = thd + np.r_[0.2, 0.1, 0.2, 0.2, 0.2] * rng.uniform(-1, 1, 5)
        yield th, thd, rng.uniform(0.3, 0.45), rng.uniform(0.0, 0.4)


@pytest.mark.parametrize("case", list(CASES))
def test_full_state_step_agrees_with_reference(case):
    ref, fast = _plants(case)
    ok = 0
    for th, thd, alpha, push_off in _random_states(ref, 8, seed=len(case)):
        r = ref.step(th, thd, alpha, push_off)
        f = fast.step(th, thd, alpha, push_off)
        assert f.failure == r.failure, (th, thd, alpha, push_off)
        if not r.ok:
            continue
        ok += 1
        np.testing.assert_allclose(f.th, r.th, rtol=0, atol=STATE_TOL)
        np.testing.assert_allclose(f.thd, r.thd, rtol=0, atol=STATE_TOL)
        assert f.step_time == pytest.approx(r.step_time, abs=1e-7)
        np.testing.assert_allclose(f.peak_torque, r.peak_torque, rtol=2e-3)
        assert f.joint_work == pytest.approx(r.joint_work, rel=1e-2, abs=0.05)
    assert ok >= 3  # the comparison is not vacuous


def test_dense_trajectory_agrees_with_reference():
    ref, fast = _plants("computed-torque rest")
    for th, thd, alpha, push_off in _random_states(ref, 8, seed=3):  # the first that walks
        r = ref.step(th, thd, alpha, push_off, dense=True)
        if r.ok:
            break
    f = fast.step(th, thd, alpha, push_off, dense=True)
    assert r.ok and f.ok
    tr, tf = r.trajectory, f.trajectory
    assert tf.t[0] == 0.0 and tf.t[-1] == pytest.approx(f.step_time, abs=1e-12)
    assert np.all(np.diff(tf.t) >= 0) and set(tf.phase) == {0, 1}
    assert np.all(tf.stance_x[tf.phase == 1] == pytest.approx(f.step_length))
    for k in range(2):  # the reference's dense interpolant at the compiled samples' times
        mf, mr = tf.phase == k, tr.phase == k
        for j in range(5):
            np.testing.assert_allclose(tf.th[mf, j], np.interp(tf.t[mf], tr.t[mr], tr.th[mr, j]),
                                       atol=2e-4)  # linear interpolation of 60 samples
    np.testing.assert_allclose(tf.th[-1], r.th, atol=STATE_TOL)
    assert np.abs(tf.torque).max() == pytest.approx(np.abs(tr.torque).max(), rel=1e-2)


def test_backends_registry_and_refusals():
    bp, st = build(CFG)
    with pytest.raises(ValueError, match="simulation.simulator"):
        make_plant(bp, dataclasses.replace(st, simulator="quantum"))
    ref = ReferencePlant(bp, st)
    th, thd = ref.mid_stance(-1.1)
    with pytest.raises(ValueError, match="push"):
        ref.step(th, thd, 0.375, 0.18, push=np.array([1.0, 0.3, 0.1]))
    fast = make_plant(bp, st)
    with pytest.raises(ValueError, match="mid-stance rates"):
        fast.step(th, thd[:4], 0.375, 0.18)


def test_torque_limit_saturates_the_computed_torques():
    """control.torque_limit (reference backend, computed-torque): a limit above the step's peak
    changes nothing; one below it caps every joint's torque there and changes the step."""
    cfg = replace(CFG, **{"control.tracking": "computed-torque", "simulation.simulator": "reference"})
    bp, st = build(cfg)
    free = make_plant(bp, st)
    th, thd = free.mid_stance(-1.0929)
    r = free.step(th, thd, 0.375, 0.18)
    assert r.ok
    peak = float(np.max(r.peak_torque))  # the swing hip accelerating the swing leg (phase A)
    above = make_plant(bp, dataclasses.replace(st, torque_limit=peak + 1.0)).step(th, thd, 0.375, 0.18)
    np.testing.assert_array_equal(above.thd, r.thd)
    limit = 0.95 * peak
    capped = make_plant(bp, dataclasses.replace(st, torque_limit=limit)).step(th, thd, 0.375, 0.18,
                                                                               dense=True)
    assert capped.ok and np.max(capped.peak_torque) <= limit * (1 + 1e-12)
    assert np.max(np.abs(capped.trajectory.torque)) <= limit * (1 + 1e-12)
    assert abs(capped.next_speed - r.next_speed) > 1e-6  # the saturated swing is a different step
    with pytest.raises(ValueError, match="torque_limit"):  # the compiled backend cannot saturate
        make_plant(bp, dataclasses.replace(st, simulator="fast", torque_limit=limit))
