"""Footholds with heights (issue 24, item 1): the map's fourth input ``dh``, the next foothold's height
over the stance foot. Foot-strike is the swing foot coming down onto the tread beyond the riser at
``dh``; the ground under the swing foot is two treads (``sim.step.TERRAIN_EVENTS``).

Checked here: flat ground (``dh = 0``, given or not) is today's map bit for bit; both rigid backends
agree off flat ground (failure codes, next state to 1e-9); a step down releases potential energy
(the energy balance closes with ``M g dh``, and the next speed grows as the foothold drops); a
swing foot that meets the riser below the next tread stubs.
"""

from __future__ import annotations

import dataclasses
import importlib.util

import numpy as np
import pytest

from deadbeat_cli.config import Config, replace
from deadbeat_cli.model.dynamics import mass_matrix, stance_dynamics
from deadbeat_cli.model.impact import foot_strike
from deadbeat_cli.model.kinematics import segment_angles
from deadbeat_cli.sim import fast
from deadbeat_cli.sim.build import build
from deadbeat_cli.sim.fast.tables import _O_FAIL, _O_TH, _O_THD, _O_WORK
from deadbeat_cli.sim.plant import make_plant
from deadbeat_cli.sim.step import Failure, StepSettings, mid_stance_state, simulate_step

HEIGHTS = (-0.04, -0.02, 0.02, 0.04)
CONTROLS = ((-1.1148, 0.375, 0.18), (-1.0, 0.45, 0.25), (-0.9, 0.55, 0.4), (-1.1, 0.5, 0.3))


def _plants(tracking: str = "ideal"):
    cfg = replace(Config(), **{"control.tracking": tracking})
    bp, _ = build(cfg)
    ref = make_plant(bp, StepSettings.from_config(replace(cfg, **{"simulation.simulator": "reference"})))
    comp = make_plant(bp, StepSettings.from_config(replace(cfg, **{"simulation.simulator": "fast"})))
    return ref, comp


