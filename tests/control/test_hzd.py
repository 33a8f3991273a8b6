"""Hybrid zero dynamics (issue 32): the shipped gait (configs/hzd-gait.yaml) against the HZD
conditions of its source, its closed-form orbit against time integration of the zero dynamics and
of the full dynamics under input-output linearisation, and the event-based update."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from deadbeat_cli.control.hzd import (
    bezier,
    event_update,
    impact_direction,
    orbit,
    phase_rate,
    restricted_map,
    step_constraints,
)
from deadbeat_cli.learn.hzd_design import gait_figures, load_gait
from deadbeat_cli.model.dynamics import stance_dynamics, total_energy
from deadbeat_cli.model.kinematics import center_of_mass
from deadbeat_cli.sim.hzd import io_linearised_step, on_constraints, zero_dynamics_step
from tests.conftest import ROOT

PAPER_SPEED = 0.7325450581720951 / 0.5695361462090087  # m/s: the paper gait on the ideal plant


@pytest.fixture(scope="module")
def gait(biped):
    bp, _ = biped
    vc = load_gait(ROOT / "configs" / "hzd-gait.yaml", bp)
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
