"""The field's foot-placement laws (issue 32, ``control/peers.py``): each law against its source's
closed form or the LIP's own solution, the LIP fitted to the gait, and the laws walking the robot."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from deadbeat_cli.config import load_config, replace
from deadbeat_cli.control.deadbeat import ControlBounds
from deadbeat_cli.control.footholds import step_length_for
from deadbeat_cli.control.peers import (
    LAWS,
    PeerController,
    capture_gain,
    capture_offset,
    capture_point,
    hlip_deadbeat_gain,
    hlip_gain,
    hlip_matrices,
    impulsive_transition,
    lip_flow,
    neutral_point_eigenvalue,
    pendulum_of,
    raibert_gain,
    stone_push_off,
)
from deadbeat_cli.errors import ConfigError
from deadbeat_cli.model.kinematics import center_of_mass
from deadbeat_cli.scenarios.controllers import peer_controller
from deadbeat_cli.scenarios.loop import closed_loop
from deadbeat_cli.scenarios.runner import random_stones
from deadbeat_cli.sim.build import simulated_plant
from deadbeat_cli.sim.step import mid_stance_state, step_from_speed
from tests.conftest import PAPER_YAML, ROOT, run_cli

GAIT = -1.1148  # the paper robot's periodic mid-stance speed at the nominal controls (ideal)
BOUNDS = ControlBounds(foot_placement=(0.2, 0.6), push_off=(0.0, 1.0))

lams = st.floats(1.5, 6.0)
times = st.floats(0.2, 0.8)


def _lip_continuous(lam: float) -> np.ndarray:
    return np.array([[0.0, 1.0], [lam * lam, 0.0]])


@settings(max_examples=40, deadline=None)
@given(lam=lams, ts=times, td=st.floats(0.0, 0.2))
def test_hlip_matrices_are_the_lip_flow_through_a_step(lam, ts, td):
    """A and B against the matrix exponential of the continuous LIP (Xiong and Ames 2022, eq. 9)."""
    E = expm(_lip_continuous(lam) * ts)
    A, B = hlip_matrices(lam, ts, td)
    np.testing.assert_allclose(A, E @ np.array([[1.0, td], [0.0, 1.0]]), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(B[:, 0], E @ np.array([-1.0, 0.0]), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(lip_flow(lam, ts), E, rtol=1e-10, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(lam=lams, ts=times, td=st.floats(0.0, 0.2))
def test_hlip_deadbeat_gain_is_ackermanns(lam, ts, td):
    """The closed form ``K = [1, T_D + coth(lam T_S) / lam]`` against pole placement at zero by
    Ackermann's formula on (A, B) (``u = -K_a x``, ``K_a = [0 1] [B AB]^-1 A^2``): the same gain,
    and ``A + B K`` nilpotent (the LIP on its orbit after two steps)."""
    E = expm(_lip_continuous(lam) * ts)
    A = E @ np.array([[1.0, td], [0.0, 1.0]])
    B = E @ np.array([[-1.0], [0.0]])
    ctrb = np.column_stack([B[:, 0], (A @ B)[:, 0]])
    k_ack = -np.array([0.0, 1.0]) @ np.linalg.solve(ctrb, A @ A)
    K = hlip_deadbeat_gain(lam, ts, td)
    np.testing.assert_allclose(K, k_ack, rtol=1e-8)
    closed = A + B @ K[None, :]
    assert np.max(np.abs(closed @ closed)) < 1e-9 * max(1.0, np.max(np.abs(A)) ** 2)


def _lip_rhs(lam):
    return lambda t, x: [x[1], lam * lam * x[0]]


@settings(max_examples=25, deadline=None)
@given(lam=lams, p=st.floats(-0.3, 0.3), v=st.floats(-1.5, 1.5))
def test_the_capture_point_brings_the_lip_to_rest(lam, p, v):
    """A foot at ``xi = p + v / omega`` stops the LIP (its state decays to the foot, Pratt et al.
    2006); 2 cm further or nearer, it falls away (the LIP integrated, not the formula)."""
    xi = capture_point(p, v, lam)
    t_end = 8.0 / lam  # e^-8 of the stable mode left
    rest = solve_ivp(_lip_rhs(lam), (0, t_end), [p - xi, v], rtol=1e-12, atol=1e-13).y[:, -1]
    assert np.max(np.abs(rest)) < 1e-3 * (abs(v) / lam + abs(v)) + 1e-7
    for miss in (-0.02, 0.02):
        off = solve_ivp(_lip_rhs(lam), (0, t_end), [p - xi - miss, v], rtol=1e-12, atol=1e-13).y[0, -1]
        assert abs(off) > 1.0


@settings(max_examples=20, deadline=None)
@given(lam=lams, T=times, L=st.floats(0.2, 0.9))
def test_the_capture_offset_walks_on_with_the_step_length(lam, T, L):
    """Stepping to ``xi - b`` every ``T`` s with ``b = L / (e^{omega T} - 1)`` (Koolen et al. 2012)
    gives steps of ``L`` on the integrated LIP, from any start after the first step."""
    b = capture_offset(L, lam, T)
    x = np.array([0.05, 0.4])  # relative to the stance foot
    lengths = []
    for _ in range(6):
        x = solve_ivp(_lip_rhs(lam), (0, T), x, rtol=1e-11, atol=1e-12).y[:, -1]
        u = capture_point(x[0], x[1], lam) - b
        lengths.append(u)
        x = np.array([x[0] - u, x[1]])
    np.testing.assert_allclose(lengths[1:], L, rtol=1e-6)


@pytest.fixture(scope="module")
def gait_pendulum(biped, paper_cfg):
    bp, stt = biped
    n = paper_cfg.nominal
    step = step_from_speed(bp, stt, GAIT, n.foot_placement, n.push_off)
    return pendulum_of(bp, step, mid_stance_state(stt, GAIT)), step


def test_the_pendulum_is_the_gaits(biped, gait_pendulum):
    """z0 the centre of mass over the foot at mid-stance; J its forward velocity per rad/s, from
    positions along the mid-stance motion (finite differences, not the Jacobian); T_S and T1 the
    gait step's (0.57 s and 0.278 s, model notes); u* its step length 2 L sin(0.375)."""
    bp, stt = biped
    pend, step = gait_pendulum
    th, thd = mid_stance_state(stt, GAIT)
    h = 1e-6
    q = lambda t: np.concatenate([[0.0, 0.0], th + t * thd])  # noqa: E731
    v = (center_of_mass(bp, q(h)) - center_of_mass(bp, q(-h))) / (2 * h)
    assert pend.com_rate == pytest.approx(v[0] / abs(GAIT), rel=1e-7)
    assert v[0] > 0  # walking forward
    assert pend.height == pytest.approx(center_of_mass(bp, q(0.0))[1], rel=1e-12)
    assert 0.9 < pend.height < 1.3
    assert pend.step_time == pytest.approx(0.57, abs=0.01)
    assert pend.swing_time == pytest.approx(0.278, abs=0.002)
    assert pend.step_length == pytest.approx(2 * math.sin(0.375), rel=1e-4)