def test_flat_ground_is_todays_map_bit_for_bit():
    ref, comp = _plants()
    rng = np.random.default_rng(3)
    x = np.c_[rng.uniform(-1.5, -0.7, 60), rng.uniform(0.2, 0.6, 60), rng.uniform(0, 1, 60)]
    x4 = np.c_[x, np.zeros(len(x))]
    np.testing.assert_array_equal(comp.rows(x), comp.rows(x4))
    a, b = comp.evaluate(x), comp.evaluate(x4)
    for f in ("next_speed", "failure", "step_time", "step_length"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    th, thd = ref.mid_stance(-1.1148)
    for plant in (ref, comp):
        r0, r1 = plant.step(th, thd, 0.375, 0.18), plant.step(th, thd, 0.375, 0.18, dh=0.0)
        assert r0.ok and np.array_equal(r0.thd, r1.thd) and r0.step_time == r1.step_time


@pytest.mark.parametrize("tracking", ["ideal", "computed-torque"])
def test_backends_agree_off_flat_ground(tracking):
    ref, comp = _plants(tracking)
    ok = failed = 0
    rows = []
    for s, a, p in CONTROLS[: 4 if tracking == "ideal" else 2]:
        th, thd = ref.mid_stance(s)
        for dh in HEIGHTS:
            r = ref.step(th, thd, a, p, dh=dh)
            c = comp.step(th, thd, a, p, dh=dh)
            assert c.failure == r.failure, (s, a, p, dh, r.status, c.status)
            rows.append((s, a, p, dh))
            if not r.ok:
                failed += 1
                assert c.failure_time == pytest.approx(r.failure_time, abs=1e-6)
                continue
            ok += 1
            np.testing.assert_allclose(c.th, r.th, rtol=0, atol=1e-9)
            np.testing.assert_allclose(c.thd, r.thd, rtol=0, atol=1e-9)
            assert c.step_length == pytest.approx(r.step_length, abs=1e-9)
            assert c.step_time == pytest.approx(r.step_time, abs=1e-9)
    assert ok >= 4 and failed >= 2  # both kinds compared
    # the batch of (N, 4) rows is the step, bit for bit
    mv = comp.evaluate(np.array(rows))
    for i, (s, a, p, dh) in enumerate(rows):
        th, thd = comp.mid_stance(s)
        c = comp.step(th, thd, a, p, dh=dh)
        assert mv.failure[i] == c.failure
        assert np.array_equal(mv.next_speed[i], c.next_speed, equal_nan=True)


def test_a_step_down_is_faster_and_its_energy_balance_closes():
    """The potential energy M g |dh| a step down releases shows up in the next step's speed, and
    ``E(next) + M g dh - E(start) = W_joints + dKE(foot-strike)`` (energies about the stance foot)."""
    ref, comp = _plants()
    bp, st = ref.biped, ref.settings
    s, a, p = -1.1148, 0.375, 0.18
    dhs = np.array([-0.04, -0.03, -0.02, -0.01, 0.0, 0.005, 0.01])
    x = np.c_[np.tile([s, a, p], (len(dhs), 1)), dhs]
    mv = comp.evaluate(x)
    assert np.all(mv.valid)
    assert np.all(np.diff(mv.next_speed) > 0)  # th1dot < 0: a lower foothold gives a faster step
    assert np.all(np.diff(mv.step_length) < 0)  # and a longer one (the foot falls further)

    def energy(th, thd):
        M = stance_dynamics(bp, th, thd)[0]
        y = bp.com_coeffs @ -np.cos(segment_angles(th))
        return 0.5 * thd @ M @ thd + bp.params.g * float(bp.masses @ y)

    rows = fast.fast_step_rows(bp, st, x, work=True)
    mg = float(bp.masses.sum()) * bp.params.g
    th0, thd0 = mid_stance_state(st, s)
    for dh, row in zip(dhs, rows, strict=True):
        assert row[_O_FAIL] == 0
        traj = simulate_step(bp, st, th0, thd0, a, p, dense=True, samples_per_phase=50, dh=dh).trajectory
        last = np.flatnonzero(traj.phase == 0)[-1]
        ths, thds = traj.th[last], traj.thd[last]
        imp = foot_strike(bp, ths, thds, p * st.impulse_scale)
        M7 = mass_matrix(bp, np.concatenate([[0.0, 0.0], ths]))
        qd = np.concatenate([[0.0, 0.0], thds])
        dke = 0.5 * imp.qd_plus @ M7 @ imp.qd_plus - 0.5 * qd @ M7 @ qd
        balance = energy(row[_O_TH:_O_TH + 5], row[_O_THD:_O_THD + 5]) + mg * dh - energy(th0, thd0) - dke
        assert row[_O_WORK] == pytest.approx(balance, abs=0.05)


def test_a_swing_foot_below_the_next_tread_at_the_riser_stubs():
    """On the gait the swing foot passes the riser (0.37 m ahead, half the step) about 1 cm high:
    a 2 cm step up stubs there, on both backends; with the riser at 0.6 m (the foot 3.9 cm high
    there) the same step lands, and a 3.5 mm step up (over the riser) lands with the default."""
    ref, comp = _plants()
    th, thd = ref.mid_stance(-1.1148)
    for plant in (ref, comp):
        r = plant.step(th, thd, 0.375, 0.18, dh=0.02)
        assert r.failure == Failure.STUBBING and 0.1 < r.failure_time < 0.15  # at the riser, mid-swing
        assert plant.step(th, thd, 0.375, 0.18, dh=0.0035).ok
    st_far = dataclasses.replace(ref.settings, riser=0.6)
    far = [make_plant(ref.biped, dataclasses.replace(st_far, simulator=k)) for k in ("reference", "fast")]
    r_ref, r_fast = (pl.step(th, thd, 0.375, 0.18, dh=0.02) for pl in far)
    assert r_ref.ok and r_fast.ok
    assert r_fast.next_speed == pytest.approx(r_ref.next_speed, abs=1e-9)


def test_sections_and_mujoco_stay_on_flat_ground():
    _, comp = _plants()
    th, thd = comp.mid_stance(-1.1148)
    with pytest.raises(ValueError, match="flat ground"):
        comp.step(th, thd, 0.375, 0.18, dh=0.01, sections=(0.1,), policy=lambda s: None)
    with pytest.raises(ValueError, match="3 columns"):
        comp.evaluate(np.zeros((2, 5)))
    if importlib.util.find_spec("mujoco") is None:
        return
    cfg = replace(Config(), **{"simulation.simulator": "mujoco", "control.tracking": "computed-torque"})
    bp, st = build(cfg)
    mj = make_plant(bp, st)
    with pytest.raises(ValueError, match="needs simulation.simulator: fast or reference"):
        mj.step(th, thd, 0.375, 0.18, dh=0.01)
    with pytest.raises(ValueError, match="needs simulation.simulator: fast or reference"):
        mj.evaluate(np.array([[-1.1148, 0.375, 0.18, 0.01]]))


def test_a_trailing_foot_that_scuffs_the_upper_treads_edge_stubs():
    """Stepping down, the trailing foot swings through over the tread it leaves (``-dh`` above the
    new stance foot) until the riser: from (-1.0, 0.45, 0.25) it passes the riser 3 mm above the
    upper tread at dh = -3.5 cm and dips into it at -4 cm, in phase B, on both backends."""
    ref, comp = _plants()
    th, thd = ref.mid_stance(-1.0)
    for plant in (ref, comp):
        assert plant.step(th, thd, 0.45, 0.25, dh=-0.035).ok
        r = plant.step(th, thd, 0.45, 0.25, dh=-0.04)
        assert r.failure == Failure.STUBBING and r.failure_time > r.swing_time > 0.2


def test_the_riser_is_half_the_nominal_flat_step():
    bp, st = build(Config())
    assert st.riser == pytest.approx(1.0 * np.sin(0.375))
    _, st_auto = build(replace(Config(), **{"nominal.foot_placement": "auto"}))
    assert st_auto.riser == pytest.approx(np.sin(0.4))  # the middle of sample.foot_placement
