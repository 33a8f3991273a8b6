"""The stance foot that slides (``simulation.max_slip``, sim/fast/hwloop.py): its dynamics, its
impact and its Painlevé cases against pinocchio (its own chain and coordinates, ``r = T q``,
never the package's mass matrix or Jacobians), its energy, and whole steps against the pinned
foot and MuJoCo."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "model"))
from test_contact_independent import PARAMS, Pin, T  # noqa: E402  (skips without pinocchio)

from deadbeat_cli.config import HardwareConfig, load_config, replace  # noqa: E402
from deadbeat_cli.errors import ConfigError  # noqa: E402
from deadbeat_cli.model.dynamics import total_energy  # noqa: E402
from deadbeat_cli.model.kinematics import Biped  # noqa: E402
from deadbeat_cli.sim.build import build, simulated_plant  # noqa: E402
from deadbeat_cli.sim.fast import CompiledPlant, model_table  # noqa: E402
from deadbeat_cli.sim.fast.dynamics import sliding_dynamics  # noqa: E402
from deadbeat_cli.sim.fast.hwloop import _X_MS, _X_XD, _rk4, _slide_start  # noqa: E402
from deadbeat_cli.sim.fast.hwplant import HardwarePlant  # noqa: E402
from deadbeat_cli.sim.fast.impact import _foot_strike, sliding_strike  # noqa: E402
from deadbeat_cli.sim.step import Failure  # noqa: E402

pin = pytest.importorskip("pinocchio")
IDS = ["paper", "other"]


def _pkg_mass(ref: Pin, th: np.ndarray) -> np.ndarray:
    """Pinocchio's floating-base mass matrix in the package's coordinates, ``T^T M(T q) T``."""
    return T.T @ ref.mass_matrix(T @ np.r_[0.0, 0.0, th]) @ T


def _pinned(ref: Pin, th, thd, tau) -> tuple[np.ndarray, np.ndarray]:
    """Pinocchio's pinned-foot accelerations under ``tau`` and the ground force they need."""
    q, v = np.r_[0.0, 0.0, th], np.r_[0.0, 0.0, thd]
    h = ref.inverse_dynamics_q(q, v, np.zeros(7))[2:]
    thdd = np.linalg.solve(_pkg_mass(ref, th)[2:, 2:], np.r_[0.0, tau] - h)
    return thdd, ref.ground_force_rnea(th, thd, thdd)


def _states(seed: int, n: int = 400):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng.uniform(-0.6, 0.6, 5), rng.uniform(-2.0, 2.0, 5), rng.uniform(-400.0, 400.0, 4)


@pytest.mark.parametrize("p", PARAMS, ids=IDS)
def test_sliding_dynamics_is_pinocchios_floating_base_under_coulomb_friction(p) -> None:
    """With the foot's slide rate in the base velocity and its acceleration in the base's, the
    generalized force pinocchio's RNEA needs is the ground's force on the base rows, with
    ``F_x = -ms F_y``, nothing on the unactuated torso row and the joint torques on the others."""
    bp, ref = Biped.from_params(p), Pin(p)
    tab = model_table(bp, 0.8, 0.005)
    worst, fys = 0.0, []
    for th, thd, tau in list(_states(5, 12)):
        xd = 0.3 * np.sign(thd[0])
        ms = 0.8 * np.sign(xd)
        thdd = np.empty(5)
        xdd = sliding_dynamics(tab, th, thd, tau, ms, thdd)
        g = ref.inverse_dynamics_q(np.r_[0.0, 0.0, th], np.r_[xd, 0.0, thd], np.r_[xdd, 0.0, thdd])
        fx, fy = g[:2]
        worst = max(worst, abs(fx + ms * fy), abs(g[2]), np.abs(g[3:] - tau).max())
        fys.append(fy)
    assert max(np.abs(fys)) > 300.0  # forces of hundreds of newtons
    assert worst < 1e-8