def test_the_gains_are_the_laws(gait_pendulum):
    """H-LIP's per m/s of mid-stance velocity is ``K E(T1) e_v``; the capture point's
    ``e^{omega T1} / omega``; H-LIP's exceeds it by its ``coth(lam T_S) > 1``."""
    pend, _ = gait_pendulum
    lam, t1 = pend.lam, pend.swing_time
    assert capture_gain(pend) == pytest.approx(math.exp(lam * t1) / lam, rel=1e-12)
    expect = math.sinh(lam * t1) / lam + math.cosh(lam * t1) / (lam * math.tanh(lam * pend.step_time))
    assert hlip_gain(pend) == pytest.approx(expect, rel=1e-12)
    assert hlip_gain(pend) > capture_gain(pend)


@settings(max_examples=40, deadline=None)
@given(lam=lams, ts=times)
def test_the_neutral_point_steps_the_lip_with_its_eigenvalue(lam, ts):
    """Raibert's neutral point (the foot ``v T / 2`` ahead at the strike) is H-LIP's step with
    ``K = [1, T / 2]``: integrated through a step, the deviation from the orbit shrinks by the
    eigenvalue ``cosh(lam T) - (lam T / 2) sinh(lam T)`` (the other is zero)."""
    A, B = hlip_matrices(lam, ts)
    M = A + B @ np.array([[1.0, ts / 2]])
    ev = np.sort(np.linalg.eigvals(M).real)
    rho = neutral_point_eigenvalue(lam, ts)
    np.testing.assert_allclose(sorted([0.0, rho]), ev, atol=1e-9 * max(1.0, abs(rho)))
    # a strike state [p, v]: the foot at p + v T / 2 ahead, then the LIP flows for T
    p, v = 0.1, 0.4
    nxt = solve_ivp(lambda t, x: [x[1], lam * lam * x[0]], (0.0, ts), [p - (p + v * ts / 2), v],
                    rtol=1e-11, atol=1e-12).y[:, -1]
    np.testing.assert_allclose(nxt, M @ [p, v], rtol=1e-7, atol=1e-9)


