"""An external push on the torso (sim/fast/pushes.py ``_push``): under ideal tracking the impulse changes the
angular momentum about the stance foot by its moment; under computed torque it jumps every rate by
M^-1 J^T P; zero changes nothing, a push at foot-strike is applied once."""

from __future__ import annotations

import numpy as np
import pytest

from deadbeat_cli.model.kinematics import ANGLE_MATRIX, BODY_ANGLE, segment_angles
from deadbeat_cli.sim import fast
from deadbeat_cli.sim.fast.tables import _O_PUSHED, _O_STEP_T, _O_SWING_T, _O_THD
from deadbeat_cli.sim.step import mid_stance_state

NEXT = _O_THD + 1
X = np.array([[-1.1, 0.375, 0.14], [-0.9, 0.35, 0.3], [-1.3, 0.4, 0.05]])


def _momentum_per_rate(bp, th: np.ndarray) -> tuple[float, float]:
    """dH/dth1dot about the stance foot (sum of m r x v + J omega over the links, for th1dot = 1)
    and the hip height, from the link geometry alone (not the simulator's mass matrix)."""
    a = segment_angles(th)
    u = np.stack([np.sin(a), -np.cos(a)], axis=-1)
    du = np.stack([np.cos(a), np.sin(a)], axis=-1)
    ad = ANGLE_MATRIX @ np.array([0.0, 1.0, 0.0, 0.0, 0.0])
    H = 0.0
    for i in range(5):
        c = bp.com_coeffs[i]
        r, v = c @ u, (c * ad) @ du
        H += bp.masses[i] * (r[0] * v[1] - r[1] * v[0]) + bp.inertias[i] * ad[BODY_ANGLE[i]]
    return H, float((bp.point_coeffs["hip"] @ u)[1])


def test_zero_push_changes_nothing_bit_for_bit(biped) -> None:
    bp, st = biped
    plain = fast.fast_step_rows(bp, st, X)
    for t in (0.0, 0.1, 0.3):
        pushed = fast.CompiledPlant.of(bp, st).rows(X, np.tile([0.0, 0.3, t], (len(X), 1)))
        others = np.arange(fast.N_OUT) != _O_PUSHED
        np.testing.assert_array_equal(pushed[:, others], plain[:, others])
        assert np.all(pushed[:, _O_PUSHED] == 0)


@pytest.mark.parametrize("impulse, height", [(3.0, 0.3), (-4.0, 0.8), (2.0, 0.0)])
def test_push_at_mid_stance_is_the_moment_of_the_impulse(biped, impulse, height) -> None:
    bp, st = biped
    for s, a, p in X:
        th, _ = mid_stance_state(st, s)
        H, hip_y = _momentum_per_rate(bp, th)
        dv = -(hip_y + height * np.cos(th[0])) * impulse / H  # dH = r x P = -y_p P
        assert abs(dv) > 1e-3
        pushed = fast.CompiledPlant.of(bp, st).rows([[s, a, p]], [[impulse, height, 0.0]])[0]
        direct = fast.fast_step_rows(bp, st, [[s + dv, a, p]])[0]
        assert pushed[-1] == 1 and pushed[0] == direct[0]
        if direct[0] == 0:
            np.testing.assert_allclose(pushed[NEXT], direct[NEXT], rtol=0, atol=1e-9)
    # a forward push (+x, above the foot) speeds the walker up (th1dot more negative), and back
    pushed = fast.CompiledPlant.of(bp, st).rows(X[:1], [[impulse, height, 0.1]])[0]
    plain = fast.fast_step_rows(bp, st, X[:1])[0]
    assert pushed[0] == plain[0] == 0 and np.sign(plain[NEXT] - pushed[NEXT]) == np.sign(impulse)


def test_push_at_foot_strike_is_applied_once_and_continuously(biped) -> None:
    """At the foot-strike time the push acts on the new stance leg (phase B, at its start), once;
    just before it acts on the old one, whose pinned foot takes part of the impulse: a different
    step (about 1 % here), as the impulsive model says it should be."""
    bp, st = biped
    row = fast.fast_step_rows(bp, st, X[:1])[0]
    ta = row[_O_SWING_T]
    out = {}
    for dt in (-1e-7, 0.0, 1e-7):
        r = fast.CompiledPlant.of(bp, st).rows(X[:1], [[3.0, 0.3, ta + dt]])[0]
        assert r[0] == 0 and r[-1] == 1
        out[dt] = r[NEXT]
    assert out[0.0] != row[NEXT] and out[-1e-7] != out[0.0]
    assert abs(out[1e-7] - out[0.0]) < 1e-5  # continuous inside phase B
    twice = row[NEXT] + 2 * (out[0.0] - row[NEXT])
    assert abs(out[0.0] - twice) > 1e-3  # not applied in both phases


