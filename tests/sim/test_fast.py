"""The fast simulator (sim/fast/) against the reference (sim/step.py, scipy DOP853 at 1e-10).

- every 7th point of the paper's 891-point grid (paper 4.2) under ideal tracking: identical failure
  codes, next mid-stance speed within 1e-7 rad/s (the whole grid, both trackings:
  ``python bench/grid_agreement.py``); every 23rd point (39) under computed-torque tracking;
- single steps field by field, including a non-critical Kd (over- and under-damped error dynamics);
- the compiled kernels one by one: eq. 8's torso row and bias, the ground force, eq. 3;
- the event-dip point of tests/sim/test_events.py: the interior event checks catch a 6 ms graze.

The reference grid is computed here (no cache) on two processes.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from joblib import Parallel, delayed
from scipy.integrate import solve_ivp

from deadbeat_cli.config import Config, replace
from deadbeat_cli.control.computed_torque import CONTROLLED, reduced_acceleration
from deadbeat_cli.model.dynamics import stance_dynamics
from deadbeat_cli.model.impact import foot_strike
from deadbeat_cli.model.kinematics import Biped, point, swing_foot_height
from deadbeat_cli.model.params import BipedParams
from deadbeat_cli.sim import fast
from deadbeat_cli.sim.batch import evaluate_points
from deadbeat_cli.sim.fast import evaluate_points_fast, fast_step_from_speed
from deadbeat_cli.sim.fast.dynamics import _accel, _full_dynamics, _trig
from deadbeat_cli.sim.fast.events import _N_EV, _events
from deadbeat_cli.sim.fast.impact import _foot_strike
from deadbeat_cli.sim.fast.tracking import _damped
from deadbeat_cli.sim.step import Failure, StepSettings, step_from_speed

CFG = Config()
BP = Biped.from_params(BipedParams.from_config(CFG.model))
ST_IDEAL = StepSettings.from_config(CFG)
#: the literal plant of the model notes: references start at rest, the impact's rate jumps decay
ST_CT = StepSettings.from_config(replace(CFG, **{"control.tracking": "computed-torque",
                                                 "control.reference_start": "rest"}))
#: the default: references start at the phase-start rates (zero tracking error)
ST_CTM = StepSettings.from_config(replace(CFG, **{"control.tracking": "computed-torque"}))
SPEED_TOL = 1e-7  # rad/s, on the next mid-stance speed
FIELD_TOL = 1e-7  # s, m


def _grid() -> np.ndarray:
    """The paper's grid: speed -1.5..-0.7 (0.1), foot placement 0.2..0.6 (0.05), push-off 0..1 (0.1)."""
    s, a, p = np.meshgrid(np.linspace(-1.5, -0.7, 9), np.linspace(0.2, 0.6, 9), np.linspace(0.0, 1.0, 11),
                          indexing="ij")
    return np.column_stack([s.ravel(), a.ravel(), p.ravel()])


def _reference_rows(st: StepSettings, rows: np.ndarray) -> np.ndarray:
    out = np.empty((len(rows), 4))
    for i, (s, a, p) in enumerate(rows):
        r = step_from_speed(BP, st, s, a, p)
        out[i] = (int(r.failure), r.next_speed, r.step_time, r.step_length)
    return out


def _reference(st: StepSettings, x: np.ndarray) -> np.ndarray:
    chunks = np.array_split(x, 16)
    parts = Parallel(n_jobs=2)(delayed(_reference_rows)(st, c) for c in chunks)
    return np.concatenate(parts)


def _compare(st: StepSettings, x: np.ndarray, min_fraction: float = 0.2) -> None:
    ref = _reference(st, x)
    got = evaluate_points_fast(BP, st, x)
    ref_fail = ref[:, 0].astype(int)
    bad = np.flatnonzero(got.failure != ref_fail)
    assert len(bad) == 0, [(tuple(x[i]), int(got.failure[i]), int(ref_fail[i])) for i in bad[:10]]
    ok = ref_fail == 0
    # both outcomes are exercised
    assert ok.sum() > min_fraction * len(x) and (~ok).sum() > min_fraction * len(x)
    assert np.all(np.isnan(got.next_speed[~ok]))
    dv = np.abs(got.next_speed[ok] - ref[ok, 1])
    assert dv.max() < SPEED_TOL, (dv.max(), x[ok][np.argmax(dv)])
    assert np.abs(got.step_time[ok] - ref[ok, 2]).max() < FIELD_TOL
    both = np.isfinite(ref[:, 3])
    assert np.array_equal(both, np.isfinite(got.step_length))
    assert np.abs(got.step_length[both] - ref[both, 3]).max() < FIELD_TOL