def test_raiberts_gain_is_the_neutral_point_carried_from_mid_stance(gait_pendulum):
    pend, _ = gait_pendulum
    lam, t1, T = pend.lam, pend.swing_time, pend.step_time
    expect = math.sinh(lam * t1) / lam + 0.5 * T * math.cosh(lam * t1)
    assert raibert_gain(pend) == pytest.approx(expect, rel=1e-12)
    assert 0.0 < neutral_point_eigenvalue(lam, T) < 1.0  # converges, not in one step


@pytest.mark.parametrize("law", list(LAWS))
def test_a_peer_decides_the_gait_at_the_gait_and_steps_longer_when_fast(biped, paper_cfg, gait_pendulum, law):
    bp, _ = biped
    pend, _ = gait_pendulum
    c = PeerController(law, pend, LAWS[law](pend), bp, paper_cfg.control, BOUNDS, 0.18)
    d = c(GAIT, GAIT)
    assert d.foot_placement == pytest.approx(0.375, abs=2e-4)  # the gait's, by the calibration
    assert d.push_off == 0.18 and d.mode == law and not d.saturated
    fast, slow = c(-1.3, GAIT), c(-0.9, GAIT)
    assert slow.foot_placement < d.foot_placement < fast.foot_placement
    # the step lengths differ by the law's gain times the mid-stance velocity's difference
    du = step_length_for(bp, paper_cfg.control, fast.foot_placement) - \
        step_length_for(bp, paper_cfg.control, slow.foot_placement)
    assert du == pytest.approx(LAWS[law](pend) * pend.com_rate * 0.4, rel=1e-6)
    assert c(GAIT, GAIT, 0.5).foot_placement == 0.5  # a stepping stone is taken as it is
    far = c(-3.0, GAIT)
    assert far.saturated and far.foot_placement == 0.6


@pytest.mark.parametrize("law", list(LAWS))
def test_a_peer_walks_100_steps_and_recovers_on_the_ideal_plant(paper_cfg, law):
    """Undisturbed from the gait: 100 steps on it; from -0.9 and -1.3 rad/s back within 1 %
    in 10 steps (not in one: the LIP's deadbeat is not the robot's)."""
    cfg = replace(paper_cfg, **{"controller.kind": law})
    c = peer_controller(cfg, BOUNDS, GAIT)
    plant = simulated_plant(cfg)
    walk = list(closed_loop(plant, c, GAIT, [GAIT] * 100))
    assert len(walk) == 100 and walk[-1].ok
    assert max(abs(w.result.next_speed - GAIT) for w in walk) < 1e-3
    for start in (-0.9, -1.3):
        walk = list(closed_loop(plant, c, start, [GAIT] * 10))
        assert walk[-1].ok
        assert abs(walk[-1].result.next_speed - GAIT) < 0.01 * abs(GAIT)
        assert abs(walk[0].result.next_speed - GAIT) > 0.005  # not deadbeat on the robot


@settings(max_examples=60, deadline=None)
@given(v=st.floats(0.1, 3.0), push=st.floats(0.0, 2.0), half=st.floats(0.05, 0.6))
def test_the_impulsive_transition_is_the_point_masss_momentum(v, push, half):
    """Kuo's ``v+ = v- cos 2a + P sin 2a`` from the vectors: the mass moving across the trailing leg,
    the push-off impulse along it, then the leading leg's plastic collision removing the velocity
    along that leg (what remains is across it)."""
    s, c = math.sin(half), math.cos(half)
    trailing, leading = np.array([s, c]), np.array([-s, c])  # foot -> mass, feet 2a apart
    before = v * np.array([c, -s]) + push * trailing
    after = before - (before @ leading) * leading
    assert after @ leading == pytest.approx(0.0, abs=1e-12)
    sign = math.copysign(1.0, after @ np.array([c, s]))
    assert impulsive_transition(v, push, half) == pytest.approx(sign * np.linalg.norm(after), abs=1e-12)


def _lip_to(lam: float, p: float, v: float, target: float) -> float:
    """The LIP's velocity when its position first reaches ``target`` (integrated)."""
    ev = lambda t, x: x[0] - target  # noqa: E731
    ev.terminal = True
    sol = solve_ivp(lambda t, x: [x[1], lam * lam * x[0]], (0.0, 5.0), [p, v], events=ev,
                    rtol=1e-11, atol=1e-12)
    assert sol.t_events[0].size == 1
    return float(sol.y_events[0][0][1])