def test_push_after_the_step_is_not_applied(biped) -> None:
    bp, st = biped
    row = fast.fast_step_rows(bp, st, X[:1])[0]
    r = fast.CompiledPlant.of(bp, st).rows(X[:1], [[3.0, 0.3, row[_O_STEP_T] + 0.01]])[0]
    assert r[-1] == 0  # the integration stopped at the push time's boundary, so equal to rounding
    np.testing.assert_allclose(r[:-1], row[:-1], rtol=1e-12, atol=1e-15)


def _jump_under_computed_torque(bp, th, impulse, height):
    """The rate jump of a horizontal torso impulse with finite joint torques, ``M dthd = J^T P``,
    from the model's mass matrix and a finite-difference Jacobian of the pushed point (the hip,
    plus ``height`` up the torso: the ``torso_top`` point scaled), not the simulator's kernel."""
    from deadbeat_cli.model.dynamics import stance_dynamics
    from deadbeat_cli.model.kinematics import point

    def x_p(q):
        full = np.concatenate([[0.0, 0.0], q])
        hip, top = point(bp, full, "hip"), point(bp, full, "torso_top")
        return (hip + (top - hip) * height / bp.params.l0)[0]

    h = 1e-6
    J = np.array([(x_p(th + h * e) - x_p(th - h * e)) / (2 * h) for e in np.eye(5)])
    return np.linalg.solve(stance_dynamics(bp, th, np.zeros(5))[0], J * impulse)


@pytest.mark.parametrize("impulse, height", [(3.0, 0.3), (-4.0, 0.8), (2.0, 0.0)])
def test_push_under_computed_torque_is_a_jump_of_every_rate(biped, impulse, height):
    """Under computed torque a push at mid-stance jumps all five rates by M^-1 J^T P; the PD law then
    damps the controlled rates' jump like an initial tracking error. From the 1-D map's state (rates
    zero) and with references that start at rest, that is the step from the jumped state. (With
    matched references phase B would start on the impact's rates in both, but phase A differs.)"""
    from dataclasses import replace

    bp, st = biped
    ct = rest = fast.CompiledPlant.of(bp, replace(st, tracking="computed-torque", matched=False))
    for s, a, p in X:
        th, thd = ct.mid_stance(s)
        jumped = thd + _jump_under_computed_torque(bp, th, impulse, height)
        assert np.all(np.abs(jumped[[0, 2, 3, 4]]) > 1e-3)  # the controlled rates jump too
        pushed = ct.state_steps(np.concatenate([th, thd])[None], [[a, p]], [[impulse, height, 0.0]])
        direct = rest.state_steps(np.concatenate([th, jumped])[None], [[a, p]])
        assert pushed.pushed[0] and pushed.failure[0] == direct.failure[0]
        if direct.failure[0] == 0:
            np.testing.assert_allclose(pushed.next_state[0], direct.next_state[0], atol=1e-7)


def test_late_push_under_computed_torque_leaves_the_next_state_off_the_map(biped) -> None:
    """A push late in phase B, under matched computed torque: the next mid-stance state carries
    tracking errors (the 1-D map's state has the controlled rates at zero); without it, none."""
    from dataclasses import replace

    bp, st = biped
    ct = fast.CompiledPlant.of(bp, replace(st, tracking="computed-torque"))
    quiet = ct.steps(X[:1])
    t = quiet.step_time[0] - 0.05
    late = ct.steps(X[:1], [[3.0, 0.3, t]])
    assert quiet.failure[0] == 0 and late.failure[0] == 0 and late.pushed[0]
    assert np.all(quiet.next_state[0, [5, 7, 8, 9]] == 0.0)
    assert np.max(np.abs(late.next_state[0, [5, 7, 8, 9]])) > 1e-2