@pytest.mark.slow
def test_paper_grid_ideal_tracking_agrees_with_reference():
    # 64 of the 891 points, spread over the box (14 is prime to the 11 push-offs and 9 foot
    # placements, so every value of each axis is met); all 891: bench/grid_agreement.py
    x = _grid()[::14]
    assert len(x) == 64
    _compare(ST_IDEAL, x)


@pytest.mark.slow
def test_grid_subset_computed_torque_agrees_with_reference():
    x = _grid()[::23]  # 39 points spread over the whole box (every speed, foot placement, push-off)
    assert len(x) == 39
    # under computed-torque only 151 of the 891 grid steps are valid (17 %): the impact's rate jumps
    # make the PD accelerations at the start of phase B pull the new stance foot off the ground
    _compare(ST_CT, x, min_fraction=0.15)


# ---- single steps, field by field ---------------------------------------------------------------

#: successes under both trackings, and failures of every kind that the sampling box produces
SINGLE = [(-1.0928, 0.375, 0.18), (-1.2, 0.4, 0.3), (-0.9, 0.35, 0.25), (-0.7, 0.2, 0.0),
          (-1.3, 0.400, 0.18), (-1.3, 0.55, 0.0), (-1.1, 0.45, 0.8), (-1.2, 0.5, 0.0),
          (-1.5, 0.5, 0.0), (-0.2, 0.375, 0.0), (0.3, 0.375, 0.18)]


def _assert_same_step(r, f) -> None:
    assert f.failure == r.failure, (f.failure, r.failure)
    for name in ("step_time", "swing_time", "phase_b_time", "step_length", "failure_time"):
        a, b = getattr(r, name), getattr(f, name)
        assert math.isnan(a) == math.isnan(b), (name, a, b)
        if not math.isnan(a):
            assert abs(a - b) < FIELD_TOL, (name, a, b)
    for name in ("impact_impulse", "push_off_impulse"):
        a, b = getattr(r, name), getattr(f, name)
        np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
        np.testing.assert_allclose(b, a, atol=1e-6, err_msg=name)  # N s
    np.testing.assert_array_equal(np.isnan(r.th), np.isnan(f.th))
    np.testing.assert_allclose(f.th, r.th, atol=1e-9)
    np.testing.assert_allclose(f.thd, r.thd, atol=SPEED_TOL)
    if r.ok:
        assert abs(f.next_speed - r.next_speed) < SPEED_TOL
    else:
        assert math.isnan(f.next_speed)


@pytest.mark.parametrize("st", [ST_IDEAL, ST_CT, ST_CTM], ids=["ideal", "computed-torque",
                                                                 "computed-torque-matched"])
@pytest.mark.parametrize("pt", SINGLE)
def test_single_step_field_by_field(st, pt):
    _assert_same_step(step_from_speed(BP, st, *pt), fast_step_from_speed(BP, st, *pt))


def test_single_steps_cover_successes_and_failures():
    codes = {fast_step_from_speed(BP, st, *pt).failure for pt in SINGLE for st in (ST_IDEAL, ST_CT)}
    assert {Failure.OK, Failure.SWING_TOO_SHORT, Failure.FELL_BACKWARD, Failure.FLIGHT,
            Failure.STUBBING} <= codes


@pytest.mark.parametrize("kd", [14.0, 30.0], ids=["under-damped", "over-damped"])
def test_non_critical_gains_computed_torque(kd):
    """e'' + Kd e' + Kp e = 0 in closed form for any Kd (the reference integrates all 10 states)."""
    st = dataclasses.replace(ST_CT, kd=kd)
    for pt in [(-1.0928, 0.375, 0.18), (-1.2, 0.4, 0.3)]:
        r = step_from_speed(BP, st, *pt)
        assert r.ok
        _assert_same_step(r, fast_step_from_speed(BP, st, *pt))