@pytest.mark.parametrize("speed, ref, scale", [(GAIT, GAIT, 1.0), (-1.0, GAIT, 1.2), (-1.2, -1.05, 0.9)])
def test_the_stone_push_off_brings_the_lip_to_the_reference(gait_pendulum, speed, ref, scale):
    """Integrated: the LIP from mid-stance (``p0``, ``J |s|``) to the strike (the gait's strike
    position, integrated over T1, moved by half the change of step length), the transition with
    the law's push-off, the new stance from ``p- - L`` back to ``p0``: there at ``J |r|``."""
    pend, _ = gait_pendulum
    lam, J, p0 = pend.lam, pend.com_rate, pend.offset
    sol = solve_ivp(lambda t, x: [x[1], lam * lam * x[0]], (0.0, pend.swing_time),
                    [p0, J * pend.speed], rtol=1e-11, atol=1e-12)
    L = scale * pend.step_length
    strike = float(sol.y[0, -1]) + (L - pend.step_length) / 2
    push = stone_push_off(pend, abs(speed), abs(ref), L)
    v_minus = _lip_to(lam, p0, J * abs(speed), strike)
    v_plus = impulsive_transition(v_minus, push, math.atan2(L / 2, pend.height))
    assert _lip_to(lam, strike - L, v_plus, p0) == pytest.approx(J * abs(ref), rel=1e-7)


@pytest.mark.parametrize("law", list(LAWS))
def test_a_peer_walks_the_stepping_stones_on_its_push_off(biped, paper_cfg, gait_pendulum, law):
    """On the gait's own foot placement at the gait speed the stone law asks the nominal push-off;
    a longer stone more, a faster start less; the paper's 25 stones walked to the end (where the
    nominal push-off fell at the sixth), each step's error bounded."""
    bp, _ = biped
    pend, _ = gait_pendulum
    n = paper_cfg.nominal
    c = PeerController(law, pend, LAWS[law](pend), bp, paper_cfg.control, BOUNDS, n.push_off)
    assert c(GAIT, GAIT, n.foot_placement).push_off == pytest.approx(n.push_off, abs=1e-3)
    assert c(GAIT, GAIT, 0.5).push_off > n.push_off > c(-1.3, GAIT, n.foot_placement).push_off
    cfg = replace(paper_cfg, **{"controller.kind": law})
    sc = cfg.scenarios
    stones = random_stones(*sc.stone_foot_placement, sc.stones, sc.seed)
    walk = list(closed_loop(simulated_plant(cfg), peer_controller(cfg, BOUNDS, GAIT), GAIT,
                            [GAIT] * len(stones), foot_placements=stones))
    assert len(walk) == len(stones) and all(w.ok for w in walk)
    assert [w.decision.foot_placement for w in walk] == stones
    assert max(abs(w.result.next_speed / GAIT - 1) for w in walk) < 0.3
    nominal = list(closed_loop(simulated_plant(cfg), lambda s, r, f=None: dataclasses.replace(
        c(s, r, f), push_off=n.push_off), GAIT, [GAIT] * len(stones), foot_placements=stones))
    assert not nominal[-1].ok and len(nominal) < 10


def test_a_peer_has_no_paper_parts(paper_cfg):
    robust = load_config(ROOT / "configs" / "robust.yaml")
    with pytest.raises(ConfigError, match=r"controller\.sections.*hlip"):
        replace(robust, **{"controller.kind": "hlip"})
    with pytest.raises(ConfigError, match=r"controller\.filter"):
        replace(paper_cfg, **{"controller.kind": "capture-point", "controller.filter": "kalman"})
    with pytest.raises(ConfigError, match="gait's mid-stance speed"):
        peer_controller(replace(paper_cfg, **{"controller.kind": "hlip"}), BOUNDS, None)


def test_the_cli_runs_a_peer_scenario(small_model, tmp_path):
    """``deadbeat scenario perturbation --controller hlip`` walks the law (its mode in steps.csv)
    about the config's gait speed, on robust.yaml too (its sections switched off by the flag);
    an unknown kind is one line naming controller.kind, exit 2."""
    import shutil

    out = tmp_path / "out"
    shutil.copytree(small_model, out)
    r = run_cli("scenario", "perturbation", "--config", str(PAPER_YAML), "--out", str(out),
                "--controller", "hlip", "--no-plots", "--json")
    assert r.returncode == 0, r.stderr
    rows = (out / "scenario-perturbation" / "steps.csv").read_text().splitlines()
    mode = rows[0].split(",").index("mode")
    assert {row.split(",")[mode] for row in rows[1:]} == {"hlip"}
    r = run_cli("scenario", "perturbation", "--config", str(ROOT / "configs" / "robust.yaml"),
                "--out", str(out), "--controller", "nope", "--no-plots")
    assert r.returncode == 2 and "controller.kind" in r.stderr and "Traceback" not in r.stderr