@pytest.mark.parametrize("p", PARAMS, ids=IDS)
@pytest.mark.parametrize("mu", [1.0, 1.5])
def test_a_slide_starts_exactly_where_painleves_condition_allows_one(p, mu) -> None:
    """Off the cone the foot slides against the force it needed, ``sigma = -sign F_x``, if the
    slide accelerates it that way: for one point contact that is ``W_yy - mu sigma W_xy > 0``,
    ``W = J M^-1 J^T`` the contact's inverse inertia (pinocchio's ``crba``); where it fails (Painlevé's
    inconsistent case) the foot jams (``_slide_start`` returns 0)."""
    bp, ref = Biped.from_params(p), Pin(p)
    tab = model_table(bp, mu, 0.005)
    seen = {True: 0, False: 0}
    for th, thd, tau in _states(7):
        _, (fx, fy) = _pinned(ref, th, thd, tau)
        if fy <= 0.0 or abs(fx) <= mu * fy:
            continue  # inside the cone or lifting off: no slide to start
        W = np.linalg.inv(_pkg_mass(ref, th))[:2, :2]  # the foot is the base: J = [I2, 0]
        sigma = -np.sign(fx)
        margin = W[1, 1] - mu * sigma * W[0, 1]
        if abs(margin) < 1e-6 * W[1, 1]:
            continue  # on the boundary itself
        ms = _slide_start(tab, th, thd, tau)
        consistent = margin > 0.0
        assert ms == (sigma * mu if consistent else 0.0), (margin, ms)
        seen[consistent] += 1
    assert min(seen.values()) >= 10, seen  # both cases exercised


@pytest.mark.parametrize("p", PARAMS, ids=IDS)
def test_the_landing_foot_slides_through_the_impact_on_the_cone(p) -> None:
    """``sliding_strike`` against pinocchio's mass matrix and swing-foot Jacobian: momentum
    ``M (qd+ - qd-) = J2^T I2 + J1^T I1`` with the old stance foot's slide in ``qd-``, the landing
    foot's normal rate zero, its impulse on the cone's edge and its slide against its friction; a
    landing inside the cone is eq. 3's sticking one; a Painlevé case lands stuck."""
    bp, ref = Biped.from_params(p), Pin(p)
    mu = 0.3
    tab = model_table(bp, mu, 0.005)
    rng = np.random.default_rng(9)
    kinds = {"stuck": 0, "slides": 0, "jams": 0, "lifts": 0}
    for _ in range(200):
        th = np.r_[rng.uniform(-0.3, 0.3), rng.uniform(-0.6, 0.6, 4)]
        thd = rng.uniform(-2.0, 2.0, 5)
        xd, push = rng.uniform(-0.2, 0.2), rng.uniform(0.0, 60.0)
        qd, i2, i1 = np.empty(7), np.empty(2), np.empty(2)
        slide = sliding_strike(tab, th, thd, xd, push, mu, qd, i2, i1)
        stick, s2 = np.empty(7), np.empty(2)
        _foot_strike(tab, th, thd, push, stick, s2, np.empty(2))
        r = T @ np.r_[0.0, 0.0, th]
        ref.placements(r)
        J2 = ref.jacobian_xy(r, ref.swing_foot) @ T
        qd_minus = np.r_[xd, 0.0, thd]
        M = _pkg_mass(ref, th)
        assert np.allclose(M @ (qd - qd_minus), J2.T @ i2 + np.r_[i1, np.zeros(5)], atol=1e-8)
        assert abs(J2[1] @ qd) < 1e-10
        if i2[1] <= 0.0:  # the landing foot lifts off again: the step's flight
            kinds["lifts"] += 1
        elif slide != 0.0:
            kinds["slides"] += 1
            assert abs(abs(i2[0]) - mu * i2[1]) < 1e-8 and slide * i2[0] < 0.0
            assert slide == pytest.approx(J2[0] @ qd, abs=1e-12)
        else:
            assert abs(J2[0] @ qd) < 1e-10  # the landing foot at rest
            if xd == 0.0 or abs(i2[0]) <= mu * i2[1]:
                kinds["stuck"] += 1
            else:
                kinds["jams"] += 1
        if xd == 0.0 and abs(s2[0]) <= mu * s2[1]:
            assert np.allclose(qd, stick, atol=1e-12)
    assert kinds["slides"] >= 10 and kinds["stuck"] + kinds["jams"] >= 10, kinds


