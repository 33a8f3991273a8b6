"""Mass matrix, bias forces and swing-foot kinematics against an independent pinocchio model.

The pinocchio chain is built up the stance leg from the foot, with its own coordinates
``r = T q``:

    r = [x, y, a13, a1 - a13, a0 - a1, th2, th4]
      = [x, y, th0 + th1 + th3, -th3, -th1, th2, th4]

Every body frame is rotated by its absolute angle (from the downward vertical, CCW positive), so
a point at ``(0, -d)`` in a body frame sits at ``d u(a)`` from the frame origin, ``u(a) = (sin a,
-cos a)``. The stance calf and thigh are traversed upwards (their distal joint lies at ``(0, +l)``).
Since ``r`` is linear in ``q``, ``M_q = T^T M_r T`` and ``h_q(q, qd) = T^T h_r(T q, T qd)``.
"""

from __future__ import annotations

import numpy as np
import pytest

from deadbeat_cli.model.dynamics import bias_forces, mass_matrix
from deadbeat_cli.model.kinematics import Biped, point, point_jacobian
from deadbeat_cli.model.params import BipedParams

pin = pytest.importorskip("pinocchio")

# r = T q
T = np.array(
    [
        [1, 0, 0, 0, 0, 0, 0],  # x
        [0, 1, 0, 0, 0, 0, 0],  # y
        [0, 0, 1, 1, 0, 1, 0],  # a13: stance calf, absolute
        [0, 0, 0, 0, 0, -1, 0],  # knee: stance thigh relative to stance calf = -th3
        [0, 0, 0, -1, 0, 0, 0],  # hip: torso relative to stance thigh = -th1
        [0, 0, 0, 0, 1, 0, 0],  # swing thigh relative to torso = th2
        [0, 0, 0, 0, 0, 0, 1],  # swing calf relative to swing thigh = th4
    ],
    dtype=float,
)


def _inertia(mass: float, com_y: float, J: float) -> pin.Inertia:
    # rotational inertia J about z at the COM; the x/y entries do not enter planar motion
    return pin.Inertia(mass, np.array([0.0, com_y, 0.0]), np.diag([J, J, J]))


def _at(y: float) -> pin.SE3:
    return pin.SE3(np.eye(3), np.array([0.0, y, 0.0]))


def build_pinocchio(p: BipedParams) -> tuple[pin.Model, int]:
    """The 5-link biped in pinocchio; returns (model, id of the swing-foot frame)."""
    model = pin.Model()
    model.gravity = pin.Motion(np.array([0.0, -p.g, 0.0]), np.zeros(3))
    eye = pin.SE3.Identity()
    zero = pin.Inertia(0.0, np.zeros(3), np.zeros((3, 3)))

    jx = model.addJoint(0, pin.JointModelPX(), eye, "base_x")
    model.appendBodyToJoint(jx, zero, eye)
    jy = model.addJoint(jx, pin.JointModelPY(), eye, "base_y")
    model.appendBodyToJoint(jy, zero, eye)
    # stance calf: frame at the foot, the knee is l2 *up* the calf
    jc = model.addJoint(jy, pin.JointModelRZ(), eye, "stance_ankle")
    model.appendBodyToJoint(jc, _inertia(p.m2, p.l2 - p.c2, p.J2), eye)
    # stance thigh: frame at the knee, the hip is l1 up the thigh
    jt = model.addJoint(jc, pin.JointModelRZ(), _at(p.l2), "stance_knee")
    model.appendBodyToJoint(jt, _inertia(p.m1, p.l1 - p.c1, p.J1), eye)
    # torso: frame at the hip, pointing up
    jh = model.addJoint(jt, pin.JointModelRZ(), _at(p.l1), "hip")
    model.appendBodyToJoint(jh, _inertia(p.m0, p.c0, p.J0), eye)
    # swing thigh hangs down from the hip, relative to the torso
    js = model.addJoint(jh, pin.JointModelRZ(), eye, "swing_hip")
    model.appendBodyToJoint(js, _inertia(p.m1, -p.c1, p.J1), eye)
    # swing calf from the swing knee
    jk = model.addJoint(js, pin.JointModelRZ(), _at(-p.l1), "swing_knee")
    model.appendBodyToJoint(jk, _inertia(p.m2, -p.c2, p.J2), eye)
    fid = model.addFrame(pin.Frame("swing_foot", jk, 0, _at(-p.l2), pin.FrameType.OP_FRAME))
    return model, fid


