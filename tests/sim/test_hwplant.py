"""The compiled rigid plant under ``hardware:`` (sim/fast/hwloop.py, hwplant.py): all of eq. 2 under the
torques the motors hold, checked against the model's eq. 2 and against the closed-form tracking of
eq. 8 that it must approach as its clock gets fast (paper 4.1); its motors' limit; the refusals."""

from __future__ import annotations

import numpy as np
import pytest

from deadbeat_cli.config import load_config, replace
from deadbeat_cli.errors import ConfigError
from deadbeat_cli.model.dynamics import B_THETA, stance_dynamics, total_energy
from deadbeat_cli.sim.build import build, simulated_plant
from deadbeat_cli.sim.fast import CompiledPlant, model_table
from deadbeat_cli.sim.fast.dynamics import forward_dynamics
from deadbeat_cli.sim.fast.hwplant import HardwarePlant

CFG = replace(load_config("configs/paper.yaml"), **{"control.tracking": "computed-torque"})
SPEED = -1.09


def _hw(**changes) -> HardwarePlant:
    plant = simulated_plant(replace(CFG, **changes))
    assert isinstance(plant, HardwarePlant)
    return plant


def _step(plant, dense: bool = False):
    th, thd = plant.mid_stance(SPEED)
    return plant.step(th, thd, CFG.nominal.foot_placement, CFG.nominal.push_off, dense=dense,
                      samples_per_phase=100_000)


def test_forward_dynamics_solves_eq_2_of_the_model() -> None:
    bp, _ = build(CFG)
    tab = model_table(bp)
    rng = np.random.default_rng(3)
    for _ in range(5):
        th, thd, tau = rng.normal(0, 0.5, 5), rng.normal(0, 2.0, 5), rng.normal(0, 300.0, 4)
        thdd = np.empty(5)
        forward_dynamics(tab, th, thd, tau, thdd)
        M, h, _, _ = stance_dynamics(bp, th, thd)
        assert np.allclose(M @ thdd + h, B_THETA @ tau, rtol=1e-10, atol=1e-8)


def test_held_torques_approach_the_closed_form_as_the_clock_gets_fast() -> None:
    """eq. 7's torques held over each tick (sensing exact, no delay) integrated through eq. 2 give
    the closed-form computed-torque step (the tracking error's equation, ``sim.fast.tracking``) to
    first order in the tick: 5x faster, about 5x closer."""
    closed = _step(CompiledPlant.of(*build(CFG)))
    errors = []
    for dt in (2.5e-4, 5e-5):
        plant = _hw(**{"mujoco.timestep": dt, "mujoco.control_rate": 1 / dt,
                       "hardware.torque_limit": [1e9, 1e9]})  # the layer on, its motors unbounded
        res = _step(plant)
        assert res.ok and res.sensed is not None and res.carry is not None
        errors.append(abs(res.thd[1] - closed.thd[1]) / abs(closed.thd[1]))
        assert abs(res.step_time - closed.step_time) < 4 * dt
    assert errors[1] < 5e-5
    assert 3.0 < errors[0] / errors[1] < 7.0


def test_the_applied_torque_saturates_at_the_limit_and_never_exceeds_it() -> None:
    peak = _step(_hw(**{"hardware.torque_limit": [1e9, 1e9]})).peak_torque
    limit = 0.9 * float(peak.max())  # (at 0.85 the swing lands too early)
    res = _step(_hw(**{"hardware.torque_limit": [limit, limit]}), dense=True)
    assert res.ok
    torque = np.abs(res.trajectory.torque)
    assert torque.max() <= limit * (1 + 1e-12)
    assert np.isclose(torque.max(), limit) and res.peak_torque.max() <= limit * (1 + 1e-12)


def test_a_walk_decides_on_the_estimate_and_carries_the_layer() -> None:
    """Under a robot's sensing the controller's estimate is not the state, and a walk's steps carry
    the layer (its filters, delay line and motors) from one to the next."""
    cfg = replace(CFG, **{"hardware.control_rate": 1000.0, "hardware.latency": 0.001,
                          "hardware.encoder_resolution": 5e-5, "hardware.encoder_noise": 2e-4,
                          "hardware.gyro_noise": 5e-4, "hardware.imu_noise": 1e-3})
    plant = simulated_plant(cfg)
    res = _step(plant)
    assert res.ok
    assert not np.allclose(res.sensed, np.concatenate([res.th, res.thd]), atol=1e-9)
    assert np.allclose(res.sensed[5:], res.thd, atol=0.05)
    th, thd, carry = res.th, res.thd, res.carry
    for _ in range(3):
        kept = carry.copy()
        nxt = plant.step(th, thd, CFG.nominal.foot_placement, CFG.nominal.push_off, carry=carry)
        assert nxt.ok and np.array_equal(carry, kept)  # the step copied the carry it was given
        assert not np.array_equal(nxt.carry, carry)
        th, thd, carry = nxt.th, nxt.thd, nxt.carry


@pytest.mark.parametrize(("changes", "field"), [
    ({"control.tracking": "ideal", "hardware.latency": 0.00025}, "hardware.latency"),
    ({"hardware.latency": 0.00025, "controller.sections": [0.1]}, "controller.sections"),
])
def test_what_the_rigid_loop_cannot_do_is_refused_when_the_config_is_read(changes, field) -> None:
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        replace(CFG, **changes)



def test_design_which_reads_the_closed_form_refuses_the_hardware_loop(tmp_path) -> None:
    from deadbeat_cli.errors import UserError
    from deadbeat_cli.stages.design import design_stage

    with pytest.raises(UserError, match="simulation.simulator: fast under hardware:"):
        design_stage(replace(CFG, **{"hardware.latency": 0.00025}), tmp_path)
    assert not any(tmp_path.iterdir())


def test_the_study_sizes_the_hardware_loop_as_the_slow_plant_it_is() -> None:
    from deadbeat_cli.robot import resolve

    assert resolve(CFG).robustness.walks == 20
    assert resolve(replace(CFG, **{"hardware.latency": 0.00025})).robustness.walks == 4


def test_the_energy_the_motors_put_in_is_the_energy_the_robot_gains() -> None:
    """Over each timestep of phase A (no impact, no push) the biped's energy (``model.dynamics``:
    the floating base's mass matrix and the COMs' heights, another code path than eq. 2's kernels)
    changes by the work of the torques held over it, ``tau . (joint angles' change)``."""
    bp, _ = build(CFG)
    res = _step(_hw(**{"hardware.control_rate": 1000.0, "hardware.latency": 0.001,
                       "hardware.motor_time_constant": 0.001, "hardware.torque_limit": [933.0, 933.0]}),
                dense=True)
    tr = res.trajectory
    a = np.flatnonzero(tr.phase == 0)
    energy = np.array([total_energy(bp, np.r_[0.0, 0.0, tr.th[k]], np.r_[0.0, 0.0, tr.thd[k]]) for k in a])
    work = np.array([tr.torque[k] @ (tr.th[k + 1, 1:] - tr.th[k, 1:]) for k in a[:-1]])
    assert np.ptp(energy) > 10.0 and np.abs(work).sum() > 10.0  # the motors do work
    assert np.allclose(np.diff(energy), work, rtol=0, atol=1e-9 * np.abs(work).sum())