def test_a_sliding_timestep_gains_the_motors_work_and_loses_the_frictions() -> None:
    """Over one RK4 step of a sliding foot the biped's energy (``model.dynamics``' floating base:
    another code path) changes by the held torques' work on the joints plus the friction's on the
    foot, ``integral F_x xd dt`` with ``F_x = -ms F_y`` (pinocchio's ground force; Simpson's rule), to
    the step's accuracy."""
    p = PARAMS[0]
    bp, ref = Biped.from_params(p), Pin(p)
    mu = 0.7
    tab = model_table(bp, mu, 0.005)
    h = 2e-5
    checked = 0
    for th, thd, tau in _states(11, 40):
        xs = np.array([0.0, 0.2, mu, 0.0])
        thdd = np.empty(5)
        xdd = sliding_dynamics(tab, th, thd, tau, mu, thdd)
        fy = ref.inverse_dynamics_q(np.r_[0.0, 0.0, th], np.r_[0.2, 0.0, thd], np.r_[xdd, 0.0, thdd])[1]
        if fy < 50.0:
            continue  # the foot pressed on the floor
        checked += 1
        tho, thdo, xo = np.empty(5), np.empty(5), np.empty(2)
        _rk4(tab, th, thd, tau, h, tho, thdo, xs, xo)

        def force_x(th_, thd_, xd_, tau=tau):
            thdd = np.empty(5)
            xdd = sliding_dynamics(tab, th_, thd_, tau, mu, thdd)
            q, v, a = np.r_[0.0, 0.0, th_], np.r_[xd_, 0.0, thd_], np.r_[xdd, 0.0, thdd]
            return ref.inverse_dynamics_q(q, v, a)[0]

        e0 = total_energy(bp, np.r_[0.0, 0.0, th], np.r_[xs[_X_XD], 0.0, thd])
        e1 = total_energy(bp, np.r_[xo[0], 0.0, tho], np.r_[xo[1], 0.0, thdo])
        joints = tau @ (tho[1:] - th[1:])
        thm, thdm, xm = np.empty(5), np.empty(5), np.empty(2)
        _rk4(tab, th, thd, tau, 0.5 * h, thm, thdm, xs, xm)  # the midpoint, for Simpson's rule
        friction = (force_x(th, thd, xs[_X_XD]) * xs[_X_XD] + 4.0 * force_x(thm, thdm, xm[1]) * xm[1]
                    + force_x(tho, thdo, xo[1]) * xo[1]) * h / 6.0
        assert friction < 0.0 and xs[_X_MS] == mu
        assert abs(e1 - e0 - joints - friction) < 1e-6 * (abs(joints) + abs(friction))
    assert checked >= 5


# ------------------------------------------------------------------------------ whole steps
HW = load_config("configs/hardware.yaml")
#: its swing and robot, the hardware ideal (the plants compared, not the sensors)
RIGID = replace(dataclasses.replace(HW, hardware=HardwareConfig()), **{"simulation.simulator": "fast"})
GAIT = np.array([[-1.08, HW.nominal.foot_placement, HW.nominal.push_off]])


@pytest.mark.parametrize(("friction", "pinned", "sliding", "tight"), [
    (2.0, 0, 0, 0),   # never off the cone
    (0.75, 7, 0, 7),  # off it: the pinned foot fails, the sliding one walks (its slide under 5 mm)
])
def test_the_gait_step_slides_where_the_pinned_foot_would_fail(friction, pinned, sliding, tight) -> None:
    """configs/hardware.yaml's gait step needs a friction of 0.774 under computed torque (the pinned
    cone's verdict below it is ``slip``); its foot slides at 0.75 and walks on, as MuJoCo's does
    (next test); with a ``max_slip`` of 0.1 mm the same slide is ``slip``."""
    cone = replace(RIGID, **{"simulation.friction": friction})
    closed = simulated_plant(cone)
    assert isinstance(closed, CompiledPlant)
    slides = simulated_plant(replace(cone, **{"simulation.max_slip": 0.005}))
    assert isinstance(slides, HardwarePlant)
    got = (int(closed.evaluate(GAIT).failure[0]), int(slides.evaluate(GAIT).failure[0]),
           int(simulated_plant(replace(cone, **{"simulation.max_slip": 1e-4})).evaluate(GAIT).failure[0]))
    assert got == (pinned, sliding, tight)
    if pinned == 0:  # within the cone the sliding plant's loop approaches the closed form (4 kHz)
        a, b = closed.evaluate(GAIT).next_speed[0], slides.evaluate(GAIT).next_speed[0]
        assert abs(b / a - 1.0) < 1e-4


