"""Ground reaction (eq. 1, rows 1-2) and foot-strike (eq. 3) against independent computations.

Everything on the reference side comes from the pinocchio model of ``test_pinocchio.py`` (its own
chain, its own coordinates ``r = T q``) and from pinocchio's algorithms, never from the package's
mass matrix, bias forces, Jacobians or COM tables:

- stance-foot ground force ``P_C1`` (what the ``flight`` failure tests, ``sim.step._ground_force_y``
  and the compiled ``sim.fast.events._events``): the foot is pinned, so with ``qdd = [0, 0, thdd]`` the
  generalized force inverse dynamics needs on the base (x, y) rows, ``rnea(r, rd, rdd)[:2]``, is the
  ground's force on the foot (the torques act on the relative joints only, so they do not enter the
  base rows); and, by the total linear momentum, ``P_C1 = m (a_com + g e_y)`` with ``a_com`` from
  ``pin.centerOfMass(model, data, r, rd, rdd)`` (kinematics only, no dynamics);
- eq. 8 of the fast simulator: with ``th1dd`` from ``sim.fast.dynamics._accel`` the torso row of the
  generalized force is zero (unactuated), and ``th1dd`` is the root of that row solved with
  pinocchio's ``crba`` and ``rnea``;
- foot-strike (eq. 3, ``model.impact.foot_strike`` and ``sim.fast.impact._foot_strike``): pinocchio's
  ``impulseDynamics`` (plastic, restitution 0) in two forms, with the swing-foot Jacobian as an
  explicit constraint matrix and with a ``RigidConstraintModel`` (3-D point contact on the swing
  calf; its z row is void in the plane, so a tiny proximal damping ``mu`` is needed: the result is
  off by O(mu)). The push-off ``I_C1`` (direction from pinocchio's own foot and knee positions) is
  a generalized impulse ``J1^T I_C1`` added first: ``v- <- v- + M^-1 J1^T I_C1``;
- a push on the torso (``model.impact.push_response``, the compiled ``sim.fast.pushes._push``):
  under computed torque pinocchio's ``impulseDynamics`` with the stance foot as the constraint
  after the push's generalized impulse; under ideal tracking pinocchio's centre-of-mass Jacobian
  and the angular momentum about the foot (the push's moment, nothing else).

Sign conventions: pinocchio's gravity is ``(0, -g, 0)``; a positive y force on the base is the ground
pushing up (at rest it is ``+m g``); pinocchio's contact impulse satisfies ``M (v+ - v-) = J^T I``,
which is the sign of eq. 3's ``I_C2`` (``[[M, -J2^T], [J2, 0]]``). A flipped sign or a missing term
anywhere shows up as an error of the order of the (asserted non-zero) magnitudes.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_pinocchio import PARAMS, T, build_pinocchio  # skips this module when pinocchio is missing

from deadbeat_cli.model.dynamics import stance_dynamics
from deadbeat_cli.model.impact import foot_strike, push_response
from deadbeat_cli.model.kinematics import Biped
from deadbeat_cli.model.params import BipedParams
from deadbeat_cli.sim import fast
from deadbeat_cli.sim.fast.dynamics import _accel, _trig
from deadbeat_cli.sim.fast.events import (
    _EV_CONE,
    _EV_FORCE,
    _EV_HIP,
    _EV_MID,
    _EV_RATE,
    _EV_SWING,
    _N_EV,
    _events,
)
from deadbeat_cli.sim.fast.impact import _foot_strike
from deadbeat_cli.sim.fast.pushes import _push_impulse
from deadbeat_cli.sim.step import _ground_force_y

pin = pytest.importorskip("pinocchio")

T_INV = np.linalg.inv(T)
IDS = ["paper", "other"]
N_STATES = 10


class Pin:
    """The pinocchio biped with a stance-foot frame, and the few quantities the tests need."""

    def __init__(self, p: BipedParams) -> None:
        self.p = p
        self.model, self.swing_foot = build_pinocchio(p)
        self.ankle = self.model.getJointId("stance_ankle")
        self.stance_foot = self.model.addFrame(
            pin.Frame("stance_foot", self.ankle, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
        self.data = self.model.createData()
        self.mass = pin.computeTotalMass(self.model)

    def mass_matrix(self, r: np.ndarray) -> np.ndarray:
        M = pin.crba(self.model, self.data, r).copy()
        return np.triu(M) + np.triu(M, 1).T

    def inverse_dynamics_q(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Generalized force in the package's coordinates, ``T^T rnea(T q, T qd, T qdd)``."""
        return T.T @ pin.rnea(self.model, self.data, T @ q, T @ qd, T @ qdd)

    def ground_force_rnea(self, th: np.ndarray, thd: np.ndarray, thdd: np.ndarray) -> np.ndarray:
        q, qd, qdd = (np.concatenate([[0.0, 0.0], v]) for v in (th, thd, thdd))
        tau_r = pin.rnea(self.model, self.data, T @ q, T @ qd, T @ qdd)
        return tau_r[:2].copy()  # the base joints are the foot's x, y (T is the identity there)

    def ground_force_momentum(self, th: np.ndarray, thd: np.ndarray, thdd: np.ndarray) -> np.ndarray:
        q, qd, qdd = (np.concatenate([[0.0, 0.0], v]) for v in (th, thd, thdd))
        pin.centerOfMass(self.model, self.data, T @ q, T @ qd, T @ qdd)
        return self.mass * (self.data.acom[0][:2] + np.array([0.0, self.p.g]))

    def placements(self, r: np.ndarray) -> None:
        pin.forwardKinematics(self.model, self.data, r)
        pin.updateFramePlacements(self.model, self.data)

    def frame_xy(self, fid: int) -> np.ndarray:
        return self.data.oMf[fid].translation[:2].copy()

    def joint_xy(self, name: str) -> np.ndarray:
        return self.data.oMi[self.model.getJointId(name)].translation[:2].copy()

    def jacobian_xy(self, r: np.ndarray, fid: int) -> np.ndarray:
        J = pin.computeFrameJacobian(self.model, self.data, r, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        return J[:2].copy()


def _stance_states(seed: int) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Random (th, thd, thdd): wide postures, rates and prescribed accelerations."""
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-1.2, 1.2, 5), rng.uniform(-3.0, 3.0, 5), rng.uniform(-30.0, 30.0, 5))
            for _ in range(N_STATES)]


# ------------------------------------------------------------------------ ground force, eq. 1
@pytest.mark.parametrize("p", PARAMS, ids=IDS)
def test_stance_ground_force_matches_pinocchio_rnea_and_linear_momentum(p: BipedParams) -> None:
    """``P_C1 = M_xy_theta thdd + h_xy`` (stance_dynamics, _ground_force_y) = pinned RNEA = m (a_com + g)."""
    bp = Biped.from_params(p)
    ref = Pin(p)
    assert ref.mass == pytest.approx(p.total_mass, rel=1e-14)
    force_y = _ground_force_y(bp)
    worst = {"rnea": 0.0, "momentum": 0.0, "rnea-momentum": 0.0, "step": 0.0, "pinned rows": 0.0}
    fys = []
    for th, thd, thdd in _stance_states(seed=11):
        Mth, hth, Mxy, hxy = stance_dynamics(bp, th, thd)
        ours = Mxy @ thdd + hxy
        f_rnea = ref.ground_force_rnea(th, thd, thdd)
        f_mom = ref.ground_force_momentum(th, thd, thdd)
        worst["rnea"] = max(worst["rnea"], np.abs(ours - f_rnea).max())
        worst["momentum"] = max(worst["momentum"], np.abs(ours - f_mom).max())
        worst["rnea-momentum"] = max(worst["rnea-momentum"], np.abs(f_rnea - f_mom).max())
        worst["step"] = max(worst["step"], abs(force_y(th, thd, thdd) - f_rnea[1]))
        # the other five rows of the same call: the pinned stance form of eq. 2
        tau = ref.inverse_dynamics_q(*(np.concatenate([[0.0, 0.0], v]) for v in (th, thd, thdd)))
        worst["pinned rows"] = max(worst["pinned rows"], np.abs(Mth @ thdd + hth - tau[2:]).max())
        fys.append(f_rnea[1])
    fys = np.array(fys)
    # the states exercise the flight condition from both sides, with forces of hundreds of newtons
    assert fys.min() < -50.0 and fys.max() > 500.0, fys
    assert max(worst.values()) < 1e-9, worst


@pytest.mark.parametrize("p", PARAMS, ids=IDS)
def test_stance_ground_force_at_rest_and_in_rigid_spin(p: BipedParams) -> None:
    """Static posture: ``P_C1 = (0, m g)``; rigid spin about the foot: ``m (g e_y - w^2 r_com)``."""
    bp = Biped.from_params(p)
    ref = Pin(p)
    th = np.array([0.1, -0.3, 0.4, 0.2, -0.5])
    zero = np.zeros(5)
    np.testing.assert_allclose(ref.ground_force_rnea(th, zero, zero), [0.0, p.total_mass * p.g], atol=1e-10)
    _, _, Mxy, hxy = stance_dynamics(bp, th, zero)
    np.testing.assert_allclose(Mxy @ zero + hxy, [0.0, p.total_mass * p.g], atol=1e-10)
    # a pure spin of the whole rigid body about the foot (only th0 moves): centripetal pull m w^2 r_com
    thd = np.array([2.0, 0.0, 0.0, 0.0, 0.0])
    pin.centerOfMass(ref.model, ref.data, T @ np.concatenate([[0.0, 0.0], th]))
    r_com = ref.data.com[0][:2]
    expected = p.total_mass * (-(thd[0] ** 2) * r_com + np.array([0.0, p.g]))
    np.testing.assert_allclose(stance_dynamics(bp, th, thd)[3], expected, atol=1e-9)


@pytest.mark.parametrize("p", PARAMS, ids=IDS)
def test_fast_simulator_events_match_pinocchio(p: BipedParams) -> None:
    """The compiled event vector of ``sim.fast``: ground force y (``_EV_FORCE``), swing-foot and hip height.

    ``_events`` is a numba function that is also callable from Python; its inputs (sines, cosines
    and rates of the absolute angles) come from the compiled ``_trig``, as in the simulator.
    """
    bp = Biped.from_params(p)
    ref = Pin(p)
    tab = fast.model_table(bp)
    sa, ca, ad, gv = np.empty(5), np.empty(5), np.empty(5), np.empty(_N_EV)
    worst = {"force": 0.0, "swing": 0.0, "hip": 0.0}
    fys = []
    for th, thd, thdd in _stance_states(seed=12):
        _trig(tab, th, thd, sa, ca, ad)
        _events(tab, th, thd, thdd, sa, ca, ad, gv)
        f_rnea = ref.ground_force_rnea(th, thd, thdd)
        ref.placements(T @ np.concatenate([[0.0, 0.0], th]))
        worst["force"] = max(worst["force"], abs(gv[_EV_FORCE] - f_rnea[1]))
        worst["swing"] = max(worst["swing"], abs(gv[_EV_SWING] - ref.frame_xy(ref.swing_foot)[1]))
        worst["hip"] = max(worst["hip"], abs(gv[_EV_HIP] - ref.joint_xy("hip")[1]))
        assert gv[_EV_RATE] == thd[1] and gv[_EV_MID] == th[0] + th[1]
        assert gv[_EV_CONE] == 1.0  # no friction cone: the pinned foot
        fys.append(f_rnea[1])
    assert min(fys) < -50.0 and max(fys) > 500.0, fys
    assert max(worst.values()) < 1e-9, worst


@pytest.mark.parametrize("p", PARAMS, ids=IDS)
def test_friction_cone_guard_of_both_backends_is_pinocchios_ground_force(p: BipedParams) -> None:
    """``mu F_y - |F_x|`` (``simulation.friction``): the compiled event and the reference backend's
    guard against pinocchio's RNEA ground force, on states inside and outside the cone."""
    from deadbeat_cli.sim.step import _friction_cone

    mu = 0.8
    bp = Biped.from_params(p)
    ref = Pin(p)
    tab = fast.model_table(bp, friction=mu)
    reference = _friction_cone(bp, mu)
    sa, ca, ad, gv = np.empty(5), np.empty(5), np.empty(5), np.empty(_N_EV)
    worst, inside = 0.0, []
    for th, thd, thdd in _stance_states(seed=13):
        _trig(tab, th, thd, sa, ca, ad)
        _events(tab, th, thd, thdd, sa, ca, ad, gv)
        f = ref.ground_force_rnea(th, thd, thdd)
        want = mu * f[1] - abs(f[0])
        worst = max(worst, abs(gv[_EV_CONE] - want), abs(reference(th, thd, thdd) - want))
        inside.append(want > 0)
    assert 0 < sum(inside) < len(inside)
    assert worst < 1e-9, worst


@pytest.mark.parametrize("p", PARAMS, ids=IDS)
def test_fast_simulator_eq8_zeroes_the_torso_row(p: BipedParams) -> None:
    """``sim.fast.dynamics._accel`` (eq. 8): the unactuated torso row of the pinocchio generalized
    force vanishes.

    Pinocchio's own root of that row: ``tau_0(th1dd) = tau_0(0) + M_q[th0, th1] th1dd = 0``.
    """
    bp = Biped.from_params(p)
    ref = Pin(p)
    tab = fast.model_table(bp)
    sa, ca, ad = np.empty(5), np.empty(5), np.empty(5)
    worst_row = worst_th1dd = 0.0
    th1dds = []
    for th, thd, thdd in _stance_states(seed=13):
        q, qd = np.concatenate([[0.0, 0.0], th]), np.concatenate([[0.0, 0.0], thd])
        acc = thdd.copy()
        th1dd = _accel(tab, th, thd, acc, sa, ca, ad)
        assert acc[1] == th1dd and np.array_equal(acc[[0, 2, 3, 4]], thdd[[0, 2, 3, 4]])
        tau = ref.inverse_dynamics_q(q, qd, np.concatenate([[0.0, 0.0], acc]))
        worst_row = max(worst_row, abs(tau[2]))
        acc0 = acc.copy()
        acc0[1] = 0.0
        Mq = T.T @ ref.mass_matrix(T @ q) @ T
        th1dd_pin = -ref.inverse_dynamics_q(q, qd, np.concatenate([[0.0, 0.0], acc0]))[2] / Mq[2, 3]
        worst_th1dd = max(worst_th1dd, abs(th1dd - th1dd_pin))
        th1dds.append(th1dd)
    assert np.abs(th1dds).max() > 5.0, th1dds
    assert worst_row < 1e-9 and worst_th1dd < 1e-10, (worst_row, worst_th1dd)


# ------------------------------------------------------------------------ foot-strike, eq. 3
def _touchdown_states(ref: Pin, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Random pre-impact (th, thd) with the swing foot on the ground, ahead of the stance foot.

    ``th0, th1, th3, th4`` are drawn; ``a2 = th0 + th2`` solves ``l1 cos a2 + l2 cos(a2 + th4) =
    l1 cos a1 + l2 cos a13`` (``y_C2 = 0``) on the forward branch. Checked on pinocchio's geometry.
    """
    p = ref.p
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < N_STATES:
        th0, th1 = rng.uniform(-0.2, 0.2), rng.uniform(-0.6, -0.15)
        th3, th4 = rng.uniform(-0.3, 0.05), rng.uniform(-0.6, 0.0)
        a1, a13 = th0 + th1, th0 + th1 + th3
        k = p.l1 * np.cos(a1) + p.l2 * np.cos(a13)
        z = p.l1 + p.l2 * np.exp(1j * th4)  # l1 cos a2 + l2 cos(a2 + th4) = |z| cos(a2 + arg z)
        if abs(k) > abs(z):
            continue
        a2 = np.arccos(k / abs(z)) - np.angle(z)
        th = np.array([th0, th1, a2 - th0, th3, th4])
        ref.placements(T @ np.concatenate([[0.0, 0.0], th]))
        foot = ref.frame_xy(ref.swing_foot)
        assert abs(foot[1]) < 1e-12, foot
        if foot[0] <= 0.05:
            continue
        out.append((th, rng.uniform(-2.0, 2.0, 5)))
    return out


@pytest.mark.parametrize("push_frac", [0.0, 0.18, 0.9])
@pytest.mark.parametrize("p", PARAMS, ids=IDS)
def test_foot_strike_matches_pinocchio_impulse_dynamics(p: BipedParams, push_frac: float) -> None:
    """eq. 3 (``foot_strike`` and the compiled ``sim.fast.impact._foot_strike``) = ``pin.impulseDynamics``.

    Post-impact rates (r mapped back to q), the ground impulse on the new stance foot C2, and the
    push-off vector, with push-off 0, the paper's nominal 0.18 and a large 0.9 (x M sqrt(g L)).
    """
    bp = Biped.from_params(p)
    ref = Pin(p)
    tab = fast.model_table(bp)
    push = push_frac * p.impulse_scale
    jk = ref.model.getJointId("swing_knee")
    contact = pin.RigidConstraintModel(pin.ContactType.CONTACT_3D, ref.model, jk,
                                       pin.SE3(np.eye(3), np.array([0.0, -p.l2, 0.0])),
                                       pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    models = pin.StdVec_RigidConstraintModel()
    models.append(contact)
    datas = pin.StdVec_RigidConstraintData()
    datas.append(contact.createData())
    data3d = ref.model.createData()
    pin.initConstraintDynamics(ref.model, data3d, models, datas)
    prox = pin.ProximalSettings(1e-14, 1e-16, 1)  # mu damps every row (error O(mu)); the void z row needs it

    worst = {"qd+": 0.0, "I_C2": 0.0, "I_C1": 0.0, "qd+ 3d": 0.0, "I_C2 3d": 0.0,
             "qd+ fast": 0.0, "I_C2 fast": 0.0, "I_C1 fast": 0.0, "C2 at rest": 0.0}
    jumps, push_effect, impulses = [], [], []
    for th, thd in _touchdown_states(ref, seed=21):
        q, qd = np.concatenate([[0.0, 0.0], th]), np.concatenate([[0.0, 0.0], thd])
        r, v = T @ q, T @ qd
        ref.placements(r)
        calf = ref.joint_xy("stance_knee") - ref.frame_xy(ref.stance_foot)
        i_c1 = push * calf / np.linalg.norm(calf)  # along the stance calf, foot to knee
        J1 = ref.jacobian_xy(r, ref.stance_foot)
        J2 = ref.jacobian_xy(r, ref.swing_foot)
        Mr = ref.mass_matrix(r)
        v_pushed = v + np.linalg.solve(Mr, J1.T @ i_c1)
        v_plus = pin.impulseDynamics(ref.model, ref.data, r, v_pushed, J2, 0.0, 0.0).copy()
        i_c2 = ref.data.impulse_c.copy()
        v_plus3 = pin.impulseDynamics(ref.model, data3d, r, v_pushed, models, datas, 0.0, prox).copy()
        i_c2_3 = data3d.impulse_c.copy()
        qd_plus = T_INV @ v_plus

        imp = foot_strike(bp, th, thd, push)
        f_qd, f_i2, f_i1 = np.empty(7), np.empty(2), np.empty(2)
        _foot_strike(tab, th, thd, push, f_qd, f_i2, f_i1)

        worst["qd+"] = max(worst["qd+"], np.abs(imp.qd_plus - qd_plus).max())
        worst["I_C2"] = max(worst["I_C2"], np.abs(imp.contact_impulse - i_c2).max())
        worst["I_C1"] = max(worst["I_C1"], np.abs(imp.push_off_impulse - i_c1).max())
        worst["qd+ 3d"] = max(worst["qd+ 3d"], np.abs(imp.qd_plus - T_INV @ v_plus3).max())
        worst["I_C2 3d"] = max(worst["I_C2 3d"], np.abs(imp.contact_impulse - i_c2_3[:2]).max(),
                               abs(i_c2_3[2]))
        worst["qd+ fast"] = max(worst["qd+ fast"], np.abs(f_qd - qd_plus).max())
        worst["I_C2 fast"] = max(worst["I_C2 fast"], np.abs(f_i2 - i_c2).max())
        worst["I_C1 fast"] = max(worst["I_C1 fast"], np.abs(f_i1 - i_c1).max())
        worst["C2 at rest"] = max(worst["C2 at rest"], np.abs(J2 @ v_plus).max(),
                                  np.abs(J2 @ T @ imp.qd_plus).max())
        jumps.append(np.abs(qd_plus - qd).max())
        impulses.append(np.abs(i_c2).max())
        if push > 0.0:
            no_push = T_INV @ pin.impulseDynamics(ref.model, ref.data, r, v, J2, 0.0, 0.0)
            push_effect.append(np.abs(qd_plus - no_push).max())
    # the impact and the push-off change the state by O(1): errors below are against real work
    assert min(jumps) > 0.1 and min(impulses) > 1.0, (jumps, impulses)
    if push > 0.0:
        assert min(push_effect) > 0.05 * push_frac / 0.18, push_effect
    assert max(worst.values()) < 1e-10, worst


def _pushed_states(seed: int) -> list[np.ndarray]:
    """Stance postures with the hip above the foot and the torso upright-ish, as in a step."""
    rng = np.random.default_rng(seed)
    return [np.array([rng.uniform(-0.3, 0.3), rng.uniform(-0.5, 0.5), rng.uniform(-0.6, 0.6),
                      rng.uniform(-0.6, 0.1), rng.uniform(-1.2, 0.0)]) for _ in range(N_STATES)]


@pytest.mark.parametrize("p", PARAMS, ids=IDS)
def test_push_on_the_torso_matches_pinocchio(p: BipedParams) -> None:
    """``push_response`` (and the compiled ``_push_impulse``' rate jump) = pinocchio: the rates'
    jump and the pinned foot's ground impulse under computed torque (``impulseDynamics``), and
    under ideal tracking the ground impulse from pinocchio's COM Jacobian and the angular momentum
    about the foot changed by the push's moment alone."""
    bp = Biped.from_params(p)
    ref = Pin(p)
    tab = fast.model_table(bp)
    height, impulse = 0.4 * p.l0, 12.0
    hip = ref.model.getJointId("hip")
    push_pt = ref.model.addFrame(pin.Frame("push", hip, 0, pin.SE3(np.eye(3), np.array([0.0, height, 0.0])),
                                           pin.FrameType.OP_FRAME))
    ref.data = ref.model.createData()
    worst = {"jump": 0.0, "ground": 0.0, "kernel": 0.0, "ideal ground": 0.0, "ideal moment": 0.0}
    pulls, pushes_down = 0, 0
    for th in _pushed_states(seed=5):
        q = np.concatenate([[0.0, 0.0], th])
        r = T @ q
        ref.placements(r)
        Jp = ref.jacobian_xy(r, push_pt)
        Jc = ref.jacobian_xy(r, ref.stance_foot)
        Mr = ref.mass_matrix(r)
        v_pushed = np.linalg.solve(Mr, Jp[0] * impulse)
        v_plus = pin.impulseDynamics(ref.model, ref.data, r, v_pushed, Jc, 0.0, 0.0).copy()
        ground = ref.data.impulse_c.copy()
        ct = push_response(bp, th, impulse, height)
        jump = T_INV @ v_plus - np.concatenate([[0.0, 0.0], ct.thd_jump])
        worst["jump"] = max(worst["jump"], np.abs(jump).max())
        worst["ground"] = max(worst["ground"], np.abs(ct.ground_impulse - ground).max())
        Mth, Q = np.empty((5, 5)), np.empty(5)
        _push_impulse(tab, th, np.zeros(5), impulse, height, Mth, Q)
        worst["kernel"] = max(worst["kernel"], np.abs(np.linalg.solve(Mth, Q) - ct.thd_jump).max())
        pulls += ground[1] < -0.5
        pushes_down += ground[1] > 0.5

        ideal = push_response(bp, th, impulse, height, ideal=True)
        dv = T @ np.concatenate([[0.0, 0.0], ideal.thd_jump])
        Jcom = pin.jacobianCenterOfMass(ref.model, ref.data, r)[:2]
        momentum = ref.mass * Jcom @ dv
        worst["ideal ground"] = max(worst["ideal ground"],
                                    np.abs(ideal.ground_impulse - (momentum - [impulse, 0.0])).max())
        pin.computeCentroidalMomentum(ref.model, ref.data, r, dv)
        com = ref.data.com[0][:2]
        h_foot = ref.data.hg.angular[2] + com[0] * momentum[1] - com[1] * momentum[0]
        y_push = ref.frame_xy(push_pt)[1]
        worst["ideal moment"] = max(worst["ideal moment"], abs(h_foot - (-y_push * impulse)))
    # both signs of the ground's vertical impulse occur: a push can press the foot or pull it
    assert pulls and pushes_down, (pulls, pushes_down)
    assert max(worst.values()) < 1e-10, worst