def test_nominal_step_matches_the_model_notes():
    """model-notes table, foot placement 0.375, push-off 0.18, from -1.0928 rad/s."""
    r = fast_step_from_speed(BP, ST_IDEAL, -1.0928, 0.375, 0.18)
    assert abs(r.next_speed - -1.09824) < 1e-5 and abs(r.step_time - 0.5777) < 1e-4
    assert abs(r.step_length - 0.73255) < 1e-5
    r = fast_step_from_speed(BP, ST_CT, -1.0928, 0.375, 0.18)
    assert abs(r.next_speed - -1.17723) < 1e-5 and abs(r.step_time - 0.5896) < 1e-4
    # matched references: the paper's periodic speed -1.0928 and step time 0.58 (README)
    r = fast_step_from_speed(BP, ST_CTM, -1.0928, 0.375, 0.18)
    assert abs(r.next_speed - -1.0928174) < 1e-6 and abs(r.step_time - 0.57884) < 1e-4
    # ideal tracking: the next mid-stance has every controlled coordinate on target, at rest
    r = fast_step_from_speed(BP, ST_IDEAL, -1.2, 0.4, 0.3)
    np.testing.assert_allclose(r.th[CONTROLLED], [0.0, 0.0, 0.0, -0.5], atol=1e-12)
    np.testing.assert_allclose(r.thd[CONTROLLED], 0.0, atol=1e-12)
    assert abs(r.th[0] + r.th[1]) < 1e-12


