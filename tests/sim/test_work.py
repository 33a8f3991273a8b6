"""The compiled simulator's mechanical work (sim/fast/dynamics.py ``_power`` and the impulses): the step's
energy balance closes, ``E(next mid-stance) - E(mid-stance) = W_joints + dKE(foot-strike)``, with
the energies and the foot-strike computed by the Python model (model/dynamics, model/impact)."""

from __future__ import annotations

import numpy as np
import pytest

from deadbeat_cli.model.dynamics import mass_matrix, stance_dynamics
from deadbeat_cli.model.impact import foot_strike
from deadbeat_cli.model.kinematics import point_jacobian, segment_angles
from deadbeat_cli.sim import fast
from deadbeat_cli.sim.fast.tables import _O_FAIL, _O_PEAK, _O_POWORK, _O_PWORK, _O_TH, _O_THD, _O_WORK
from deadbeat_cli.sim.step import mid_stance_state, simulate_step

X = np.array([[-1.1148, 0.375, 0.18], [-0.9, 0.35, 0.3], [-1.3, 0.42, 0.05], [-1.0, 0.3, 0.0],
              [-1.2, 0.4, 0.25], [-1.05, 0.36, 0.12]])


def _energy(bp, th, thd) -> float:
    """Kinetic plus potential energy with the stance foot pinned at the origin (ground at y = 0)."""
    M = stance_dynamics(bp, th, thd)[0]
    a = segment_angles(th)
    y = bp.com_coeffs @ -np.cos(a)
    return 0.5 * thd @ M @ thd + bp.params.g * float(bp.masses @ y)


def _strike_state(bp, st, s, a, p):
    th, thd = mid_stance_state(st, s)
    traj = simulate_step(bp, st, th, thd, a, p, dense=True, samples_per_phase=50).trajectory
    last = np.flatnonzero(traj.phase == 0)[-1]
    return traj.th[last], traj.thd[last]


@pytest.mark.parametrize("tracking", ["ideal", "computed-torque"])
def test_energy_balance_of_a_step_closes(biped, tracking) -> None:
    from dataclasses import replace

    bp, st = biped
    st = replace(st, tracking=tracking, simulator="reference")
    rows = fast.fast_step_rows(bp, st, X, work=True)
    ok = rows[:, _O_FAIL] == 0
    assert ok.sum() >= 3  # (computed-torque: some of these starts fall)
    for (s, a, p), row in zip(X[ok], rows[ok], strict=True):
        th0, thd0 = mid_stance_state(st, s)
        th1, thd1 = row[_O_TH:_O_TH + 5], row[_O_THD:_O_THD + 5]
        # the foot-strike's kinetic energy jump, from the Python impact model
        ths, thds = _strike_state(bp, st, s, a, p)
        q = np.concatenate([[0.0, 0.0], ths])
        qd_minus = np.concatenate([[0.0, 0.0], thds])
        imp = foot_strike(bp, ths, thds, p * st.impulse_scale)
        M7 = mass_matrix(bp, q)
        dKE = 0.5 * imp.qd_plus @ M7 @ imp.qd_plus - 0.5 * qd_minus @ M7 @ qd_minus
        balance = _energy(bp, th1, thd1) - _energy(bp, th0, thd0) - dKE
        assert row[_O_WORK] == pytest.approx(balance, abs=2e-3 * row[_O_PWORK])
        # impulses do work I . (v- + v+) / 2: the push-off at C1 (at rest before) and the plastic
        # strike at C2 (at rest after) make up the jump
        v2_minus = point_jacobian(bp, q, "swing_foot") @ qd_minus
        assert row[_O_POWORK] + 0.5 * imp.contact_impulse @ v2_minus == pytest.approx(dKE, abs=1e-6)
        assert row[_O_POWORK] >= 0.0 and (p > 0) == (row[_O_POWORK] > 0)
        assert row[_O_PWORK] >= max(row[_O_WORK], 0.0)


def test_work_is_off_unless_asked_and_changes_nothing_else(biped) -> None:
    bp, st = biped
    plain = fast.fast_step_rows(bp, st, X)
    worked = fast.fast_step_rows(bp, st, X, work=True)
    cols = [_O_WORK, _O_PWORK, *range(_O_PEAK, _O_PEAK + 4)]
    assert np.all(np.isnan(plain[:, cols])) and np.all(np.isfinite(worked[:, cols]))
    keep = np.setdiff1d(np.arange(fast.N_OUT), cols)
    np.testing.assert_array_equal(plain[:, keep], worked[:, keep])
