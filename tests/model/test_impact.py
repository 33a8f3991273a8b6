"""Foot-strike (eq. 3), the leg swap and the ideal-tracking reset, checked by conservation laws.

Momenta are computed here from an independent implementation of the chain's geometry (the
formulas of the model notes, written out body by body), with velocities by complex-step
differentiation (exact to rounding). Nothing below uses the package's mass matrix or COM tables.

Impulse balance of eq. 3 (external impulses: the ground's impulse ``I_C2`` at the new stance foot
C2 and the push-off ``I_C1`` at the trailing foot C1):
- linear momentum: ``P+ - P- = I_C2 + I_C1``;
- angular momentum about C2: ``H+ - H- = (r_C1 - r_C2) x I_C1`` (zero without push-off);
- plastic contact: C2 is at rest after the impact.
"""

from __future__ import annotations

import numpy as np
import pytest

from deadbeat_cli.config import Config
from deadbeat_cli.model.impact import foot_strike, ideal_tracking_reset, swap_legs
from deadbeat_cli.model.kinematics import Biped
from deadbeat_cli.model.params import BipedParams
from deadbeat_cli.sim.step import StepSettings, step_from_speed

P = BipedParams()
BP = Biped.from_params(P)


def _u(a):
    return np.array([np.sin(a), -np.cos(a)])


def geometry(q):
    """Independent kinematics: (COM positions (5, 2), absolute angles (5,), named points).

    Bodies in the order torso, stance thigh, stance calf, swing thigh, swing calf. Works for complex q.
    """
    x, y, t0, t1, t2, t3, t4 = q
    a0, a1, a2, a13, a24 = t0, t0 + t1, t0 + t2, t0 + t1 + t3, t0 + t2 + t4
    foot = np.array([x, y])
    knee1 = foot - P.l2 * _u(a13)
    hip = knee1 - P.l1 * _u(a1)
    knee2 = hip + P.l1 * _u(a2)
    foot2 = knee2 + P.l2 * _u(a24)
    coms = np.array([
        hip - P.c0 * _u(a0),
        hip + P.c1 * _u(a1),
        knee1 + P.c2 * _u(a13),
        hip + P.c1 * _u(a2),
        knee2 + P.c2 * _u(a24),
    ])
    angles = np.array([a0, a1, a13, a2, a24])
    return coms, angles, {"C1": foot, "C2": foot2, "hip": hip}


MASSES = np.array([P.m0, P.m1, P.m2, P.m1, P.m2])
INERTIAS = np.array([P.J0, P.J1, P.J2, P.J1, P.J2])


def _rates(q, qd):
    """d/dt of (COMs, angles, points) along qd, by complex step."""
    h = 1e-30
    coms, angles, pts = geometry(np.asarray(q, float) + 1j * h * np.asarray(qd, float))
    return coms.imag / h, angles.imag / h, {k: v.imag / h for k, v in pts.items()}


def linear_momentum(q, qd):
    v, _, _ = _rates(q, qd)
    return MASSES @ v


def angular_momentum(q, qd, about):
    r, _, _ = geometry(np.asarray(q, float))
    v, w, _ = _rates(q, qd)
    d = r - np.asarray(about)
    return float(np.sum(MASSES * (d[:, 0] * v[:, 1] - d[:, 1] * v[:, 0])) + INERTIAS @ w)


def _cross(a, b):
    return float(a[0] * b[1] - a[1] * b[0])


@pytest.fixture(scope="module")
def pre_impact():
    """The last phase-A sample of the nominal ideal step: the state just before foot-strike."""
    cfg = Config()
    st = StepSettings.from_config(cfg)
    res = step_from_speed(BP, st, -1.0928, 0.375, 0.18, dense=True)
    assert res.ok
    tr = res.trajectory
    i = np.flatnonzero(tr.phase == 0)[-1]
    th, thd = tr.th[i].copy(), tr.thd[i].copy()
    q = np.concatenate([[0.0, 0.0], th])
    c2 = geometry(q)[2]["C2"]
    # sanity of the state itself: swing foot on the ground, ahead, coming down
    assert abs(c2[1]) < 1e-9 and c2[0] > 0.5
    assert _rates(q, np.concatenate([[0.0, 0.0], thd]))[2]["C2"][1] < 0
    return th, thd, st.impulse_scale


