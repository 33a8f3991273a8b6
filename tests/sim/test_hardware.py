"""The robot's sensing and actuation layer on MuJoCo (``hardware:``, sim/fast/hardware.py): encoders
on their grid, the delay line's shift, the motors' limit and lag, and nothing at all when ideal."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("mujoco")

from deadbeat_cli.config import HardwareConfig, MujocoConfig, load_config, replace  # noqa: E402
from deadbeat_cli.errors import ConfigError  # noqa: E402
from deadbeat_cli.scenarios.loop import closed_loop  # noqa: E402
from deadbeat_cli.sim.build import simulated_plant  # noqa: E402
from deadbeat_cli.sim.fast import hardware as H  # noqa: E402

CFG = load_config("configs/robust-mujoco.yaml")
GAIT = (-1.0866, 0.375, 0.276114)


def _plant(**hw):
    return simulated_plant(replace(CFG, **{f"hardware.{k}": v for k, v in hw.items()}))


def _step(plant, dense=False, **kw):
    th, thd = plant.mid_stance(GAIT[0])
    return plant.step(th, thd, GAIT[1], GAIT[2], dense=dense, samples_per_phase=100_000, **kw)


def test_the_layer_at_ideal_values_is_the_loop_without_it_bit_for_bit() -> None:
    plain = _step(_plant())
    on = _step(_plant(control_rate=CFG.mujoco.control_rate))  # the layer on, every item ideal
    assert plain.sensed is None and on.sensed is not None
    assert np.array_equal(plain.th, on.th) and np.array_equal(plain.thd, on.thd)
    assert plain.peak_torque.tolist() == on.peak_torque.tolist()
    assert np.array_equal(on.sensed, np.concatenate([on.th, on.thd])) is False  # the last tick's
    assert np.allclose(on.sensed[5:], on.thd, atol=0.02)


def test_encoders_read_on_a_grid_of_their_resolution() -> None:
    r = 1e-3
    res = _step(_plant(encoder_resolution=r))
    assert res.ok
    joints = res.carry[H._S_QPREV + 1:H._S_QPREV + 5]  # the encoders' last readings
    assert np.allclose(joints / r, np.round(joints / r), rtol=0, atol=1e-9)
    assert not np.allclose(res.th[1:5] / r, np.round(res.th[1:5] / r), rtol=0, atol=1e-6)


def test_a_latency_of_d_shifts_the_estimate_by_d_ticks() -> None:
    hw = HardwareConfig(latency=0.003, control_rate=1000.0)
    hv = H.settings_vector(hw, MujocoConfig())
    nd = int(hv[H._H_ND])
    assert nd == 3
    hs = H.fresh_state(hv)
    qvel = np.zeros(7)
    th, thd = np.empty(5), np.empty(5)
    seen = []
    for k in range(12):
        qpos = np.zeros(7)
        qpos[2:7] = 0.01 * k + np.arange(5) * 1e-4
        H.sense(hv, hs, qpos, qvel, k * 1e-3, 0, th, thd)
        seen.append(th[0])
    sent = [0.01 * k for k in range(12)]
    assert seen[:nd] == [sent[0]] * nd  # the line starts full of the first reading
    assert np.allclose(seen[nd:], sent[:-nd], atol=1e-15)


def test_the_predictor_carries_the_delayed_estimate_to_when_the_torque_acts() -> None:
    """``hardware.predict``: under a motion of constant acceleration that the controller expects,
    the estimate read through 3 ms of latency and a 2 ms motor lag, predicted over those 5 ms, is
    the state 2 ms after the reading's tick (exact for a quadratic); without it, the state 3 ms
    before."""
    a, v0 = np.array([0.5, -2.0, 3.0, 1.0, -4.0]), np.array([0.1, -1.0, 0.4, 0.2, 0.3])

    def true(t):
        return 0.01 + v0 * t + 0.5 * a * t * t, v0 + a * t

    for predict, shift in ((True, 0.002), (False, -0.003)):
        hw = HardwareConfig(latency=0.003, control_rate=1000.0, motor_time_constant=0.002, predict=predict)
        hv = H.settings_vector(hw, MujocoConfig())
        hs = H.fresh_state(hv)
        th, thd = np.empty(5), np.empty(5)
        for k in range(10):
            t = k * 1e-3
            qpos, qvel = np.zeros(7), np.zeros(7)
            qpos[2:7], qvel[2:7] = true(t)
            hs[H._S_ACC:H._S_ACC + 5] = a  # the accelerations the controller's torques should give
            H.sense(hv, hs, qpos, qvel, t, 0, th, thd)
            if k >= 3:
                q, qd = true(t + shift)
                # th = [torso, hip_s, hip_o, knee_s, knee_o] of joint order [torso, hip0, knee0, hip1, knee1]
                order = [0, 1, 3, 2, 4]
                np.testing.assert_allclose(th, q[order], atol=1e-14)
                np.testing.assert_allclose(thd, qd[order], atol=1e-14)


def test_the_applied_torque_never_exceeds_the_limit_in_a_dense_step() -> None:
    lim = (350.0, 250.0)
    res = _step(_plant(torque_limit=list(lim)), dense=True)
    tr = res.trajectory
    assert res.ok and len(tr.t) > 2000  # every timestep
    hips, knees = np.abs(tr.torque[:, :2]), np.abs(tr.torque[:, 2:])
    assert hips.max() <= lim[0] and knees.max() <= lim[1]
    assert np.isclose(hips.max(), lim[0]) or np.isclose(knees.max(), lim[1])  # it saturated
    assert res.peak_torque[:2].max() <= lim[0] and res.peak_torque[2:].max() <= lim[1]


def test_the_motor_lag_is_first_order() -> None:
    tau_m, dt = 0.004, 0.00025
    hv = H.settings_vector(HardwareConfig(motor_time_constant=tau_m, torque_limit=(80.0, 80.0)),
                           MujocoConfig())
    cmd = np.tile([100.0, -50.0, 40.0, 0.0], (200, 1))
    out = H.actuate_sequence(hv, cmd, dt)
    t = dt * np.arange(1, 201)
    lagged = 1.0 - np.exp(-t / tau_m)
    assert np.allclose(out[:, 0], 80.0 * lagged) and np.allclose(out[:, 1], -50.0 * lagged)
    assert np.allclose(out[:, 2], 40.0 * lagged) and np.all(out[:, 3] == 0.0)


def test_a_walk_decides_on_the_estimate_and_carries_the_layer_from_step_to_step() -> None:
    plant = _plant(control_rate=1000.0, encoder_resolution=5e-5, encoder_noise=2e-4, gyro_noise=5e-4,
                   latency=0.002)
    seen = []

    def nominal(speed, ref, fixed=None):
        from deadbeat_cli.control.deadbeat import Decision

        seen.append(speed)
        return Decision(GAIT[1], GAIT[2], "nominal", 0, math.nan, GAIT[1], GAIT[2], True, False, False, 0.0)

    steps = list(closed_loop(plant, nominal, GAIT[0], [GAIT[0]] * 3))
    assert all(s.ok for s in steps)
    for k in (1, 2):
        prev = steps[k - 1].result
        assert seen[k] == prev.sensed[6] != steps[k].speed  # the estimate, not the true speed
    # the second step from the same state, with and without the first step's filters
    th, thd = steps[1].result.th, steps[1].result.thd
    a = plant.step(th, thd, GAIT[1], GAIT[2], carry=steps[1].result.carry)
    assert a.next_speed == steps[2].result.next_speed
    b = plant.step(th, thd, GAIT[1], GAIT[2])
    assert b.next_speed != a.next_speed


@pytest.mark.parametrize("changes, field", [
    ({"hardware.latency": 0.0013}, "hardware.latency"),
    ({"hardware.control_rate": 3000.0}, "hardware.control_rate"),
    ({"hardware.torque_limit": [100.0, -1.0]}, "hardware.torque_limit"),
    ({"hardware.gyro_noise": -0.1}, "hardware.gyro_noise"),
    ({"hardware.pitch_filter": -1.0}, "hardware.pitch_filter"),
])
def test_a_bad_hardware_setting_is_one_line_naming_the_field(changes, field) -> None:
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")) as e:
        replace(CFG, **changes)
    assert "\n" not in str(e.value)


def test_hardware_on_a_plant_that_does_not_model_it_is_refused_when_the_config_is_read() -> None:
    with pytest.raises(ConfigError, match=r"hardware\.encoder_noise: allowed: .*simulator: fast or mujoco"):
        replace(load_config("configs/robust.yaml"), **{"simulation.simulator": "reference",
                                                       "hardware.encoder_noise": 1e-4})
    with pytest.raises(ConfigError, match=r"hardware\.encoder_noise: allowed: .*control\.tracking: ideal"):
        replace(load_config("configs/robust.yaml"), **{"hardware.encoder_noise": 1e-4})


def test_the_study_names_the_hardware_it_walked_under() -> None:
    from deadbeat_cli.robustness.study import walked_on

    assert walked_on(CFG)["hardware"] == "ideal sensing and actuation"
    named = walked_on(load_config("configs/hardware.yaml"))["hardware"]
    assert "1000 Hz" in named and "1 ms latency" in named and "933" in named
    assert "the delay predicted" in named  # hardware.predict, the controller's side of the layer


def _hzd_walk(steps: int = 3, push: tuple | None = None, **hw):
    """``steps`` of the HZD gait on MuJoCo (its own loop, ``sim.mujoco.hzd``) under ``hardware:``
    ``hw``, the layer carried from step to step as the closed loops carry it."""
    from deadbeat_cli.control.hzd import orbit
    from deadbeat_cli.learn.hzd_design import HZD_GAIT, load_gait
    from deadbeat_cli.sim.build import build
    from deadbeat_cli.sim.mujoco.hzd import MujocoHZDPlant

    bp, _ = build(CFG)
    vc = load_gait(HZD_GAIT, bp)
    plant = MujocoHZDPlant(bp, CFG.mujoco, vc, hardware=HardwareConfig(**hw))
    th, thd = plant.mid_stance(orbit(bp, vc, 81).mid_stance_speed)
    out, carry = [], None
    for i in range(steps):
        r = plant.step(th, thd, float(vc.alpha[1, -1]), 0.0, carry=carry,
                       push=np.array(push) if push is not None and i == 0 else None)
        out.append(r)
        assert r.ok, r.failure
        th, thd, carry = r.th, r.thd, r.carry
    return out


def test_hzd_on_mujoco_under_the_layer_at_ideal_values_is_its_loop_without_it() -> None:
    """The HZD law's own loop calls the compiled layer's functions (sense, command, actuate, the
    strike's impact): at ideal values, the layer on changes nothing in the walk."""
    plain = _hzd_walk()
    on = _hzd_walk(control_rate=CFG.mujoco.control_rate)
    assert plain[-1].sensed is None and on[-1].sensed is not None
    for a, b in zip(plain, on, strict=True):
        assert np.array_equal(a.th, b.th) and np.array_equal(a.thd, b.thd)
        assert a.step_time == b.step_time and a.peak_torque.tolist() == b.peak_torque.tolist()
    assert np.allclose(on[-1].sensed[5:], on[-1].thd, atol=0.05)  # the last tick's estimate


def test_hzd_on_mujoco_reads_the_robots_senses_and_its_motors_saturate() -> None:
    """Under configs/hardware.yaml's sensing (quantised noisy encoders, IMU, 1 ms latency, motor
    lag, 1 kHz) the HZD walk differs from the true-state one and its mid-stance estimate is close to
    the true state but not it; a torque limit below the law's peak saturates and is never exceeded."""
    free = _hzd_walk()
    robot = _hzd_walk(control_rate=1000.0, latency=0.001, encoder_resolution=5e-5, encoder_noise=2e-4,
                      imu_noise=1e-3, gyro_noise=5e-4, pitch_filter=1.0, motor_time_constant=0.001)
    assert robot[-1].next_speed != free[-1].next_speed
    est = robot[-1].sensed
    assert not np.array_equal(est, np.concatenate([robot[-1].th, robot[-1].thd]))
    assert np.allclose(est[:5], robot[-1].th, atol=0.01) and abs(est[6] - robot[-1].thd[1]) < 0.05
    limit = 0.9 * float(np.max(free[0].peak_torque))
    limited = _hzd_walk(control_rate=1000.0, torque_limit=(limit, limit))
    assert all(float(np.max(r.peak_torque)) == limit for r in limited)  # saturated, never beyond


def test_a_sampled_row_starts_where_a_walking_step_ends() -> None:
    plant = _plant(control_rate=1000.0, latency=0.001, encoder_resolution=5e-5, encoder_noise=2e-4)
    s, a, p = GAIT
    th, thd = plant.mid_stance(s)
    first = plant.step(th, thd, a, p)
    start = first.thd.copy()
    start[1] = s  # the walking step's end state at the row's speed, the layer carried
    by_hand = plant.step(first.th, start, a, p, carry=first.carry)
    row = plant.evaluate(np.array([[s, a, p]]))
    assert row.next_speed[0] == by_hand.next_speed
    fresh = _plant(control_rate=1000.0, latency=0.001, encoder_resolution=5e-5, encoder_noise=2e-4,
                   warm_start=False)
    assert fresh.evaluate(np.array([[s, a, p]])).next_speed[0] == plant.step(th, thd, a, p).next_speed


def test_walks_of_different_noise_streams_meet_different_sensor_noise() -> None:
    from deadbeat_cli.control.deadbeat import Decision
    from deadbeat_cli.robustness.walks import walk_stream

    plant = _plant(control_rate=1000.0, encoder_resolution=5e-5, encoder_noise=2e-4, gyro_noise=5e-4)

    def nominal(speed, ref, fixed=None):
        return Decision(GAIT[1], GAIT[2], "nominal", 0, math.nan, GAIT[1], GAIT[2], True, False, False, 0.0)

    def sensed(stream):
        walked = closed_loop(plant, nominal, GAIT[0], [GAIT[0]] * 2, stream=stream)
        return [s.result.sensed[6] for s in walked]

    a, b = walk_stream(3131, "push", 0, 0), walk_stream(3131, "push", 0, 1)
    assert a != b and 0 not in (a, b)
    assert sensed(a) == sensed(a)  # a stream is reproducible
    assert sensed(a)[0] != sensed(b)[0] and sensed(a)[1] != sensed(b)[1]
    assert sensed(0) == [s.result.sensed[6] for s in closed_loop(plant, nominal, GAIT[0], [GAIT[0]] * 2)]
    assert sensed(a)[0] != sensed(0)[0]
    assert _plant().first_carry(a) is None  # nothing to carry without a robot's sensing


def test_the_pitch_filter_is_complementary() -> None:
    """``hardware.pitch_filter``: the torso's pitch from the gyro integrated and pulled towards the
    IMU's pitch below the crossover ``f_c`` (one axis of Mahony et al. 2008). The IMU's white noise
    passes as through a first-order low-pass (RMS ``sigma sqrt(pi f_c dt)`` at tick ``dt``, the
    noise-equivalent bandwidth), a constant gyro bias ``b`` leaves ``b / (2 pi f_c)``, and a pitch
    that moves is followed (the gyro carries it between readings); 0 reads the IMU as is."""
    dt, fc, n, sigma = 1e-3, 1.0, 40_000, 1e-3

    def errors(pitch_filter: float, imu: float, bias: float) -> np.ndarray:
        hw = HardwareConfig(control_rate=1000.0, imu_noise=imu, gyro_noise=1e-12, pitch_filter=pitch_filter)
        hv = H.settings_vector(hw, MujocoConfig())
        hs = H.fresh_state(hv)
        th, thd = np.empty(5), np.empty(5)
        H.seed_noise(7)
        out = np.empty(n)
        for k in range(n):
            t = k * dt
            qpos, qvel = np.zeros(7), np.zeros(7)
            qpos[2], qvel[2] = 0.2 * math.sin(3.0 * t), 0.6 * math.cos(3.0 * t)
            H.sense(hv, hs, qpos, qvel, t, 0, th, thd)
            hs[H._S_BIAS] = bias
            out[k] = th[0] - qpos[2]
        return out[n // 4:]

    raw = errors(0.0, sigma, 0.0)
    assert np.sqrt(np.mean(raw ** 2)) == pytest.approx(sigma, rel=0.03)
    filtered = errors(fc, sigma, 0.0)
    assert np.sqrt(np.mean(filtered ** 2)) == pytest.approx(sigma * math.sqrt(math.pi * fc * dt), rel=0.15)
    biased = errors(fc, 0.0, 0.01)
    assert np.mean(biased) == pytest.approx(0.01 / (2 * math.pi * fc), rel=0.05)
    assert np.max(np.abs(errors(fc, 0.0, 0.0))) < 1e-5  # the moving pitch followed


def _rate_errors(push_cutoff: float, jump: float, n: int = 400, noise: float = 2e-4) -> np.ndarray:
    """The hip's rate estimate minus the truth, tick by tick at 1 kHz, for a joint moving at 0.5
    rad/s whose rate jumps by ``jump`` at tick 100 (an acceleration the controller did not
    expect), read by encoders of 5e-5 rad with ``noise`` rad of white noise."""
    hw = HardwareConfig(control_rate=1000.0, encoder_resolution=5e-5, encoder_noise=noise,
                        push_cutoff=push_cutoff)
    hv = H.settings_vector(hw, MujocoConfig())
    hs = H.fresh_state(hv)
    th, thd = np.empty(5), np.empty(5)
    H.seed_noise(11)
    out, q = np.empty(n), 0.1
    for k in range(n):
        v = 0.5 + (jump if k >= 100 else 0.0)
        q += v * 1e-3
        qpos, qvel = np.zeros(7), np.zeros(7)
        qpos[3], qvel[3] = q, v
        H.sense(hv, hs, qpos, qvel, k * 1e-3, 0, th, thd)
        out[k] = hs[H._S_EV + 1] - v
    return out


def test_past_its_gate_the_observer_follows_a_push_at_push_cutoff() -> None:
    """``hardware.push_cutoff``: after a rate jump the controller did not expect (a push), the
    observer follows at the faster bandwidth once the reading is past the gate (``push_gate``
    deviations of the encoder's noise off the prediction); on noise alone the gate is not passed
    and the estimate is as quiet as without it; at ``rate_cutoff`` it is the plain observer."""
    def settle(err: np.ndarray) -> int:  # ticks after the 0.5 rad/s jump until within 10 % of it
        big = np.nonzero(np.abs(err[100:]) > 0.05)[0]
        return int(big[-1]) + 1 if len(big) else 0

    plain, fast = _rate_errors(0.0, 0.5), _rate_errors(40.0, 0.5)
    assert settle(plain) > 50 and settle(fast) < 25  # 10 Hz: about 60 ms; 40 Hz past the gate
    assert np.array_equal(_rate_errors(10.0, 0.5), plain)  # at rate_cutoff itself: the plain observer
    quiet_plain, quiet_fast = _rate_errors(0.0, 0.0, n=20_000), _rate_errors(40.0, 0.0, n=20_000)
    rms = [float(np.sqrt(np.mean(e[200:] ** 2))) for e in (quiet_plain, quiet_fast)]
    assert rms[1] < 1.05 * rms[0]
