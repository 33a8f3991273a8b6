"""One step, mid-stance to mid-stance: integration modes, targets, error dynamics, paper figures."""

from __future__ import annotations

import math

import numpy as np
import pytest

from deadbeat_cli.config import Config, replace
from deadbeat_cli.model.kinematics import Biped
from deadbeat_cli.model.params import BipedParams
from deadbeat_cli.sim.step import Failure, StepSettings, simulate_step, step_from_speed

CFG = Config()
BP = Biped.from_params(BipedParams.from_config(CFG.model))
ST_IDEAL = StepSettings.from_config(CFG)
ST_CT = StepSettings.from_config(replace(CFG, **{"control.tracking": "computed-torque",
                                                 "control.reference_start": "rest"}))
ST_CTM = StepSettings.from_config(replace(CFG, **{"control.tracking": "computed-torque"}))

#: (mid-stance speed, foot placement, push-off fraction): all succeed under both trackings
POINTS = [(-1.0928, 0.375, 0.18), (-1.2, 0.4, 0.3), (-0.9, 0.35, 0.25)]
CONTROLLED = [0, 2, 3, 4]
TARGET_B = np.array([0.0, 0.0, 0.0, -0.5])  # paper: mid-stance th = [0, 0, 0, 0, -0.5]
KP = 100.0
KD = 2.0 * math.sqrt(KP)
DURATION = 0.2


def _quintic(start: np.ndarray, end: np.ndarray, t: np.ndarray) -> np.ndarray:
    s = np.clip(t / DURATION, 0.0, 1.0)[:, None]
    return start + (end - start) * s**3 * (10 - 15 * s + 6 * s**2)