def test_mujoco_at_the_same_friction_walks_and_fails_the_same_gait_steps() -> None:
    """The independent engine on the same step: at 0.75 both walk (the rigid foot slides, under the
    5 mm of ``max_slip``), at 0.7 both lose the foot, ``slip`` on both; where both walk the next
    speeds agree within 1 %."""
    for friction, walks in ((0.75, True), (0.7, False)):
        mj = simulated_plant(replace(RIGID, **{"simulation.simulator": "mujoco",
                                               "mujoco.friction": friction}))
        rigid = simulated_plant(replace(RIGID, **{"simulation.friction": friction,
                                                  "simulation.max_slip": 0.005}))
        a, b = mj.evaluate(GAIT), rigid.evaluate(GAIT)
        assert bool(a.valid[0]) == bool(b.valid[0]) == walks
        assert int(a.failure[0]) == int(b.failure[0]) == (0 if walks else int(Failure.SLIP))
        if walks:
            assert abs(a.next_speed[0] / b.next_speed[0] - 1.0) < 0.01


ROBUST = replace(load_config("configs/robust.yaml"), **{
    "controller.sections": None, "controller.rescue.sections": None, "control.tracking": "computed-torque"})


@pytest.mark.parametrize(("row", "failure"), [
    ((-1.1, 0.4, 0.5), Failure.SLIP),     # MuJoCo's foot hops 7.6 mm back, carrying the robot
    ((-0.8, 0.5, 0.2), Failure.SLIP),     # the same, 20 mm
    ((-1.3, 0.45, 0.5), Failure.FLIGHT),  # it hops up to 1 mm high, carrying a quarter of it
])
def test_a_hopping_foot_is_named_by_the_load_it_carries_as_the_rigid_foot_is(row, failure) -> None:
    """On robust.yaml's grid at friction 1, MuJoCo's stance foot does not slide smoothly where the
    rigid one slides: it hops, its normal force alternating between nothing and kilonewton spikes,
    so its depth (often above the floor) says nothing of its load. Named by the force its touch
    sensor reads, averaged over its travel (below half the robot's weight: ``flight``), it fails
    as the rigid sliding foot does, which slides loaded (``slip``) or lifts off (``flight``)."""
    x = np.array([row])
    mj = simulated_plant(replace(ROBUST, **{"simulation.simulator": "mujoco", "mujoco.friction": 1.0}))
    rigid = simulated_plant(replace(ROBUST, **{"simulation.friction": 1.0, "simulation.max_slip": 0.005}))
    assert int(mj.evaluate(x).failure[0]) == int(rigid.evaluate(x).failure[0]) == int(failure)


@pytest.mark.parametrize(("changes", "field"), [
    ({"simulation.max_slip": 0.005}, "simulation.max_slip"),  # no cone to slide on
    ({"simulation.max_slip": 0.005, "simulation.friction": 1.0, "simulation.simulator": "reference"},
     "simulation.max_slip"),
    ({"simulation.max_slip": 0.005, "simulation.friction": 1.0, "control.tracking": "ideal"},
     "simulation.max_slip"),
    ({"simulation.max_slip": 0.005, "simulation.friction": 1.0, "controller.sections": [0.1]},
     "controller.sections"),
    ({"simulation.max_slip": -0.001, "simulation.friction": 1.0}, "simulation.max_slip"),
])
def test_what_the_sliding_foot_cannot_do_is_refused_when_the_config_is_read(changes, field) -> None:
    base = replace(load_config("configs/paper.yaml"), **{"control.tracking": "computed-torque"})
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        replace(base, **changes)


def test_on_mujoco_the_floor_is_mujocos_own_and_design_refuses_the_slide(tmp_path) -> None:
    from deadbeat_cli.errors import UserError
    from deadbeat_cli.stages.design import design_stage

    with pytest.raises(ConfigError, match=r"simulation\.max_slip"):
        replace(HW, **{"simulation.max_slip": 0.005})
    assert build(RIGID)[1].max_slip is None
    sliding = replace(RIGID, **{"simulation.friction": 1.0, "simulation.max_slip": 0.005})
    with pytest.raises(UserError, match=r"simulation\.max_slip"):
        design_stage(sliding, tmp_path)
    assert not any(tmp_path.iterdir())