def _states(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = np.concatenate([rng.uniform(-2, 2, (n, 2)), rng.uniform(-np.pi, np.pi, (n, 5))], axis=1)
    qd = rng.uniform(-3, 3, (n, 7))
    return q, qd


PARAMS = [BipedParams(), BipedParams(m0=31.0, c0=0.37, J0=4.1, l0=0.9, m1=6.3, c1=0.21, J1=0.7, l1=0.46,
                                     m2=3.9, c2=0.17, J2=0.3, l2=0.52, g=9.7)]


@pytest.mark.parametrize("p", PARAMS, ids=["paper", "other"])
def test_mass_matrix_and_bias_match_pinocchio(p: BipedParams) -> None:
    bp = Biped.from_params(p)
    model, _ = build_pinocchio(p)
    data = model.createData()
    qs, qds = _states(20, seed=1)
    worst_M = worst_h = 0.0
    for q, qd in zip(qs, qds, strict=True):
        r, rd = T @ q, T @ qd
        Mp = pin.crba(model, data, r).copy()
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        hp = pin.nonLinearEffects(model, data, r, rd).copy()
        hp_rnea = pin.rnea(model, data, r, rd, np.zeros(7)).copy()
        np.testing.assert_allclose(hp, hp_rnea, atol=1e-10)
        M = mass_matrix(bp, q)
        h = bias_forces(bp, q, qd)
        np.testing.assert_allclose(M, M.T, atol=0.0)
        worst_M = max(worst_M, np.abs(M - T.T @ Mp @ T).max())
        worst_h = max(worst_h, np.abs(h - T.T @ hp).max())
    assert worst_M < 1e-9, worst_M
    assert worst_h < 1e-9, worst_h


@pytest.mark.parametrize("p", PARAMS, ids=["paper", "other"])
def test_gravity_alone_matches_pinocchio(p: BipedParams) -> None:
    """At rest the bias is G(q): checks the potential part separately from the velocity terms."""
    bp = Biped.from_params(p)
    model, _ = build_pinocchio(p)
    data = model.createData()
    qs, _ = _states(5, seed=2)
    for q in qs:
        G = pin.computeGeneralizedGravity(model, data, T @ q)
        np.testing.assert_allclose(bias_forces(bp, q, np.zeros(7)), T.T @ G, atol=1e-9, rtol=0)
        # total weight on the base rows, whatever the posture
        np.testing.assert_allclose(bias_forces(bp, q, np.zeros(7))[:2], [0.0, p.total_mass * p.g],
                                   atol=1e-9)


@pytest.mark.parametrize("p", PARAMS, ids=["paper", "other"])
def test_swing_foot_position_and_jacobian_match_pinocchio(p: BipedParams) -> None:
    bp = Biped.from_params(p)
    model, fid = build_pinocchio(p)
    data = model.createData()
    qs, _ = _states(6, seed=3)
    for q in qs:
        r = T @ q
        pin.forwardKinematics(model, data, r)
        pin.updateFramePlacements(model, data)
        np.testing.assert_allclose(point(bp, q, "swing_foot"), data.oMf[fid].translation[:2],
                                   atol=1e-12)
        Jp = pin.computeFrameJacobian(model, data, r, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(point_jacobian(bp, q, "swing_foot"), Jp[:2] @ T, atol=1e-12)
        # the stance foot sits on the base joints
        np.testing.assert_allclose(point(bp, q, "stance_foot"), q[:2], atol=0)
        # hip: origin of the torso joint
        hip_id = model.getJointId("hip")
        np.testing.assert_allclose(point(bp, q, "hip"), data.oMi[hip_id].translation[:2], atol=1e-12)