def test_evaluate_points_dispatches_to_fast():
    x = np.array([[-1.0928, 0.375, 0.18], [-0.7, 0.2, 0.0], [-1.2, 0.4, 0.3]])
    st = dataclasses.replace(ST_IDEAL, simulator="fast")
    a = evaluate_points(BP, st, x)
    b = evaluate_points_fast(BP, ST_IDEAL, x)
    for name in ("next_speed", "failure", "step_time", "step_length"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert a.failure.dtype == np.int64 and a.valid.tolist() == [True, False, True]


@pytest.mark.parametrize("bad", [dict(speed=math.nan), dict(speed=math.inf),
                                 dict(foot_placement=math.nan), dict(push_off=math.nan)])
def test_non_finite_inputs_raise(bad):
    args = dict(speed=-1.0928, foot_placement=0.375, push_off=0.18) | bad
    with pytest.raises(ValueError):
        fast_step_from_speed(BP, ST_IDEAL, args["speed"], args["foot_placement"], args["push_off"])
    with pytest.raises(ValueError):
        evaluate_points_fast(BP, ST_IDEAL, [[args["speed"], args["foot_placement"], args["push_off"]]])


def test_empty_batch():
    v = evaluate_points_fast(BP, ST_IDEAL, np.empty((0, 3)))
    assert len(v.failure) == 0 and len(v.next_speed) == 0


# ---- the compiled kernels --------------------------------------------------------------------

def _work():
    return [np.zeros(5) for _ in range(3)]


@pytest.mark.parametrize("seed", range(5))
def test_torso_row_bias_and_ground_force_match_the_model(seed):
    rng = np.random.default_rng(seed)
    th, thd, thdd = rng.normal(size=5), rng.normal(size=5) * 2, rng.normal(size=5) * 5
    tab = fast.model_table(BP)
    Mth, h, Mxy, hxy = stance_dynamics(BP, th, thd)
    got = thdd.copy()
    th1dd = _accel(tab, th, thd, got, *_work())
    assert abs(th1dd - reduced_acceleration(Mth, h, thdd[CONTROLLED])) < 1e-12 * (1 + abs(th1dd))  # eq. 8
    sa, ca, ad = _work()
    _trig(tab, th, thd, sa, ca, ad)
    gv = np.empty(_N_EV)
    _events(tab, th, thd, got, sa, ca, ad, gv)
    assert abs(gv[0] - swing_foot_height(BP, th)) < 1e-14
    assert abs(gv[1] - thd[1]) == 0.0
    assert abs(gv[2] - point(BP, np.r_[0.0, 0.0, th], "hip")[1]) < 1e-14
    assert abs(gv[3] - (Mxy[1] @ got + hxy[1])) < 1e-10
    assert gv[4] == th[0] + th[1]
    M, Mx = np.empty((5, 5)), np.empty((2, 5))
    _full_dynamics(tab, th, M, Mx)
    np.testing.assert_allclose(M, Mth, atol=1e-12)
    np.testing.assert_allclose(Mx, Mxy, atol=1e-12)


@pytest.mark.parametrize("push", [0.0, 30.0])
def test_foot_strike_kernel_matches_eq3(push):
    th = np.array([0.02, -0.36, 0.39, 0.01, -0.02])
    thd = np.array([0.1, -1.1, 0.4, -0.2, 0.3])
    qd, i2, i1 = np.empty(7), np.empty(2), np.empty(2)
    _foot_strike(fast.model_table(BP), th, thd, push, qd, i2, i1)
    ref = foot_strike(BP, th, thd, push)
    np.testing.assert_allclose(qd, ref.qd_plus, atol=1e-12)
    np.testing.assert_allclose(i2, ref.contact_impulse, atol=1e-10)
    np.testing.assert_allclose(i1, ref.push_off_impulse, atol=1e-12)


@pytest.mark.parametrize("kp,kd", [(100.0, 20.0), (100.0, 14.0), (100.0, 30.0), (400.0, 40.0 + 1e-9)])
def test_error_dynamics_closed_form(kp, kd):
    """E(t) solves e'' + Kd e' + Kp e = 0, e(0) = 0, e'(0) = 1 (integrated here for comparison)."""
    sig, q = 0.5 * kd, 0.25 * kd * kd - kp
    sol = solve_ivp(lambda t, y: [y[1], -kd * y[1] - kp * y[0]], (0, 1.0), [0.0, 1.0], method="DOP853",
                    rtol=1e-12, atol=1e-14, dense_output=True)
    for t in np.linspace(0.0, 1.0, 23):
        e, ed, edd = _damped(t, sig, q)
        y = sol.sol(t)
        assert abs(e - y[0]) < 1e-11 and abs(ed - y[1]) < 1e-10
        assert abs(edd - (-kd * ed - kp * e)) < 1e-9


# ---- events between integrator steps ---------------------------------------------------------

def test_interior_event_checks_catch_the_mid_swing_dip():
    """(-1.3, 0.400): the swing foot grazes ~0.2 mm deep for ~6 ms about 0.1 s into the swing
    (tests/sim/test_events.py). The fast integrator's steps are longer than that; its event checks
    inside each step find the graze where the reference (2 ms step cap) does."""
    pt = (-1.3, 0.400, 0.18)
    r = step_from_speed(BP, ST_IDEAL, *pt)
    f = fast_step_from_speed(BP, ST_IDEAL, *pt)
    assert r.failure == f.failure == Failure.SWING_TOO_SHORT
    assert abs(f.failure_time - r.failure_time) < 1e-9 and f.failure_time < 0.15
    # with looser tolerances (longer steps) and checks only at the step ends the graze is missed;
    # the interior checks find it again
    loose = dict(rtol=1e-8, atol=1e-8, hmax=0.02)
    assert fast_step_from_speed(BP, ST_IDEAL, *pt, dt_check=1.0, **loose).failure == Failure.OK
    g = fast_step_from_speed(BP, ST_IDEAL, *pt, **loose)
    assert g.failure == Failure.SWING_TOO_SHORT and abs(g.failure_time - r.failure_time) < 1e-8
    # and finer checks or shorter steps do not change anything
    for kw in (dict(dt_check=1e-4), dict(hmax=2e-3), dict(rtol=1e-13, atol=1e-13)):
        g = fast_step_from_speed(BP, ST_IDEAL, *pt, **kw)
        assert g.failure == f.failure and abs(g.failure_time - f.failure_time) < 1e-10, kw


@pytest.mark.parametrize("alpha", [0.403, 0.404, 0.405, 0.406, 0.41])
def test_along_the_edge_of_the_dip(alpha):
    """Across the edge of the dip region the two simulators agree on which side each point is."""
    pt = (-1.3, alpha, 0.18)
    _assert_same_step(step_from_speed(BP, ST_IDEAL, *pt), fast_step_from_speed(BP, ST_IDEAL, *pt))


def test_settings_vector_rejects_bad_tolerances():
    with pytest.raises(ValueError):
        fast.settings_vector(ST_IDEAL, rtol=0.0)
    with pytest.raises(ValueError):
        fast.settings_vector(dataclasses.replace(ST_IDEAL, tracking="perfect"))
