"""The event-dip case: near the edge of the valid region the swing foot grazes the ground mid-swing.

How the input point was found: a scan of phase A (independent integration, below) over mid-stance
speed in [-1.5, -0.7] (step 0.05) and foot placement in [0.2, 0.6] (step 0.025), looking for a
first negative run of the swing-foot height, on a 0.05 ms grid, that ends before the swing does.
Along its edge the dip shrinks continuously; at speed -1.3 the edge lies at foot placement
~0.4047: foot placement 0.400 dips ~0.19 mm for ~6 ms about 0.1 s into the swing, 0.410 clears the
ground by ~0.2 mm. (Push-off acts only at foot-strike, so it does not affect phase A.)

The reference phase A here is integrated without the package's dynamics: with the controlled
coordinates on their quintic, the unactuated torso row of eq. 2 is the balance of angular momentum
about the stance foot, ``dH/dt = -g sum_b m_b x_b`` (the torques are internal, the ground force acts
at the foot). So the state is (th1, H), and th1dot follows from H, which is linear in the rates.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from deadbeat_cli.config import Config, replace
from deadbeat_cli.model.kinematics import Biped
from deadbeat_cli.model.params import BipedParams
from deadbeat_cli.sim.step import Failure, StepSettings, step_from_speed

P = BipedParams()
BP = Biped.from_params(P)
M_B = np.array([P.m0, P.m1, P.m2, P.m1, P.m2])
J_B = np.array([P.J0, P.J1, P.J2, P.J1, P.J2])
T_Q = 0.2  # quintic duration (paper 4.1)
START = np.array([0.0, 0.0, 0.0, -0.5])  # th_c at mid-stance: [th0, th2, th3, th4]
SPEED = -1.3
DIP_FOOT_PLACEMENT = 0.400
CLEAR_FOOT_PLACEMENT = 0.410


def _u(a):
    return np.stack([np.sin(a), -np.cos(a)], axis=-1)


def _geometry(th):
    """COMs (..., 5, 2), absolute angles (..., 5), swing foot (..., 2); stance foot at the origin."""
    t0, t1, t2, t3, t4 = np.moveaxis(np.asarray(th), -1, 0)
    a0, a1, a2, a13, a24 = t0, t0 + t1, t0 + t2, t0 + t1 + t3, t0 + t2 + t4
    knee1 = -P.l2 * _u(a13)
    hip = knee1 - P.l1 * _u(a1)
    knee2 = hip + P.l1 * _u(a2)
    coms = np.stack([hip - P.c0 * _u(a0), hip + P.c1 * _u(a1), knee1 + P.c2 * _u(a13),
                     hip + P.c1 * _u(a2), knee2 + P.c2 * _u(a24)], axis=-2)
    return coms, np.stack([a0, a1, a13, a2, a24], axis=-1), knee2 + P.l2 * _u(a24)


def _ang_momentum(th, thd):
    h = 1e-30
    r, _, _ = _geometry(th)
    rc, ac, _ = _geometry(th + 1j * h * thd)
    v, w = rc.imag / h, ac.imag / h
    return float(np.sum(M_B * (r[:, 0] * v[:, 1] - r[:, 1] * v[:, 0])) + J_B @ w)


def _quintic(t, end):
    s = np.clip(np.asarray(t, float) / T_Q, 0.0, 1.0)[..., None]
    d = end - START
    return START + d * s**3 * (10 - 15 * s + 6 * s**2), d * 30 * s**2 * (1 - s) ** 2 / T_Q


def _full_angles(t, th1, end):
    r, rd = _quintic(t, end)
    th = np.concatenate([r[..., :1], np.asarray(th1, float)[..., None], r[..., 1:]], axis=-1)
    thd = np.concatenate([rd[..., :1], np.zeros_like(rd[..., :1]), rd[..., 1:]], axis=-1)
    return th, thd


def independent_phase_a(speed, foot_placement, t_end=T_Q):
    """Dense solution t -> th (5,) of phase A from the mid-stance state, by angular momentum."""
    end = np.array([0.0, foot_placement, 0.0, 0.0])
    e1 = np.eye(5)[1]

    def rhs(t, y):
        th1, H = y
        th, thd_c = _full_angles(t, th1, end)
        a = _ang_momentum(th, e1)  # H = a th1dot + b
        b = _ang_momentum(th, thd_c)
        coms, _, _ = _geometry(th)
        return [(H - b) / a, -P.g * M_B @ coms[:, 0]]

    th_mid, thd_mid = _full_angles(0.0, 0.0, end)
    H0 = _ang_momentum(th_mid, thd_mid + speed * e1)
    sol = solve_ivp(rhs, (0.0, t_end), [0.0, H0], method="DOP853", rtol=1e-12, atol=1e-12,
                    max_step=5e-4, dense_output=True)
    assert sol.success

    def angles(t):
        return _full_angles(t, sol.sol(t)[0], end)[0]

    return angles


def _swing_foot(angles, t):
    return _geometry(angles(t))[2]


@pytest.fixture(scope="module")
def dip():
    angles = independent_phase_a(SPEED, DIP_FOOT_PLACEMENT)
    ts = np.arange(0.0, T_Q, 5e-5)
    foot = _geometry(angles(ts))[2]
    y = foot[:, 1]
    neg = np.flatnonzero(y < 0)
    assert len(neg), "no dip: the swing foot stays above ground"
    i0 = neg[0]
    i1 = i0 + np.argmax(y[i0:] >= 0)  # first sample back above ground
    assert y[i1] >= 0 and np.all(y[i0:i1] < 0)

    def height(t):
        return _swing_foot(angles, t)[1]

    t_down = brentq(height, ts[i0 - 1], ts[i0], xtol=1e-14)
    t_up = brentq(height, ts[i1 - 1], ts[i1], xtol=1e-14)
    return dict(t_down=t_down, t_up=t_up, depth=-y[i0:i1].min(), x=_swing_foot(angles, t_down)[0],
                rest_min=y[i1:].min())


def test_the_dip_is_a_graze(dip):
    """Physics of the input point, computed here: a shallow, brief dip mid-swing, foot ahead."""
    assert 0.1e-3 < dip["depth"] < 0.6e-3
    assert 3e-3 < dip["t_up"] - dip["t_down"] < 10e-3
    assert dip["t_up"] < T_Q  # back above ground while the swing leg is still being brought forward
    assert dip["rest_min"] > 0  # and it stays up for the rest of the quintic
    assert dip["x"] > 0  # ahead of the stance foot: a premature touchdown, not a scuff behind


def test_default_settings_catch_the_dip(dip):
    st = StepSettings.from_config(Config())
    assert st.max_step < dip["t_up"] - dip["t_down"]
    r = step_from_speed(BP, st, SPEED, DIP_FOOT_PLACEMENT, 0.18)
    assert r.failure in (Failure.SWING_TOO_SHORT, Failure.STUBBING), r.failure
    assert not r.ok and math.isnan(r.next_speed)
    # the simulator stopped at the start of the dip, not at some later contact
    assert abs(r.failure_time - dip["t_down"]) < 1e-6, (r.failure_time, dip["t_down"])
    # a finer step cap finds the same event (note: a 50 ms cap, `simulation.max_step: 0.05`, steps
    # over this dip and reports the step as OK; that is why the default cap is 2 ms)
    fine = StepSettings.from_config(replace(Config(), **{"simulation.max_step": 5e-4}))
    r2 = step_from_speed(BP, fine, SPEED, DIP_FOOT_PLACEMENT, 0.18)
    assert r2.failure == r.failure and abs(r2.failure_time - r.failure_time) < 1e-8


def test_just_past_the_edge_the_foot_clears_and_the_step_goes_on():
    """The other side of the edge: the foot clears the ground (independently computed) and the
    simulator must not report a premature touchdown."""
    angles = independent_phase_a(SPEED, CLEAR_FOOT_PLACEMENT)
    ts = np.arange(0.0, T_Q, 5e-5)
    y = _geometry(angles(ts))[2][:, 1]
    assert 0 < y[ts > 0.05].min() < 0.5e-3  # a near miss, not a wide clearance
    r = step_from_speed(BP, StepSettings.from_config(Config()), SPEED, CLEAR_FOOT_PLACEMENT, 0.18)
    assert r.swing_time > T_Q
    assert r.failure not in (Failure.SWING_TOO_SHORT, Failure.STUBBING) or r.failure_time > T_Q
