"""Kinematics of the 5-link planar biped (paper section 2, Figure 1a; conventions in model-notes).

Generalised coordinates ``q = [x, y, th0, th1, th2, th3, th4]``: ``(x, y)`` is the stance foot,
``th0`` the absolute torso angle, ``th1``/``th2`` stance/swing thigh relative to the torso and
``th3``/``th4`` stance/swing calf relative to their thigh. The absolute segment angles, measured from
the downward vertical, counter-clockwise positive, are ``a = A @ th`` with
``a = [a0, a1, a2, a13, a24] = [th0, th0+th1, th0+th2, th0+th1+th3, th0+th2+th4]``.

Every point of the chain is ``(x, y) + sum_k c_k u(a_k)`` with ``u(a) = (sin a, -cos a)`` (the unit
vector down a segment). A point is therefore a row of coefficients ``c``; this is the whole
"generic planar serial-chain formulation": positions, Jacobians and the velocity-product terms all
follow from ``c`` and ``A``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .chain import FIVE_LINK
from .params import BipedParams

#: absolute angles as rows over th = [th0..th4] (the chain's declaration, model/chain.py)
ANGLE_MATRIX = FIVE_LINK.A
BODY_NAMES = FIVE_LINK.body_names
#: which absolute angle each body turns with (index into a)
BODY_ANGLE = FIVE_LINK.body_angle
POINT_NAMES = FIVE_LINK.point_names


@dataclass(frozen=True)
class Biped:
    """Parameters plus the coefficient tables of the chain's points and body COMs."""

    params: BipedParams
    masses: np.ndarray = field(repr=False)
    inertias: np.ndarray = field(repr=False)
    com_coeffs: np.ndarray = field(repr=False)  # (5 bodies, 5 angles)
    point_coeffs: dict = field(repr=False)  # name -> (5,)

    @classmethod
    def from_params(cls, p: BipedParams) -> Biped:
        l0, l1, l2, c0, c1, c2 = p.l0, p.l1, p.l2, p.c0, p.c1, p.c2
        z = 0.0
        #            a0    a1         a2   a13        a24
        knee1 = [z, z, z, -l2, z]
        hip = [z, -l1, z, -l2, z]
        points = {
            "stance_foot": [z, z, z, z, z],
            "stance_knee": knee1,
            "hip": hip,
            "torso_top": [-l0, -l1, z, -l2, z],
            "swing_knee": [z, -l1, l1, -l2, z],
            "swing_foot": [z, -l1, l1, -l2, l2],
        }
        coms = [
            [-c0, -l1, z, -l2, z],  # torso: hip, then up the torso
            [z, -(l1 - c1), z, -l2, z],  # stance thigh: hip + c1 down the thigh
            [z, z, z, -(l2 - c2), z],  # stance calf: knee + c2 down the calf
            [z, -l1, c1, -l2, z],  # swing thigh
            [z, -l1, l1, -l2, c2],  # swing calf
        ]
        return cls(
            params=p,
            masses=np.array([p.m0, p.m1, p.m2, p.m1, p.m2]),
            inertias=np.array([p.J0, p.J1, p.J2, p.J1, p.J2]),
            com_coeffs=np.array(coms, dtype=float),
            point_coeffs={k: np.array(v, dtype=float) for k, v in points.items()},
        )


def segment_angles(th: np.ndarray) -> np.ndarray:
    """Absolute segment angles ``[a0, a1, a2, a13, a24]`` of ``th = [th0..th4]``."""
    return ANGLE_MATRIX @ np.asarray(th, dtype=float)


def _units(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    s, c = np.sin(a), np.cos(a)
    return np.stack([s, -c], axis=-1), np.stack([c, s], axis=-1)  # u(a), du/da


def point(bp: Biped, q: np.ndarray, name: str) -> np.ndarray:
    """Position (x, y) of a named point (see POINT_NAMES) at ``q`` (7,)."""
    q = np.asarray(q, dtype=float)
    u, _ = _units(segment_angles(q[2:]))
    return q[:2] + bp.point_coeffs[name] @ u


def points(bp: Biped, q: np.ndarray) -> dict[str, np.ndarray]:
    """All named points at ``q``."""
    q = np.asarray(q, dtype=float)
    u, _ = _units(segment_angles(q[2:]))
    return {k: q[:2] + c @ u for k, c in bp.point_coeffs.items()}


def com_positions(bp: Biped, q: np.ndarray) -> np.ndarray:
    """(5, 2) COM positions of torso, stance thigh, stance calf, swing thigh, swing calf."""
    q = np.asarray(q, dtype=float)
    u, _ = _units(segment_angles(q[2:]))
    return q[:2] + bp.com_coeffs @ u


def center_of_mass(bp: Biped, q: np.ndarray) -> np.ndarray:
    """Whole-body centre of mass (x, y)."""
    return bp.masses @ com_positions(bp, q) / bp.masses.sum()


def coeff_jacobian(coeffs: np.ndarray, th: np.ndarray) -> np.ndarray:
    """d(point)/d(th) for coefficient rows ``coeffs`` (n, 5) -> (n, 2, 5)."""
    _, du = _units(segment_angles(th))
    return np.einsum("nk,kd,kj->ndj", np.atleast_2d(coeffs), du, ANGLE_MATRIX)


def coeff_jdot_qd(coeffs: np.ndarray, th: np.ndarray, thd: np.ndarray) -> np.ndarray:
    """The velocity-product acceleration ``Jdot qd`` of coefficient rows (n, 5) -> (n, 2)."""
    u, _ = _units(segment_angles(th))
    ad = ANGLE_MATRIX @ np.asarray(thd, dtype=float)
    return -np.atleast_2d(coeffs) @ (u * (ad**2)[:, None])


def point_jacobian(bp: Biped, q: np.ndarray, name: str) -> np.ndarray:
    """Jacobian (2, 7) of a named point with respect to ``q``; e.g. J_C1, J_C2 of eq. 3."""
    q = np.asarray(q, dtype=float)
    J = np.zeros((2, 7))
    J[:, :2] = np.eye(2)
    J[:, 2:] = coeff_jacobian(bp.point_coeffs[name], q[2:])[0]
    return J


def swing_foot_height(bp: Biped, th: np.ndarray) -> float:
    """``y_C2 = l1 cos a1 - l1 cos a2 + l2 cos a13 - l2 cos a24`` (paper 2.3)."""
    p = bp.params
    a = segment_angles(th)
    return float(p.l1 * np.cos(a[1]) - p.l1 * np.cos(a[2]) + p.l2 * np.cos(a[3])
                 - p.l2 * np.cos(a[4]))


def step_length(bp: Biped, th: np.ndarray) -> float:
    """Horizontal distance from the stance foot to the swing foot (m)."""
    q = np.concatenate([[0.0, 0.0], th])
    return float(point(bp, q, "swing_foot")[0])
