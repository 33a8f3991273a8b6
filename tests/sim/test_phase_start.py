"""A failure condition that already holds when a phase starts is a failure (model-notes).

Sign-change events cannot see a condition that is true at the first instant of a phase. The case
from the notes: from (-1.5 rad/s, foot placement 0.5, push-off 0.9) the vertical ground force on the
new stance foot right after the foot-strike is negative (the foot would have to pull on the ground).
It is computed here without the package's stance dynamics: phase A by angular momentum about the
stance foot (``tests/sim/test_events.py``), the foot-strike and reset by ``model.impact`` (checked
against pinocchio and momentum balances in ``tests/model``), then ``th1dd`` from the balance of
angular momentum about the new stance foot and the ground force as ``M (a_com,y + g)``.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq
from test_events import BP, M_B, P, _ang_momentum, _geometry, independent_phase_a

from deadbeat_cli.config import Config
from deadbeat_cli.model.impact import foot_strike, ideal_tracking_reset, swap_legs
from deadbeat_cli.model.kinematics import point
from deadbeat_cli.sim.fast import evaluate_points_fast, fast_step_from_speed
from deadbeat_cli.sim.step import Failure, StepSettings, simulate_step, step_from_speed

CASE = (-1.5, 0.5, 0.9)
ST = StepSettings.from_config(Config())


def _touchdown_state(speed: float, alpha: float) -> tuple[np.ndarray, np.ndarray]:
    """Pre-impact (th, thd) at the first touchdown ahead of the stance foot, independently."""
    angles = independent_phase_a(speed, alpha, t_end=0.6)
    ts = np.arange(0.2, 0.6, 1e-4)  # touchdown after the swing quintic (the case is not too short)
    y = np.array([_geometry(angles(t))[2][1] for t in ts])
    i = int(np.argmax(y <= 0))
    assert y[i] <= 0 < y[i - 1]
    t = brentq(lambda t: _geometry(angles(t))[2][1], ts[i - 1], ts[i], xtol=1e-13)
    h = 1e-7
    th = angles(t)
    thd = (angles(t + h) - angles(t - h)) / (2 * h)
    return th, thd


def _vertical_force_at_rest_controls(th: np.ndarray, th1d: float) -> float:
    """Ground force y at a phase start with th_c at rest on a quintic (zero rate and acceleration)."""
    e1 = np.eye(5)[1]
    h = 1e-6

    def a_of(th):  # H = a(th) th1dot when only th1 moves
        return _ang_momentum(th, e1)

    def y_com(th):
        coms, _, _ = _geometry(th)
        return float(M_B @ coms[:, 1]) / M_B.sum()

    coms, _, _ = _geometry(th)
    da = (a_of(th + h * e1) - a_of(th - h * e1)) / (2 * h) * th1d
    th1dd = (-P.g * float(M_B @ coms[:, 0]) - da * th1d) / a_of(th)
    dy = (y_com(th + h * e1) - y_com(th - h * e1)) / (2 * h)
    d2y = (y_com(th + h * e1) - 2 * y_com(th) + y_com(th - h * e1)) / h**2
    return float(M_B.sum() * (dy * th1dd + d2y * th1d**2 + P.g))


def test_ground_force_is_negative_right_after_the_foot_strike():
    """The physics of the case, computed independently: the new stance foot would have to pull."""
    s, a, p = CASE
    th, thd = _touchdown_state(s, a)
    imp = foot_strike(BP, th, thd, p * ST.impulse_scale)
    assert imp.contact_impulse[1] > 0  # the impulse check passes: only the phase-start force fails
    th_b, thd_b = swap_legs(th, imp.qd_plus[2:])
    thd_b = ideal_tracking_reset(BP, th_b, thd_b, np.zeros(4))
    assert thd_b[1] < 0  # not falling backward
    force = _vertical_force_at_rest_controls(th_b, thd_b[1])
    assert -80.0 < force < -40.0, force  # model-notes: about -58 N


@pytest.mark.parametrize("step", [step_from_speed, fast_step_from_speed], ids=["reference", "fast"])
def test_flight_at_the_start_of_phase_b_is_a_failure(step):
    r = step(BP, ST, *CASE)
    assert r.failure == Failure.FLIGHT
    assert r.failure_time == pytest.approx(r.swing_time, abs=1e-12)  # at the first instant of phase B


@pytest.mark.parametrize("step", [step_from_speed, fast_step_from_speed], ids=["reference", "fast"])
def test_flight_at_mid_stance_is_a_failure(step):
    """So fast at mid-stance that the centripetal need exceeds gravity: M v^2 / r > M g."""
    r = step(BP, ST, -4.0, 0.375, 0.18)
    assert r.failure == Failure.FLIGHT and r.failure_time == 0.0


def test_hip_below_ground_at_mid_stance_is_a_failure():
    """A start state with the hip under the ground: the stance knee folded so far that the thigh
    points down from the knee (hip height l2 cos 3.0 + l1 cos 0.4 = -0.035 m)."""
    th = np.array([0.0, 0.4, 0.0, 2.6, -0.5])
    assert P.l2 * np.cos(3.0) + P.l1 * np.cos(0.4) < 0
    assert point(BP, np.concatenate([[0, 0], th]), "hip")[1] < 0
    r = simulate_step(BP, ST, th, np.array([0.0, -1.0, 0.0, 0.0, 0.0]), 0.375, 0.18)
    assert r.failure == Failure.HIP_BELOW_GROUND and r.failure_time == 0.0


def test_fell_backward_at_mid_stance_is_checked_first():
    """th1dot >= 0 at mid-stance: fell backward, before any other condition."""
    for step in (step_from_speed, fast_step_from_speed):
        r = step(BP, ST, 0.0, 0.375, 0.18)
        assert r.failure == Failure.FELL_BACKWARD and r.failure_time == 0.0


def test_paper_grid_valid_count_and_reasons():
    """The paper's 891-point grid under ideal tracking: 313 valid (model-notes' independent count).

    Pinned with the failure breakdown so that a change that moves the README's table fails here.
    """
    s = np.arange(-1.5, -0.7 + 1e-9, 0.1)
    a = np.arange(0.2, 0.6 + 1e-9, 0.05)
    p = np.arange(0.0, 1.0 + 1e-9, 0.1)
    x = np.array(np.meshgrid(s, a, p, indexing="ij")).reshape(3, -1).T
    mv = evaluate_points_fast(BP, ST, x)
    counts = np.bincount(mv.failure, minlength=7)
    assert abs(int(counts[0]) - 313) <= 5
    assert counts.tolist() == [313, 55, 319, 13, 0, 191, 0]
