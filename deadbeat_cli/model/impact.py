"""Foot-strike (eq. 3), the leg swap (paper 2.3) and the ideal-tracking reset (model-notes)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .chain import FIVE_LINK
from .dynamics import _theta_blocks, mass_matrix, stance_dynamics
from .kinematics import Biped, coeff_jacobian, point_jacobian, segment_angles

#: leg swap: th0, th1<->th2, th3<->th4
SWAP = np.array(FIVE_LINK.leg_swap)


@dataclass(frozen=True)
class ImpactResult:
    """State right after foot-strike, still in the pre-swap labelling."""

    qd_plus: np.ndarray  # (7,) floating-base rates after impact
    contact_impulse: np.ndarray  # (2,) impulse of the ground on the new stance foot C2 (N s)
    push_off_impulse: np.ndarray  # (2,) push-off impulse vector at the trailing foot C1 (N s)


def push_off_direction(th: np.ndarray) -> np.ndarray:
    """Unit vector along the stance calf, foot to knee: ``[-sin a13, cos a13]`` (eq. 3)."""
    a13 = segment_angles(th)[3]
    return np.array([-np.sin(a13), np.cos(a13)])


def foot_strike(bp: Biped, th: np.ndarray, thd: np.ndarray, push_off: float) -> ImpactResult:
    """Solve eq. 3: plastic impact at the swing foot C2 plus push-off ``push_off`` (N s) at C1.

    ``[[M, -J2^T], [J2, 0]] [qd+; I_C2] = [M qd- + J1^T I_C1; 0]``, the stance foot at the origin.
    """
    q = np.concatenate([[0.0, 0.0], th])
    qd_minus = np.concatenate([[0.0, 0.0], thd])
    M = mass_matrix(bp, q)
    J2 = point_jacobian(bp, q, "swing_foot")
    J1 = point_jacobian(bp, q, "stance_foot")
    I_c1 = push_off * push_off_direction(th)
    K = np.zeros((9, 9))
    K[:7, :7] = M
    K[:7, 7:] = -J2.T
    K[7:, :7] = J2
    rhs = np.concatenate([M @ qd_minus + J1.T @ I_c1, np.zeros(2)])
    sol = np.linalg.solve(K, rhs)
    return ImpactResult(qd_plus=sol[:7], contact_impulse=sol[7:], push_off_impulse=I_c1)


def swap_legs(th: np.ndarray, thd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Relabel legs after foot-strike: th1<->th2, th3<->th4, rates alike (paper 2.3)."""
    return np.asarray(th)[SWAP].copy(), np.asarray(thd)[SWAP].copy()


def ideal_tracking_reset(bp: Biped, th: np.ndarray, thd: np.ndarray,
                         controlled_rates: np.ndarray) -> np.ndarray:
    """Bring the actuated joints to ``controlled_rates`` ([th0d, th2d, th3d, th4d]) by internal impulses.

    Internal impulses conserve the angular momentum about the stance foot, which is the torso row
    of the pinned mass matrix times the rates; that row fixes the new ``th1d`` (model-notes).
    """
    Mth = stance_dynamics(bp, th, thd)[0]
    row = Mth[0]
    out = np.empty(5)
    out[[0, 2, 3, 4]] = controlled_rates
    out[1] = 0.0
    out[1] = (row @ thd - row @ out) / row[1]
    return out


def impulsive_work(Mth: np.ndarray, before: np.ndarray, after: np.ndarray) -> float:
    """Work (J) of impulsive joint torques that take the rates from ``before`` to ``after``:
    joint by joint, the impulse ``(M_theta (after - before))_i`` times the mean of the joint's rates
    (i = 1..4; the torso row has no actuator)."""
    impulse = Mth @ (after - before)
    return float(np.sum(impulse[1:] * 0.5 * (before[1:] + after[1:])))


@dataclass(frozen=True)
class PushResult:
    """A horizontal push on the torso with the stance foot pinned (eq. 2's impulsive form)."""

    thd_jump: np.ndarray  # (5,) jump of the rates
    ground_impulse: np.ndarray  # (2,) impulse of the ground on the stance foot C1 (N s); y < 0 pulls


def push_response(bp: Biped, th: np.ndarray, impulse: float, height: float, *,
                  ideal: bool = False) -> PushResult:
    """A horizontal impulse ``P`` on the torso at ``height`` above the hip, stance foot pinned.

    ``M_theta dthd = J_p^T P + B_theta dtau``: under computed torque the torques are finite
    (``dtau = 0``); under ideal tracking impulsive torques keep the controlled rates, so only
    ``th1dot`` jumps (the torso row, the angular momentum about the foot, takes the push's
    moment). The ground's impulse on the pinned foot is what the whole body's linear momentum
    needs beyond the push, ``Lambda = M_xy_theta dthd - (P, 0)`` (eq. 1's first two rows): a
    negative vertical component is a pull no ground gives, so there a robot's foot lifts.
    """
    th = np.asarray(th, dtype=float)
    Mth, Mxy, _ = _theta_blocks(bp, th)
    c = bp.point_coeffs
    push_point = c["hip"] + height / bp.params.l0 * (c["torso_top"] - c["hip"])
    Q = impulse * coeff_jacobian(push_point, th)[0, 0]
    if ideal:
        jump = np.zeros(5)
        jump[1] = Q[0] / Mth[0, 1]
    else:
        jump = np.linalg.solve(Mth, Q)
    return PushResult(jump, Mxy @ jump - np.array([impulse, 0.0]))