@pytest.mark.parametrize("push_off_fraction", [0.0, 0.18, 0.6])
def test_foot_strike_impulse_balance(pre_impact, push_off_fraction):
    th, thd, scale = pre_impact
    q = np.concatenate([[0.0, 0.0], th])
    qd_m = np.concatenate([[0.0, 0.0], thd])
    res = foot_strike(BP, th, thd, push_off_fraction * scale)
    qd_p = res.qd_plus
    _, _, pts = geometry(q)

    # plastic: the new stance foot stops dead
    v_c2 = _rates(q, qd_p)[2]["C2"]
    np.testing.assert_allclose(v_c2, 0.0, atol=1e-10)

    # push-off: of the requested size, along the stance calf from foot to knee
    I1 = res.push_off_impulse
    assert np.linalg.norm(I1) == pytest.approx(push_off_fraction * scale, rel=1e-12, abs=1e-12)
    knee1 = pts["C1"] - P.l2 * _u(th[0] + th[1] + th[3])
    if push_off_fraction:
        along = (knee1 - pts["C1"]) / P.l2
        np.testing.assert_allclose(I1 / np.linalg.norm(I1), along, atol=1e-12)

    # linear momentum: change = sum of external impulses
    dP = linear_momentum(q, qd_p) - linear_momentum(q, qd_m)
    np.testing.assert_allclose(dP, res.contact_impulse + I1, atol=1e-9 * P.total_mass)

    # angular momentum about C2: change = moment of the push-off about C2
    dH = angular_momentum(q, qd_p, pts["C2"]) - angular_momentum(q, qd_m, pts["C2"])
    expected = _cross(pts["C1"] - pts["C2"], I1)
    assert dH == pytest.approx(expected, abs=1e-10), (dH, expected)

    # the ground pushes up on the new foot at moderate push-off (a strong one would need it to pull)
    if push_off_fraction <= 0.18:
        assert res.contact_impulse[1] > 0


def test_zero_push_off_conserves_angular_momentum_about_c2(pre_impact):
    th, thd, _ = pre_impact
    q = np.concatenate([[0.0, 0.0], th])
    qd_m = np.concatenate([[0.0, 0.0], thd])
    res = foot_strike(BP, th, thd, 0.0)
    c2 = geometry(q)[2]["C2"]
    Hm = angular_momentum(q, qd_m, c2)
    Hp = angular_momentum(q, res.qd_plus, c2)
    assert abs(Hm) > 10.0  # a real impact, not a trivial zero
    assert abs(Hp - Hm) < 1e-10, Hp - Hm
    # energy is lost in a plastic impact (the check uses the independent kinematics)
    v_m, w_m, _ = _rates(q, qd_m)
    v_p, w_p, _ = _rates(q, res.qd_plus)
    ke = [0.5 * MASSES @ (v**2).sum(1) + 0.5 * INERTIAS @ w**2 for v, w in ((v_m, w_m), (v_p, w_p))]
    assert ke[1] < ke[0]


def _after_swap(pre_impact, push_off_fraction=0.18):
    th, thd, scale = pre_impact
    res = foot_strike(BP, th, thd, push_off_fraction * scale)
    th_b, thd_b = swap_legs(th, res.qd_plus[2:])
    return th, res, th_b, thd_b


def test_swap_legs_relabels_the_same_motion(pre_impact):
    """After the swap, with the new stance foot at C2 and at rest, every body is where it was and
    moves as it did: the swapped state is the same physical state seen from the other foot."""
    th, res, th_b, thd_b = _after_swap(pre_impact)
    q = np.concatenate([[0.0, 0.0], th])
    c2 = geometry(q)[2]["C2"]
    q_new = np.concatenate([c2, th_b])
    qd_new = np.concatenate([[0.0, 0.0], thd_b])
    coms, angles, pts = geometry(q)
    coms_n, angles_n, pts_n = geometry(q_new)
    v, w, _ = _rates(q, res.qd_plus)
    v_n, w_n, _ = _rates(q_new, qd_new)
    perm = [0, 3, 4, 1, 2]  # new stance thigh/calf are the old swing thigh/calf
    np.testing.assert_allclose(coms_n, coms[perm], atol=1e-12)
    np.testing.assert_allclose(angles_n, angles[perm], atol=1e-12)
    np.testing.assert_allclose(pts_n["C2"], pts["C1"], atol=1e-12)
    np.testing.assert_allclose(v_n, v[perm], atol=1e-10)
    np.testing.assert_allclose(w_n, w[perm], atol=1e-10)


@pytest.mark.parametrize("requested", [np.zeros(4), np.array([0.3, -0.7, 1.1, -0.2])])
def test_ideal_tracking_reset_conserves_angular_momentum(pre_impact, requested):
    _, _, th_b, thd_b = _after_swap(pre_impact)
    out = ideal_tracking_reset(BP, th_b, thd_b, requested)
    np.testing.assert_allclose(out[[0, 2, 3, 4]], requested, atol=0)
    q = np.concatenate([[0.0, 0.0], th_b])
    H_before = angular_momentum(q, np.concatenate([[0.0, 0.0], thd_b]), [0.0, 0.0])
    H_after = angular_momentum(q, np.concatenate([[0.0, 0.0], out]), [0.0, 0.0])
    assert abs(H_before) > 10.0
    assert abs(H_after - H_before) < 1e-10 * abs(H_before), (H_before, H_after)
    # the reset is not a no-op: the impact left the actuated joints far from their targets
    assert np.abs(thd_b[[0, 2, 3, 4]] - requested).max() > 0.1
    # and the walker still moves forward (th1dot < 0) under the requested rates that the step uses
    if not requested.any():
        assert out[1] < 0