def _critically_damped(e0: np.ndarray, ed0: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Solution of e'' + kd e' + kp e = 0 with kd = 2 sqrt(kp): double root -w."""
    w = math.sqrt(KP)
    assert KD == pytest.approx(2 * w)
    t = t[:, None]
    return (e0 + (ed0 + w * e0) * t) * np.exp(-w * t)


def _u(a):
    return np.array([np.sin(a), -np.cos(a)])


def _swing_foot(th):
    p = BP.params
    a1, a2, a13, a24 = th[0] + th[1], th[0] + th[2], th[0] + th[1] + th[3], th[0] + th[2] + th[4]
    hip = -p.l2 * _u(a13) - p.l1 * _u(a1)
    return hip + p.l1 * _u(a2) + p.l2 * _u(a24)


@pytest.fixture(scope="module")
def ideal_results():
    out = {}
    for pt in POINTS:
        for integ in ("reduced", "full"):
            out[pt, integ] = step_from_speed(BP, ST_IDEAL, *pt, integration=integ, dense=True)
    return out


@pytest.mark.parametrize("pt", POINTS)
def test_full_and_reduced_agree_under_ideal_tracking(ideal_results, pt):
    red, full = ideal_results[pt, "reduced"], ideal_results[pt, "full"]
    assert red.ok and full.ok, (red.failure, full.failure)
    assert abs(red.next_speed - full.next_speed) < 1e-7, red.next_speed - full.next_speed
    assert abs(red.step_time - full.step_time) < 1e-7
    np.testing.assert_allclose(red.th, full.th, atol=1e-7)
    # a genuine step: the speed changed, time passed, the walker moved forward
    assert red.step_time > 0.4 and red.step_length > 0.5


@pytest.mark.parametrize("integ", ["reduced", "full"])
@pytest.mark.parametrize("pt", POINTS)
def test_next_mid_stance_on_target_under_ideal(ideal_results, pt, integ):
    r = ideal_results[pt, integ]
    assert r.ok
    np.testing.assert_allclose(r.th[CONTROLLED], TARGET_B, atol=1e-9)
    np.testing.assert_allclose(r.thd[CONTROLLED], 0.0, atol=1e-9)
    assert abs(r.th[0] + r.th[1]) < 1e-9  # mid-stance: stance thigh vertical
    assert r.next_speed < 0
    # phase B lasted beyond the quintic, so the reference is held on target at mid-stance
    assert r.phase_b_time > DURATION


def _phase_slices(traj):
    a = np.flatnonzero(traj.phase == 0)
    b = np.flatnonzero(traj.phase == 1)
    return a, b


@pytest.mark.parametrize("pt", POINTS)
def test_computed_torque_phase_b_follows_error_dynamics(pt):
    r = step_from_speed(BP, ST_CT, *pt, dense=True)
    assert r.ok, r.failure
    tr = r.trajectory
    _, b = _phase_slices(tr)
    t = tr.t[b] - tr.t[b[0]]
    th_c, thd_c = tr.th[b][:, CONTROLLED], tr.thd[b][:, CONTROLLED]
    ref = _quintic(th_c[0], TARGET_B, t)
    e = th_c - ref
    # reference starts at the current position and at rest: e(0) = 0, e'(0) = the impact rates
    ed0 = thd_c[0]
    assert np.abs(ed0).max() > 0.5  # the impact left real rate errors (else the test is vacuous)
    expected = _critically_damped(np.zeros(4), ed0, t)
    assert np.abs(e - expected).max() < 1e-6, np.abs(e - expected).max()
    # the rates too: e'(t) = ed0 (1 - w t) exp(-w t)
    w = math.sqrt(KP)
    ed_expected = ed0 * (1 - w * t[:, None]) * np.exp(-w * t[:, None])
    refd = _quintic_rate(th_c[0], TARGET_B, t)
    assert np.abs(thd_c - refd - ed_expected).max() < 1e-5


def _quintic_rate(start, end, t):
    s = np.clip(t / DURATION, 0.0, 1.0)[:, None]
    return (end - start) * 30 * s**2 * (1 - s) ** 2 / DURATION


def test_computed_torque_phase_a_follows_error_dynamics_from_rate_errors():
    """Start off-reference (actuated rates non-zero at mid-stance): phase A must decay the error
    exactly as the linear closed loop says, including a non-zero initial position offset of th1."""
    th = np.array([0.02, -0.02, 0.05, 0.03, -0.45])
    thd = np.array([0.3, -1.1, -0.4, 0.2, 0.5])
    r = simulate_step(BP, ST_CT, th, thd, 0.375, 0.18, dense=True)
    assert r.ok, r.failure
    tr = r.trajectory
    a, _ = _phase_slices(tr)
    t = tr.t[a] - tr.t[a[0]]
    th_c = tr.th[a][:, CONTROLLED]
    np.testing.assert_allclose(th_c[0], th[CONTROLLED], atol=1e-12)
    target_a = np.array([0.0, 0.375, 0.0, 0.0])
    e = th_c - _quintic(th[CONTROLLED], target_a, t)
    expected = _critically_damped(np.zeros(4), thd[CONTROLLED], t)
    assert np.abs(e - expected).max() < 1e-6, np.abs(e - expected).max()


def test_computed_torque_phase_b_starts_from_the_impact_rates():
    """Under computed torque, nothing resets the rates: phase B starts at eq. 3's swapped rates."""
    from deadbeat_cli.model.impact import foot_strike, swap_legs

    r = step_from_speed(BP, ST_CT, -1.0928, 0.375, 0.18, dense=True)
    tr = r.trajectory
    a, b = _phase_slices(tr)
    imp = foot_strike(BP, tr.th[a[-1]], tr.thd[a[-1]], 0.18 * BP.params.total_mass
                      * math.sqrt(BP.params.g * (BP.params.l1 + BP.params.l2)))
    th_b, thd_b = swap_legs(tr.th[a[-1]], imp.qd_plus[2:])
    np.testing.assert_allclose(tr.th[b[0]], th_b, atol=1e-12)
    np.testing.assert_allclose(tr.thd[b[0]], thd_b, atol=1e-9)


def test_nominal_step_matches_the_paper(ideal_results):
    r = ideal_results[(-1.0928, 0.375, 0.18), "reduced"]
    assert r.ok
    L = BP.params.l1 + BP.params.l2
    # geometry: at foot-strike both legs are straight and symmetric about the vertical
    assert abs(r.step_length - 2 * L * math.sin(0.375)) < 1e-3
    tr = r.trajectory
    a, _ = _phase_slices(tr)
    foot = _swing_foot(tr.th[a[-1]])
    assert abs(foot[0] - 2 * L * math.sin(0.375)) < 1e-3
    assert abs(foot[1]) < 1e-9
    assert abs(r.step_length - foot[0]) < 1e-12
    # paper: step time 0.58 s, walking speed 1.27 m/s, next speed near the (periodic) start
    assert abs(r.step_time - 0.58) < 0.02
    assert abs(r.step_length / r.step_time - 1.27) < 0.03
    assert abs(r.next_speed - (-1.0928)) < 0.03
    assert r.swing_time > 0.2 and r.phase_b_time > 0.2


def test_hip_moves_forward_and_stays_up(ideal_results):
    r = ideal_results[(-1.0928, 0.375, 0.18), "full"]
    tr = r.trajectory
    p = BP.params
    a1 = tr.th[:, 0] + tr.th[:, 1]
    a13 = a1 + tr.th[:, 3]
    hip_x = tr.stance_x - p.l2 * np.sin(a13) - p.l1 * np.sin(a1)
    hip_y = p.l2 * np.cos(a13) + p.l1 * np.cos(a1)
    a, b = _phase_slices(tr)
    # the hip is one physical point: continuous across the leg swap, then always moving forward
    assert abs(hip_x[b[0]] - hip_x[a[-1]]) < 1e-12 and abs(hip_y[b[0]] - hip_y[a[-1]]) < 1e-12
    assert np.all(np.diff(hip_x[a]) > 0) and np.all(np.diff(hip_x[b]) > 0)
    assert hip_y.min() > 0.9


def _bodies(th):
    """Independent kinematics, stance foot at the origin: COMs (5, 2), absolute angles (5,)."""
    p = BP.params
    t0, t1, t2, t3, t4 = th
    a0, a1, a2, a13, a24 = t0, t0 + t1, t0 + t2, t0 + t1 + t3, t0 + t2 + t4
    knee1 = -p.l2 * _u(a13)
    hip = knee1 - p.l1 * _u(a1)
    knee2 = hip + p.l1 * _u(a2)
    coms = np.array([hip - p.c0 * _u(a0), hip + p.c1 * _u(a1), knee1 + p.c2 * _u(a13),
                     hip + p.c1 * _u(a2), knee2 + p.c2 * _u(a24)])
    return coms, np.array([a0, a1, a13, a2, a24])


_M = np.array([BP.params.m0, BP.params.m1, BP.params.m2, BP.params.m1, BP.params.m2])
_J = np.array([BP.params.J0, BP.params.J1, BP.params.J2, BP.params.J1, BP.params.J2])


def _momentum_energy(th, thd):
    """Angular momentum about the stance foot, total energy, and gravity's moment about the foot."""
    h = 1e-30
    r, _ = _bodies(th)
    rc, ac = _bodies(np.asarray(th) + 1j * h * np.asarray(thd))
    v, w = rc.imag / h, ac.imag / h
    H = np.sum(_M * (r[:, 0] * v[:, 1] - r[:, 1] * v[:, 0])) + _J @ w
    E = 0.5 * np.sum(_M * (v**2).sum(1)) + 0.5 * _J @ w**2 + BP.params.g * _M @ r[:, 1]
    return H, E, -BP.params.g * _M @ r[:, 0]


def _simpson(t, f):
    from scipy.integrate import cumulative_simpson

    return cumulative_simpson(f, x=t, initial=0.0)


@pytest.mark.parametrize("tracking", ["ideal", "computed-torque", "computed-torque-matched"])
def test_stance_phases_obey_momentum_and_work_balance(tracking):
    """Within each stance phase the only external force is the ground's at the (fixed) stance foot
    and gravity, and the torques act between bodies. So, independently of any equation of motion:
    dH/dt = moment of gravity about the foot, and dE/dt = sum of joint torque times joint rate."""
    st = {"ideal": ST_IDEAL, "computed-torque": ST_CT, "computed-torque-matched": ST_CTM}[tracking]
    r = step_from_speed(BP, st, -1.0928, 0.375, 0.18, dense=True, samples_per_phase=2001)
    assert r.ok
    tr = r.trajectory
    for idx in _phase_slices(tr):
        t = tr.t[idx]
        vals = np.array([_momentum_energy(tr.th[i], tr.thd[i]) for i in idx])
        H, E, grav = vals.T
        power = np.einsum("ij,ij->i", tr.torque[idx], tr.thd[idx][:, 1:])
        dH = H - H[0]
        dE = E - E[0]
        assert np.abs(dH).max() > 5.0 and np.abs(_simpson(t, power)).max() > 20.0  # not vacuous
        assert np.abs(dH - _simpson(t, grav)).max() < 1e-9 * np.abs(H).max()
        assert np.abs(dE - _simpson(t, power)).max() < 1e-6 * np.abs(E).max()


def test_very_slow_start_without_push_off_fails_as_a_value():
    """From -0.2 rad/s with no push-off the plastic strike leaves too little energy to vault over
    the new stance leg: the walker falls back in phase B. (At the nominal push-off 0.18 the same
    slow start succeeds: with the torso held, the forward leg swing speeds up the stance leg.)"""
    r = step_from_speed(BP, ST_IDEAL, -0.2, 0.375, 0.0)
    assert r.failure == Failure.FELL_BACKWARD
    assert r.failure_time > r.swing_time > 0.2  # it got through phase A and fell after the strike
    assert math.isnan(r.next_speed)
    assert np.all(np.isnan(r.th)) and np.all(np.isnan(r.thd))


def test_moving_backward_fails_immediately():
    r = step_from_speed(BP, ST_IDEAL, 0.3, 0.375, 0.18)
    assert r.failure == Failure.FELL_BACKWARD


@pytest.mark.parametrize("bad", [dict(speed=math.nan), dict(speed=math.inf),
                                 dict(foot_placement=math.nan), dict(push_off=math.nan)])
def test_non_finite_inputs_raise(bad):
    args = dict(speed=-1.0928, foot_placement=0.375, push_off=0.18) | bad
    with pytest.raises(ValueError):
        step_from_speed(BP, ST_IDEAL, args["speed"], args["foot_placement"], args["push_off"])


def test_reduced_integration_refused_under_computed_torque():
    """Eq. 8 alone drops the impact's joint rates under computed-torque tracking: refuse it."""
    bp = Biped.from_params(BipedParams())
    st = StepSettings.from_config(replace(Config(), **{"control.tracking": "computed-torque"}))
    with pytest.raises(ValueError, match="tracking: ideal"):
        step_from_speed(bp, st, -1.0928, 0.375, 0.18, integration="reduced")


def test_matched_reference_has_zero_tracking_error_under_computed_torque():
    """control.reference_start: matched: each quintic starts at the actuated joints' phase-start
    rates, so the full 10-state plant under the PD law (eqs. 4-7) stays on it: the rates are
    continuous across the start of phase B, and the next mid-stance has every controlled coordinate
    on target and at rest, as ideal tracking has it, without the impulsive reset."""
    from deadbeat_cli.control.reference import QuinticReference
    from deadbeat_cli.sim.step import mid_stance_state, simulate_step

    for pt in [(-1.0928, 0.375, 0.18), (-1.2, 0.4, 0.3), (-0.9, 0.35, 0.25)]:
        th, thd = mid_stance_state(ST_CTM, pt[0])
        r = simulate_step(BP, ST_CTM, th, thd, pt[1], pt[2], dense=True, samples_per_phase=400)
        assert r.ok
        np.testing.assert_allclose(r.th[CONTROLLED], ST_CTM.target_b, atol=1e-9)
        np.testing.assert_allclose(r.thd[CONTROLLED], 0.0, atol=1e-9)
        rest = step_from_speed(BP, ST_CT, *pt)
        assert np.max(np.abs(rest.thd[CONTROLLED])) > 1e-3  # at rest the impact's jumps linger
        tr = r.trajectory
        b = np.flatnonzero(tr.phase == 1)
        ref = QuinticReference(tr.th[b[0]][CONTROLLED], ST_CTM.target_b, ST_CTM.duration_b,
                               tr.thd[b[0]][CONTROLLED])
        t0 = tr.t[b[0]]
        err = max(np.max(np.abs(tr.th[i][CONTROLLED] - ref(tr.t[i] - t0)[0])) for i in b)
        assert err < 1e-8  # on the reference through phase B (integration tolerance 1e-10)

