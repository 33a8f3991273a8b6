"""Decisions within phase A on MuJoCo (``controller.sections``): the loop records the controller's
reading at each section and, where the policy answers, the step is run again with the swing
re-planned from that reading (``sim.mujoco.plant.MujocoPlant._within_a``)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

from deadbeat_cli.config import Config, load_config, replace  # noqa: E402
from deadbeat_cli.errors import ConfigError  # noqa: E402
from deadbeat_cli.sim.build import build, simulated_plant  # noqa: E402
from deadbeat_cli.sim.mujoco.plant import MujocoPlant  # noqa: E402

CFG = replace(Config(), **{"control.tracking": "computed-torque", "simulation.simulator": "fast"})
GAIT = (-1.1148, 0.375, 0.18)
PUSH = np.array([-6.0, 0.5, 0.01])  # a backward push before the sections


@pytest.fixture(scope="module")
def plant():
    return MujocoPlant(*build(CFG))


def _rows(plant: MujocoPlant, k: int) -> np.ndarray:
    return plant._recorded(k).copy()


def test_sections_that_keep_the_plan_leave_the_step_bit_for_bit_and_see_the_state_there(plant) -> None:
    th, thd = plant.mid_stance(GAIT[0])
    free = plant.step(th, thd, *GAIT[1:], push=PUSH)
    rows = [_rows(plant, k) for k in range(2)]
    seen = []
    kept = plant.step(th, thd, *GAIT[1:], push=PUSH, sections=(0.02, 0.05), policy=lambda s: seen.append(s))
    assert kept.ok and free.ok
    np.testing.assert_array_equal(kept.thd, free.thd)
    assert kept.step_time == free.step_time
    for k in range(2):
        np.testing.assert_array_equal(_rows(plant, k), rows[k])
    assert [s.time for s in seen] == [0.02, 0.05] and not any(s.replanned for s in seen)
    a = rows[0]
    for s in seen:  # ideal sensing: the reading is the true state at the section's control tick
        i = int(np.flatnonzero(a[:, 0] >= s.time - 1e-12)[0])
        np.testing.assert_array_equal(s.th, a[i, 1:6])
        np.testing.assert_array_equal(s.thd, a[i, 6:11])
        assert (s.foot_placement, s.push_off) == GAIT[1:]
    np.testing.assert_array_equal(seen[0].start_th, th)
    np.testing.assert_array_equal(seen[0].start_thd, thd)


def test_a_replan_lands_the_swing_foot_where_it_asks_from_the_section_on(plant) -> None:
    """Re-planned at 50 ms from 0.375 to 0.42 with a new push-off: the timesteps before the
    section's tick are the kept step's, bit for bit; the swing thigh reaches the new foot placement
    at the strike (relative angle th2, within the tracking error the kept step shows at 0.375); the
    new push-off is the impulse applied; a second section after the re-plan sees ``replanned``."""
    th, thd = plant.mid_stance(GAIT[0])
    kept = plant.step(th, thd, *GAIT[1:], push=PUSH)
    before = _rows(plant, 0)
    seen = []

    def policy(s):
        seen.append(s)
        return (0.42, 0.25) if s.index == 0 else None

    r = plant.step(th, thd, *GAIT[1:], push=PUSH, sections=(0.05, 0.1), policy=policy)
    after = _rows(plant, 0)
    tick = int(np.flatnonzero(before[:, 0] >= 0.05 - 1e-12)[0])
    np.testing.assert_array_equal(after[:tick + 1, :11], before[:tick + 1, :11])
    assert not np.array_equal(after[tick + 1:tick + 40, 11:15], before[tick + 1:tick + 40, 11:15])
    kept_err = abs(before[-1, 3] - GAIT[1])
    assert kept_err < 0.01
    assert abs(after[-1, 3] - 0.42) < kept_err + 0.005
    assert abs(after[-1, 3] - before[-1, 3]) > 0.035
    ratio = np.linalg.norm(r.push_off_impulse) / np.linalg.norm(kept.push_off_impulse)
    assert ratio == pytest.approx(0.25 / 0.18, rel=1e-12)
    assert [s.replanned for s in seen] == [False, True]
    assert seen[1].foot_placement == 0.42 and seen[1].push_off == 0.25
    assert r.ok and r.next_speed != kept.next_speed


def test_under_hardware_the_run_again_reads_the_same_sensors_up_to_the_section() -> None:
    """configs/hardware.yaml (encoders, IMU, 1 ms latency, saturating lagged motors): the step run
    again from the re-plan meets the same sensor noise, so it is the kept step up to the section."""
    plant = simulated_plant(load_config("configs/hardware.yaml"), metrics=False)
    th, thd = plant.mid_stance(-1.0819)
    carry = plant.first_carry(2)
    kept = plant.step(th, thd, 0.375, 0.268225, push=PUSH, carry=carry)
    before = _rows(plant, 0)
    seen = []
    r = plant.step(th, thd, 0.375, 0.268225, push=PUSH, carry=carry, sections=(0.05,),
                   policy=lambda s: seen.append(s) or (0.40, 0.268225))
    after = _rows(plant, 0)
    tick = int(np.flatnonzero(before[:, 0] >= 0.05 - 1e-12)[0])
    np.testing.assert_array_equal(after[:tick], before[:tick])  # (row tick: the motors' new torque)
    np.testing.assert_array_equal(after[tick, :11], before[tick, :11])
    assert not np.array_equal(after[tick + 1:tick + 40, 11:15], before[tick + 1:tick + 40, 11:15])
    # the policy saw the controller's estimate (quantised, filtered, 1 ms late), not the true state
    assert not np.array_equal(seen[0].thd, before[tick, 6:11])
    assert np.max(np.abs(seen[0].th - before[tick, 1:6])) < 5e-3
    assert np.max(np.abs(seen[0].thd - before[tick, 6:11])) < 0.2
    assert r.ok and kept.ok and r.next_speed != kept.next_speed


def test_the_section_samplers_read_the_state_the_step_reads(plant) -> None:
    """``section_states`` / ``section_rows`` (``learn.sections.sample_section``'s inputs) are the
    state a step with sections reads there, and the re-planned step's row."""
    x = np.array([[GAIT[0], GAIT[1]]])
    push = PUSH[None, :]
    sec = plant.section_states(x, 0.05, push)[0]
    seen = []
    plant.step(*plant.mid_stance(GAIT[0]), *GAIT[1:], push=PUSH, sections=(0.05,),
               policy=lambda s: seen.append(s))
    np.testing.assert_array_equal(sec[0:5], seen[0].th)
    np.testing.assert_array_equal(sec[5:10], seen[0].thd)
    assert sec[-1] == 1.0
    out, sec2 = plant.section_rows(np.array([[GAIT[0], GAIT[1], 0.42, 0.25]]), 0.05, push)
    np.testing.assert_array_equal(sec2[0], sec)
    r = plant.step(*plant.mid_stance(GAIT[0]), *GAIT[1:], push=PUSH, sections=(0.05,),
                   policy=lambda s: (0.42, 0.25))
    assert out[0, 7] == r.next_speed
    assert plant.section_states(x, 0.6)[0, -1] == 0.0  # past the strike: not reached
    free = plant.undisturbed_section(*plant.mid_stance(GAIT[0]), GAIT[1], 0.05)
    np.testing.assert_array_equal(free, plant.section_states(x, 0.05)[0])
    assert free[6] < sec[6]  # the backward push before the section slowed th1dot (negative: forward)
    assert plant.undisturbed_section(*plant.mid_stance(GAIT[0]), GAIT[1], 0.6) is None


def test_phase_a_sections_are_taken_on_mujoco_and_refused_where_the_loop_cannot_stop() -> None:
    on = replace(CFG, **{"simulation.simulator": "mujoco", "controller.sections": [0.05]})
    assert on.controller.sections == (0.05,)
    hw = load_config("configs/hardware-compiled.yaml")
    with pytest.raises(ConfigError, match=r"controller\.sections"):
        replace(hw, **{"controller.sections": [0.05]})