def test_summaries_name_the_floor_a_number_was_walked_on() -> None:
    from deadbeat_cli.config import MujocoConfig, SimulationConfig
    from deadbeat_cli.sim.plant import floor_name

    def floor(simulator, friction, max_slip, mujoco_friction):
        return floor_name(SimulationConfig(simulator=simulator, friction=friction, max_slip=max_slip),
                          MujocoConfig(friction=mujoco_friction))

    assert floor("mujoco", None, None, 1.0) == "MuJoCo's floor, friction 1"
    assert floor("fast", None, None, 10.0) == "the stance foot pinned"
    assert floor("fast", 0.8, None, 10.0) == "a friction cone of 0.8"
    sliding = floor("fast", 0.8, 0.005, 10.0)
    assert sliding == "a friction cone of 0.8, the foot sliding on it (slip past 5 mm)"


def test_a_slide_within_the_cone_stops_where_friction_brings_it_to_rest_and_sticks() -> None:
    """A foot sliding at 1 cm/s where the pinned force is well inside the cone: friction decelerates
    it (its acceleration against the slide), the slide's end is found within the timestep at
    ``xd0 / |xdd0|`` to first order, and the foot sticks there (``_at_rest``)."""
    from deadbeat_cli.sim.fast.events import _ACTIVE_A, _N_EV
    from deadbeat_cli.sim.fast.hwloop import _X_X, _guards, _timestep
    from deadbeat_cli.sim.fast.tables import _N_PH

    bp = Biped.from_params(PARAMS[0])
    mu = 2.0
    tab = model_table(bp, mu, 0.005)
    th = np.array([0.05, -0.1, 0.1, 0.0, -0.4])  # upright on the stance leg, at rest
    thd = np.zeros(5)
    tau = np.zeros(4)
    thdd = np.empty(5)
    _, (fx, fy) = _pinned(Pin(PARAMS[0]), th, thd, tau)
    assert fy > 300.0 and abs(fx) < 0.5 * mu * fy  # well inside the cone
    xd0 = 0.01
    xs = np.array([0.0, xd0, mu, 0.0])
    xdd0 = sliding_dynamics(tab, th, thd, tau, mu, thdd)
    assert xdd0 < 0.0  # friction against the slide
    t_stop = xd0 / -xdd0
    h = 4.0 * t_stop
    gold, work, fmin = np.empty(_N_EV), np.zeros(6), np.full(1, np.inf)
    ph = np.zeros(_N_PH)  # flat ground
    _guards(tab, ph, th, thd, tau, mu, gold)
    ev, done = _timestep(tab, ph, th, thd, tau, h, _ACTIVE_A, gold, work, fmin, xs)
    assert ev == -1 and done == h  # no guard fired: the foot came to rest and stuck
    assert xs[_X_MS] == 0.0 and xs[_X_XD] == 0.0
    assert xs[_X_X] == pytest.approx(0.5 * xd0 * t_stop, rel=0.05)  # the slide's length, xd0^2 / 2|xdd|


def test_a_slide_that_diverges_ends_the_step_as_slip_not_as_an_error() -> None:
    """From -2.09 rad/s (foot placement 0.4375, the gait's push-off) hardware.yaml's step on a cone
    of 1.0 slides into a singular mode of eqs. 1-2: within one timestep the rates went from -2 to
    9e8 rad/s and the next solve met NaN (a ``LinAlgError`` out of ``bench/push_edges.py --slide``).
    The phase ends there as ``slip`` (``hwloop.DIVERGED``); MuJoCo on the same floor loses the foot
    too."""
    row = np.array([[-2.08945671, 0.4375, HW.nominal.push_off]])
    rigid = simulated_plant(replace(RIGID, **{"simulation.friction": 1.0, "simulation.max_slip": 0.005}))
    assert int(rigid.evaluate(row).failure[0]) == int(Failure.SLIP)
    mj = simulated_plant(replace(RIGID, **{"simulation.simulator": "mujoco", "mujoco.friction": 1.0}))
    assert int(mj.evaluate(row).failure[0]) != int(Failure.OK)
