"""Equations of motion: floating 7-DOF (eq. 1) and pinned 5-DOF stance form (eq. 2).

Derived by the principle of virtual work over the five bodies (equivalent to Euler-Lagrange for
this holonomic chain): with ``Jv_b`` the COM Jacobian and ``Jw_b`` the angular-rate row of body b,

    M(q)      = sum_b m_b Jv_b^T Jv_b + J_b Jw_b^T Jw_b
    h(q, qd)  = C(q, qd) qd + G(q) = sum_b m_b Jv_b^T (Jdot_b qd + g e_y)

(``Jw_b`` is constant, so it contributes no velocity-product term). Nothing depends on ``(x, y)``.
"""

from __future__ import annotations

import numpy as np

from .chain import FIVE_LINK
from .kinematics import ANGLE_MATRIX, BODY_ANGLE, Biped, coeff_jacobian, coeff_jdot_qd, com_positions

_ROT_ROWS = ANGLE_MATRIX[list(BODY_ANGLE)]  # (5 bodies, 5): d(angle of body)/d(th)


def _theta_blocks(bp: Biped, th: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(M_theta (5,5), M_xy_theta (2,5)) and the COM Jacobians."""
    Jth = coeff_jacobian(bp.com_coeffs, th)  # (5, 2, 5)
    m = bp.masses
    Mth = np.einsum("b,bdi,bdj->ij", m, Jth, Jth) + (_ROT_ROWS.T * bp.inertias) @ _ROT_ROWS
    Mxy = np.einsum("b,bdj->dj", m, Jth)
    return Mth, Mxy, Jth


def mass_matrix(bp: Biped, q: np.ndarray) -> np.ndarray:
    """Floating-base mass matrix M(q), (7, 7), of eq. 1."""
    th = np.asarray(q, dtype=float)[2:]
    Mth, Mxy, _ = _theta_blocks(bp, th)
    M = np.empty((7, 7))
    M[:2, :2] = np.eye(2) * bp.masses.sum()
    M[:2, 2:] = Mxy
    M[2:, :2] = Mxy.T
    M[2:, 2:] = Mth
    return M


def bias_forces(bp: Biped, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """``C(q, qd) qd + G(q)``, (7,), of eq. 1 (base velocity does not enter: it is a translation)."""
    th = np.asarray(q, dtype=float)[2:]
    thd = np.asarray(qd, dtype=float)[2:]
    Jth = coeff_jacobian(bp.com_coeffs, th)
    acc = coeff_jdot_qd(bp.com_coeffs, th, thd)  # (5, 2)
    acc[:, 1] += bp.params.g
    w = bp.masses[:, None] * acc  # (5, 2)
    h = np.empty(7)
    h[:2] = w.sum(axis=0)
    h[2:] = np.einsum("bd,bdj->j", w, Jth)
    return h


def stance_dynamics(bp: Biped, th: np.ndarray, thd: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                         np.ndarray, np.ndarray]:
    """Pinned stance form (eq. 2) and what the ground force needs.

    Returns ``(M_theta, h_theta, M_xy_theta, h_xy)``: ``M_theta thdd + h_theta = B_theta u`` and the
    stance-foot ground reaction ``P_C1 = M_xy_theta thdd + h_xy`` (first two rows of eq. 1 with the
    foot at rest).
    """
    th = np.asarray(th, dtype=float)
    thd = np.asarray(thd, dtype=float)
    Mth, Mxy, Jth = _theta_blocks(bp, th)
    acc = coeff_jdot_qd(bp.com_coeffs, th, thd)
    acc[:, 1] += bp.params.g
    w = bp.masses[:, None] * acc
    return Mth, np.einsum("bd,bdj->j", w, Jth), Mxy, w.sum(axis=0)


#: torque selection of eq. 2: torques act on th1..th4, the torso row is unactuated
B_THETA = np.eye(5)[:, list(FIVE_LINK.actuated)]


def potential_energy(bp: Biped, q: np.ndarray) -> float:
    """Gravitational potential sum m_b g y_b."""
    return float(bp.params.g * bp.masses @ com_positions(bp, q)[:, 1])


def kinetic_energy(bp: Biped, q: np.ndarray, qd: np.ndarray) -> float:
    """0.5 qd^T M(q) qd."""
    qd = np.asarray(qd, dtype=float)
    return float(0.5 * qd @ mass_matrix(bp, q) @ qd)


def total_energy(bp: Biped, q: np.ndarray, qd: np.ndarray) -> float:
    """Kinetic plus potential energy (J)."""
    return kinetic_energy(bp, q, qd) + potential_energy(bp, q)
