"""Hybrid zero dynamics (issue 32): the shipped gait (deadbeat_cli/configs/hzd-paper.json) against
the HZD conditions of its source, its closed-form orbit against time integration of the zero
dynamics, of the full dynamics under input-output linearisation and MuJoCo, and the event-based
update."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from deadbeat_cli.config import load_config
from deadbeat_cli.control.hzd import (
    bezier,
    event_update,
    impact_direction,
    orbit,
    phase_rate,
    restricted_map,
    step_constraints,
)
from deadbeat_cli.learn.hzd_design import HZD_GAIT, gait_figures, load_gait
from deadbeat_cli.model.dynamics import stance_dynamics, total_energy
from deadbeat_cli.model.kinematics import center_of_mass
from deadbeat_cli.sim.hzd import io_linearised_step, on_constraints, zero_dynamics_step
from tests.conftest import ROOT

PAPER_SPEED = 0.7325450581720951 / 0.5695361462090087  # m/s: the paper gait on the ideal plant


@pytest.fixture(scope="module")
def gait(biped):
    bp, _ = biped
    vc = load_gait(HZD_GAIT, bp)
    o = orbit(bp, vc, 81)
    return bp, vc, o, float(o.theta_dot[0])


@settings(max_examples=30, deadline=None)
@given(coef=st.lists(st.floats(-2, 2), min_size=6, max_size=6), s=st.floats(0.01, 0.99))
def test_bezier_derivatives_are_the_polynomials(coef, s):
    a = np.array([coef])
    h = 1e-5
    d1 = (bezier(a, s + h) - bezier(a, s - h)) / (2 * h)
    d2 = (bezier(a, s + h) - 2 * bezier(a, s) + bezier(a, s - h)) / h ** 2
    assert bezier(a, s, 1) == pytest.approx(d1, abs=1e-6)
    assert bezier(a, s, 2) == pytest.approx(d2, abs=1e-3)
    assert bezier(a, 0.0)[0] == pytest.approx(coef[0]) and bezier(a, 1.0)[0] == pytest.approx(coef[-1])


def test_the_constraints_are_invariant_through_the_impact(gait):
    """The HZD condition (Westervelt et al. 2003, Theorem 3): the foot-strike (eq. 3) and the leg
    swap map the orbit's pre-impact state onto the constraints, posture and rates: y = 0 and
    y_dot = 0 after the impact to 1e-8."""
    bp, vc, o, rate = gait
    th_m = vc.q(vc.theta_minus)
    thd_m = vc.dq(vc.theta_minus) * o.theta_dot[-1]
    th_p, w = impact_direction(bp, th_m, vc.dq(vc.theta_minus))
    thd_p = w * o.theta_dot[-1]
    assert np.max(np.abs(vc.outputs(th_p))) < 1e-8
    x = phase_rate(vc, th_p, thd_p)
    assert np.max(np.abs(thd_p - vc.dq(vc.theta_plus) * x)) < 1e-8
    assert x == pytest.approx(rate, rel=1e-3)  # the closed form's rate (81-node quadrature)
    assert np.max(np.abs(vc.outputs(th_m))) < 1e-12 and np.linalg.norm(thd_m) > 0.5


def test_the_zero_dynamics_are_the_torso_row(gait):
    """sigma_dot = -m g x_com (the zero dynamics in closed form) against the unactuated row of the
    full pinned dynamics (eq. 2) along the orbit: d/dt (M_theta[0] . thd) = M[0] thdd + Mdot[0] thd."""
    bp, vc, o, _ = gait
    m = bp.masses.sum()
    for i in (5, 30, 60):
        t, td = o.zd.theta[i], o.theta_dot[i]
        th, dq, ddq = vc.q(t), vc.dq(t), vc.ddq(t)
        Mth, hth, _, _ = stance_dynamics(bp, th, dq * td)
        tdd = -(hth[0] + Mth[0] @ ddq * td ** 2) / (Mth[0] @ dq)
        thdd = ddq * td ** 2 + dq * tdd
        eps = 1e-6
        row = lambda e, t=t, td=td: stance_dynamics(bp, vc.q(t + e * td), np.zeros(5))[0][0]  # noqa: E731
        sigma_dot = row(0) @ thdd + (row(eps) - row(-eps)) / (2 * eps) @ (dq * td)
        x = center_of_mass(bp, np.concatenate([[0.0, 0.0], th]))[0]
        assert sigma_dot == pytest.approx(-m * bp.params.g * x, rel=1e-5, abs=1e-3)


def test_the_closed_form_orbit_is_the_integrated_one(gait):
    """Time integration of the zero dynamics (DOP853) from the closed form's post-impact rate:
    the same step time, the same next rate, the same mid-stance speed; its eigenvalue delta^2 is
    the integrated map's slope; on the full dynamics under IO linearisation the outputs stay on
    the constraints and the step is the same."""
    bp, vc, o, rate = gait
    r = zero_dynamics_step(bp, vc, rate)
    assert r.status == "ok"
    assert r.step_time == pytest.approx(o.step_time, rel=1e-4)
    assert phase_rate(vc, r.th, r.thd) == pytest.approx(rate, rel=1e-4)
    assert r.mid_stance_speed == pytest.approx(o.mid_stance_speed, rel=1e-3)
    h = 1e-3
    up, down = (zero_dynamics_step(bp, vc, rate * (1 + d)) for d in (h, -h))
    up, down = phase_rate(vc, up.th, up.thd), phase_rate(vc, down.th, down.thd)
    slope = (up ** 2 - down ** 2) / (rate ** 2 * ((1 + h) ** 2 - (1 - h) ** 2))
    assert slope == pytest.approx(o.zd.eigenvalue, rel=1e-6)
    full = io_linearised_step(bp, vc, *on_constraints(vc, rate))
    assert full.status == "ok" and full.max_output_error < 1e-8
    assert full.step_time == pytest.approx(r.step_time, rel=1e-7)
    assert phase_rate(vc, full.th, full.thd) == pytest.approx(phase_rate(vc, r.th, r.thd), rel=1e-7)


def test_the_joints_work_is_the_energy_gained(gait):
    """Energy balance over one step of the full dynamics: the torques' work (from the orbit's
    torques and rates, trapezoid rule) equals the change of kinetic plus potential energy from
    the start to the pre-impact state (eq. 2 conserves energy up to the joints' work)."""
    bp, vc, o, _ = gait
    thd = np.array([vc.dq(t) * td for t, td in zip(o.zd.theta, o.theta_dot, strict=True)])
    power = np.sum(o.torque * thd[:, 1:], axis=1)
    dt = np.diff(o.zd.theta) / (0.5 * (o.theta_dot[1:] + o.theta_dot[:-1]))
    work = float(np.sum(0.5 * (power[1:] + power[:-1]) * dt))
    q = lambda t: np.concatenate([[0.0, 0.0], vc.q(t)])  # noqa: E731
    e = [total_energy(bp, q(t), np.concatenate([[0.0, 0.0], r]))
         for t, r in ((o.zd.theta[0], thd[0]), (o.zd.theta[-1], thd[-1]))]
    assert work == pytest.approx(e[1] - e[0], rel=2e-3, abs=0.5)


def test_the_designed_gait_meets_the_issue(gait):
    """The paper's forward speed within 2 %, every joint within 933 N m, a foot that pushes on
    the ground, knees that do not hyperextend, a stable orbit (its eigenvalue reported)."""
    bp, vc, _, _ = gait
    f = gait_figures(bp, vc)
    assert f["speed"] == pytest.approx(PAPER_SPEED, rel=0.02)
    assert f["peak_torque"] <= 933.0
    assert f["min_normal_force"] > 0
    assert 0 < f["eigenvalue"] < 1
    assert np.all(vc.alpha[2:4] <= 1e-9)


def test_100_undisturbed_steps_on_the_ideal_plant_and_20_under_computed_torque(gait):
    bp, vc, _, rate = gait
    th, thd = on_constraints(vc, rate)
    for _ in range(100):
        out = restricted_map(bp, step_constraints(bp, vc, th, thd), phase_rate(vc, th, thd))
        assert out is not None
        th, thd = out
        assert phase_rate(vc, th, thd) == pytest.approx(rate, rel=1e-4)  # 61- against 81-node quadrature
    th, thd = on_constraints(vc, rate)
    for _ in range(20):
        r = io_linearised_step(bp, vc, th, thd)
        assert r.status == "ok" and r.peak_torque <= 933.0
        th, thd = r.th, r.thd
    assert phase_rate(vc, th, thd) == pytest.approx(rate, rel=1e-3)


@pytest.mark.parametrize("off", [0.8, 1.2])
def test_the_event_based_update_recovers_where_the_orbit_alone_is_slow(gait, off):
    """From a post-impact rate 20 % off: the update (the final swing-thigh angle, one Newton step
    on the restricted map at each impact) is back within 0.5 % in two steps; without it the
    orbit's own contraction (eigenvalue ~0.7 in zeta) leaves several percent."""
    bp, vc, o, rate = gait

    def walk(update: bool, steps: int = 2) -> float:
        th, thd = on_constraints(vc, off * rate)
        for _ in range(steps):
            u = event_update(bp, vc, th, thd, rate) if update else 0.0
            th, thd = restricted_map(bp, step_constraints(bp, vc, th, thd, u), phase_rate(vc, th, thd))
        return phase_rate(vc, th, thd) / rate - 1

    assert abs(walk(True)) < 0.005
    assert abs(walk(False)) > 0.03
    assert math.isfinite(o.zd.eigenvalue)


# ------------------------------------------------------------------ the plant the closed loops step
@pytest.fixture(scope="module")
def zd_plant(gait):
    from deadbeat_cli.sim.hzd import ZeroDynamicsPlant

    bp, vc, o, _ = gait
    return ZeroDynamicsPlant(bp, vc), vc.alpha[1, -1]


def test_the_loop_plant_walks_the_orbit(gait, zd_plant):
    """Mid-stance to mid-stance on the sweep (0.01 rad nodes): the closed form's mid-stance speed
    within 2e-4 and step time within 5e-4, 100 steps without drifting."""
    _, _, o, _ = gait
    plant, a5 = zd_plant
    th, thd = plant.mid_stance(o.mid_stance_speed)
    first = None
    for _ in range(100):
        r = plant.step(th, thd, a5, 0.0)
        assert r.ok
        first = first or r
        th, thd = r.th, r.thd
    assert first.next_speed == pytest.approx(o.mid_stance_speed, rel=2e-4)
    assert first.step_time == pytest.approx(o.step_time, rel=5e-4)
    assert r.next_speed == pytest.approx(first.next_speed, rel=2e-4)
    assert r.peak_torque.max() <= 933.0
    for within in ({"dh": 0.05}, {"sections": (0.05,)}):  # refused, not ignored
        with pytest.raises(ValueError, match="flat ground"):
            plant.step(th, thd, a5, 0.0, **within)


def test_a_push_changes_the_angular_momentum_by_its_moment(gait):
    """The ideal plant's push (``sim.fast.pushes``: impulsive torques keep the constraints) changes
    sigma by the impulse's moment about the stance foot: against ``P dx_p/dth0`` by finite
    differences of the push point (a turn of th0 turns the whole body about the foot)."""
    from deadbeat_cli.model.kinematics import point
    from deadbeat_cli.sim.hzd import _push_moment

    bp, vc, _, _ = gait
    th = vc.q(0.1)

    def x_p(t0: float) -> float:
        q = np.concatenate([[0.0, 0.0], th + np.array([t0, 0, 0, 0, 0])])
        return float(point(bp, q, "hip")[0] - 0.5 * math.sin(th[0] + t0))

    h = 1e-6
    assert _push_moment(bp, th, 8.0, 0.5) == pytest.approx(8.0 * (x_p(h) - x_p(-h)) / (2 * h), rel=1e-7)


@settings(max_examples=30, deadline=None)
@given(fs=st.floats(0.1, 0.95), fu=st.floats(0.05, 1.0), fv=st.floats(-3, 3))
def test_the_event_gains_are_deadbeat_on_the_linear_map(fs, fu, fv):
    """Ackermann's gain on ``[e, u_prev]``: ``A + B K`` nilpotent, and the closed form
    ``K = -[F_s^2, F_s F_v] / (F_s F_u + F_v)``."""
    from hypothesis import assume

    from deadbeat_cli.control.hzd import event_deadbeat_gains

    assume(abs(fs * fu + fv) > 0.05)
    k = np.array(event_deadbeat_gains(fs, fu, fv))
    A, B = np.array([[fs, fv], [0.0, 0.0]]), np.array([[fu], [1.0]])
    closed = A + B @ k[None, :]
    assert np.max(np.abs(closed @ closed)) < 1e-9 * (1 + np.max(np.abs(closed)) ** 2)
    np.testing.assert_allclose(k, -np.array([fs * fs, fs * fv]) / (fs * fu + fv), rtol=1e-9)


def test_hzd_with_its_update_recovers_from_speeds_and_pushes(gait, zd_plant):
    """The ``hzd`` controller (``control.hzd.EventUpdate``) in the closed loop of the scenarios:
    from mid-stance speeds 20 % off the orbit back within 3 % in two steps and 0.5 % in four
    (without the update 2 % is still left after four); an 8 N s push 0.2 s into the step walked
    off within 0.5 % five steps later."""
    from deadbeat_cli.control.hzd import EventUpdate
    from deadbeat_cli.scenarios.loop import closed_loop
    from deadbeat_cli.sim.hzd import event_gains

    _, _, o, _ = gait
    plant, a5 = zd_plant
    s = plant.step(*plant.mid_stance(o.mid_stance_speed), a5, 0.0).next_speed
    for _ in range(20):
        s = plant.step(*plant.mid_stance(s), a5, 0.0).next_speed
    ctrl = EventUpdate.from_slopes(s, a5, *event_gains(plant, s))
    for off in (0.8, 1.2):
        ctrl.reset()
        err = [w.result.next_speed / s - 1 for w in closed_loop(plant, ctrl, off * s, [s] * 4)]
        assert abs(err[1]) < 0.03 and abs(err[3]) < 0.005
        none = [w.result.next_speed / s - 1 for w in
                closed_loop(plant, EventUpdate(s, a5, 0.0, 0.0), off * s, [s] * 4)]
        assert abs(none[3]) > 0.02
    ctrl.reset()
    pushes = np.zeros((6, 3))
    pushes[0] = [8.0, 0.5, 0.2]
    walk = list(closed_loop(plant, ctrl, s, [s] * 6, pushes=pushes))
    assert all(w.ok for w in walk) and abs(walk[0].result.next_speed / s - 1) > 0.05
    assert abs(walk[-1].result.next_speed / s - 1) < 0.005


def test_mujoco_walks_the_hzd_orbit(gait):
    """MuJoCo (an independent engine, soft contacts, the impact through its contact solver) on the
    constraints under IO linearisation: the closed form's step time and length within 1 %, the
    outputs within 0.01 rad (the pinned model is not MuJoCo's), torques within 933 N m."""
    from deadbeat_cli.sim.mujoco.hzd import walk_mujoco

    bp, vc, o, _ = gait
    cfg = load_config(ROOT / "configs" / "robust-mujoco.yaml")
    steps = walk_mujoco(bp, cfg.mujoco, vc, o.mid_stance_speed, 3)
    assert [r.status for r in steps] == ["ok"] * 3
    for r in steps[1:]:
        assert r.step_time == pytest.approx(o.step_time, rel=0.01)
        assert r.step_length == pytest.approx(o.step_length, rel=0.01)
        assert r.mid_stance_speed == pytest.approx(o.mid_stance_speed, rel=0.03)
        assert r.max_output_error < 0.01 and r.peak_torque <= 933.0


def test_the_cli_walks_hzd_in_its_scenarios(small_model, tmp_path):
    """``deadbeat scenario perturbation --controller hzd``: its own orbit as the reference, the
    config's perturbations scaled to it, back within 0.5 % by the fifth step; stepping stones
    refused in one line (no foothold law)."""
    import csv
    import json
    import shutil

    from tests.conftest import PAPER_YAML, run_cli

    out = tmp_path / "out"
    shutil.copytree(small_model, out)
    r = run_cli("scenario", "perturbation", "--config", str(PAPER_YAML), "--out", str(out),
                "--controller", "hzd", "--no-plots", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["reference_source"] == "the HZD gait's orbit" and s["reference"] < -2.0 and not s["failed"]
    assert s["plant"] == "ideal, on the HZD constraints"
    rows = list(csv.DictReader(open(out / "scenario-perturbation" / "steps.csv")))
    assert {row["mode"] for row in rows} == {"hzd"}
    for run in {row["run"] for row in rows}:
        err = [abs(float(row["error"]) / float(row["reference"])) for row in rows if row["run"] == run]
        assert err[0] > 0.05 and max(err[4:]) < 0.005
    r = run_cli("scenario", "stepping-stones", "--config", str(PAPER_YAML), "--out", str(out),
                "--controller", "hzd", "--no-plots")
    assert r.returncode == 2 and "no foothold law" in r.stderr and "Traceback" not in r.stderr


def test_the_compiled_io_linearisation_is_the_python_one(gait):
    """The compiled HZD controller (``sim.fast.hzd.hzd_torque``: eq. 8 on the compiled
    simulator's tables, one scalar equation for the phase's acceleration) against ``sim.hzd.io_torque``
    (the pinned model of ``model.dynamics``, ``(L_g L_f y)^-1`` by matrices, ``J_dot`` by differences)
    off the constraints: the same torques to 1e-8, the same outputs, and the torques give the
    commanded output acceleration on the pinned model, the accelerations it reports."""
    from deadbeat_cli.model.dynamics import B_THETA
    from deadbeat_cli.sim.fast.hzd import hzd_torque
    from deadbeat_cli.sim.fast.tables import model_table
    from deadbeat_cli.sim.hzd import _output_jacobian, io_torque

    bp, vc, o, rate = gait
    tab, alpha = model_table(bp), np.ascontiguousarray(vc.alpha)
    rng = np.random.default_rng(32)
    for _ in range(100):
        theta = vc.theta_plus + rng.uniform(0, 1) * vc.span
        th = vc.q(theta) + rng.normal(0, 0.02, 5)
        thd = vc.dq(theta) * rate + rng.normal(0, 0.2, 5)
        tau, y, acc = np.empty(4), np.empty(4), np.empty(5)
        r = hzd_torque(tab, alpha, vc.theta_plus, vc.span, vc.l1, vc.l2, th, thd, 400.0, 40.0, tau, y, acc)
        u = io_torque(bp, vc, th, thd, 400.0, 40.0)[0]
        np.testing.assert_allclose(tau, u, rtol=1e-8, atol=1e-8 * np.abs(u).max())
        np.testing.assert_allclose(y, vc.outputs(th), atol=1e-12)
        assert r == pytest.approx(phase_rate(vc, th, thd), abs=1e-12)
        # y'' = -Kp y - Kd y' on the pinned model, J_dot thd by differences of the output Jacobian
        M, h, _, _ = stance_dynamics(bp, th, thd)
        thdd = np.linalg.solve(M, B_THETA @ tau - h)
        np.testing.assert_allclose(acc, thdd, rtol=1e-7, atol=1e-7 * np.abs(thdd).max())  # its model input
        J, eps = _output_jacobian(vc, th), 1e-6
        jdot = (_output_jacobian(vc, th + eps * thd) - _output_jacobian(vc, th - eps * thd)) @ thd / (2 * eps)
        np.testing.assert_allclose(J @ thdd + jdot, -400.0 * y - 40.0 * (J @ thd), rtol=1e-6, atol=1e-5)


def test_the_compiled_hzd_plant_is_eq2_under_the_law(gait):
    """``sim.fast.hzd.hzd_rhs`` on a robot other than the controller's model: the torques are the
    law on the model (``sim.hzd.io_torque``), the accelerations eq. 2 of the robot (``model.dynamics``:
    ``M thdd + h = B u``), the vertical ground force eq. 1's ``M_xy thdd + h_xy``."""
    from deadbeat_cli.model.dynamics import B_THETA
    from deadbeat_cli.robustness.walks import mismatched
    from deadbeat_cli.sim.fast.hzd import G_FORCE, G_MID, G_RATE, hzd_rhs
    from deadbeat_cli.sim.fast.tables import model_table
    from deadbeat_cli.sim.hzd import io_torque

    bp, vc, _, rate = gait
    robot = mismatched(bp, np.array([1.2, 0.8, 1.1, 0.9, 1.15, 0.85]))
    tab, mtab, alpha = model_table(robot), model_table(bp), np.ascontiguousarray(vc.alpha)
    rng = np.random.default_rng(5)
    for _ in range(50):
        theta = vc.theta_plus + rng.uniform(0, 1) * vc.span
        th = vc.q(theta) + rng.normal(0, 0.02, 5)
        thd = vc.dq(theta) * rate + rng.normal(0, 0.2, 5)
        xd, tau, y, g = np.empty(10), np.empty(4), np.empty(4), np.empty(5)
        hzd_rhs(tab, mtab, alpha, vc.theta_plus, vc.span, vc.l1, vc.l2, 400.0, 40.0, np.r_[th, thd], xd,
                tau, y, g)
        u = io_torque(bp, vc, th, thd, 400.0, 40.0)[0]
        np.testing.assert_allclose(tau, u, rtol=1e-8, atol=1e-8 * np.abs(u).max())
        M, h, Mxy, hxy = stance_dynamics(robot, th, thd)
        np.testing.assert_allclose(xd[:5], thd, rtol=0, atol=0)
        np.testing.assert_allclose(M @ xd[5:] + h, B_THETA @ tau, atol=1e-8 * np.abs(tau).max())
        assert g[G_FORCE] == pytest.approx((Mxy @ xd[5:] + hxy)[1], rel=1e-9)
        assert g[G_RATE] == pytest.approx(phase_rate(vc, th, thd), abs=1e-12)
        assert g[G_MID] == th[0] + th[1]


def test_a_push_on_the_hzd_plant_changes_the_foot_momentum_by_its_moment(gait):
    """``push_rates`` (finite torques: ``thd += M^-1 J^T P``): the angular momentum about the stance
    foot changes by the impulse's moment (``sim.hzd._push_moment``, ``-y_p P``) and the kinetic
    energy by ``P`` times the push point's mean horizontal speed (the impulse's work)."""
    from deadbeat_cli.control.hzd import foot_momentum
    from deadbeat_cli.model.dynamics import kinetic_energy
    from deadbeat_cli.model.kinematics import point_jacobian
    from deadbeat_cli.sim.fast.pushes import push_rates
    from deadbeat_cli.sim.fast.tables import model_table
    from deadbeat_cli.sim.hzd import _push_moment

    bp, vc, _, rate = gait
    tab = model_table(bp)
    for theta_frac, impulse, height in [(0.3, 8.0, 0.3), (0.6, -16.0, 0.0), (0.9, 30.0, 0.5)]:
        theta = vc.theta_plus + theta_frac * vc.span
        th, thd = vc.q(theta), vc.dq(theta) * rate
        after = thd.copy()
        push_rates(tab, th, after, impulse, height)
        dL = foot_momentum(bp, th, after) - foot_momentum(bp, th, thd)
        assert dL == pytest.approx(_push_moment(bp, th, impulse, height), rel=1e-9)
        q = np.r_[0.0, 0.0, th]
        jac = point_jacobian(bp, q, "hip")[0, 2:] - np.eye(5)[0] * height * math.cos(th[0])
        v0, v1 = jac @ thd, jac @ after  # the push point's horizontal speed before and after
        dE = kinetic_energy(bp, q, np.r_[0.0, 0.0, after]) - kinetic_energy(bp, q, np.r_[0.0, 0.0, thd])
        assert dE == pytest.approx(impulse * 0.5 * (v0 + v1), rel=1e-8)


def test_the_computed_torque_hzd_plant_walks_the_orbit(gait, zd_plant):
    """On the model itself from the orbit, eq. 2 under the law stays on the constraints and walks
    the zero dynamics' step (the sweep's 0.01 rad nodes against DOP853: within 0.05 %); a failure
    that holds where a phase starts is that failure; a push is damped back onto the constraints."""
    from deadbeat_cli.sim.hzd import ComputedTorqueHZDPlant, orbit_speed

    bp, vc, o, _ = gait
    zd, a5 = zd_plant
    speed, step_time = orbit_speed(zd, o.mid_stance_speed)
    ct = ComputedTorqueHZDPlant(bp, vc)
    th, thd = ct.mid_stance(speed)
    r = ct.step(th, thd, a5, 0.0)
    assert r.ok and r.next_speed == pytest.approx(speed, rel=5e-4)
    assert r.step_time == pytest.approx(step_time, rel=5e-4) and np.max(r.peak_torque) <= 933.0
    assert np.max(np.abs(vc.outputs(r.th))) < 1e-6
    walk = [r]
    for _ in range(20):
        walk.append(ct.step(walk[-1].th, walk[-1].thd, a5, 0.0))
    assert all(w.ok for w in walk) and walk[-1].next_speed == pytest.approx(speed, rel=2e-3)
    pushed = ct.step(*ct.mid_stance(speed), a5, 0.0, push=np.array([8.0, 0.3, 0.1]))
    assert pushed.ok and pushed.next_speed < speed  # faster, forward
    nxt = ct.step(pushed.th, pushed.thd, a5, 0.0)
    assert nxt.ok and np.max(np.abs(ct._vc.outputs(nxt.th))) < 1e-3
    th, thd = ct.mid_stance(speed)
    back = ct.step(th, -thd, a5, 0.0)  # moving backward at the start: fell backward at once
    assert back.status == "fell_backward" and back.failure_time == 0.0
