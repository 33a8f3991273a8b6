"""Computed torque control (eqs. 4-8) and the reduced 1-DOF stance dynamics for th1."""

from __future__ import annotations

import math

import numpy as np

from ..model.chain import FIVE_LINK
from ..model.dynamics import B_THETA, stance_dynamics
from ..model.kinematics import Biped

#: indices of th_c = [th0, th2, th3, th4] in th (S_c) and of th_u = th1 (S_u)
CONTROLLED = np.array(FIVE_LINK.controlled)
UNCONTROLLED = FIVE_LINK.uncontrolled


def outer_loop(ref: tuple[np.ndarray, np.ndarray, np.ndarray], th: np.ndarray, thd: np.ndarray,
               kp: float, kd: float) -> np.ndarray:
    """Eq. 6: ``v = thdd_ref + Kd (thd_ref - thd_c) + Kp (th_ref - th_c)``."""
    r, rd, rdd = ref
    return rdd + kd * (rd - thd[CONTROLLED]) + kp * (r - th[CONTROLLED])


def _eq7(Mth: np.ndarray, h: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 7 from the pinned dynamics: (u, M_theta^-1)."""
    Minv = np.linalg.inv(Mth)
    A = Minv[CONTROLLED] @ B_THETA
    return np.linalg.solve(A, v + Minv[CONTROLLED] @ h), Minv


def control_torques(bp: Biped, th: np.ndarray, thd: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Eq. 7: ``u = (S_c M^-1 B)^-1 (v + S_c M^-1 h)``, torques on th1..th4 (N m)."""
    Mth, h, _, _ = stance_dynamics(bp, th, thd)
    return _eq7(Mth, h, v)[0]


def closed_loop_acceleration(bp: Biped, th: np.ndarray, thd: np.ndarray, v: np.ndarray,
                             torque_limit: float = math.inf) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 4 under the torques of eq. 7, each saturated at ``+-torque_limit`` (N m):
    ``thdd = M^-1 (B u - h)``; returns (thdd, u)."""
    Mth, h, _, _ = stance_dynamics(bp, th, thd)
    u, Minv = _eq7(Mth, h, v)
    if torque_limit < math.inf:
        u = np.clip(u, -torque_limit, torque_limit)
    return Minv @ (B_THETA @ u - h), u


def reduced_acceleration(Mth: np.ndarray, h: np.ndarray, v: np.ndarray) -> float:
    """Eq. 8 as one scalar equation: the unactuated torso row of eq. 2 solved for th1dd.

    ``M[0, 1] th1dd + sum_{j in c} M[0, j] v_j + h[0] = 0``.
    """
    row = Mth[0]
    return float(-(h[0] + row[CONTROLLED] @ v) / row[1])


def prescribed_torques(Mth: np.ndarray, h: np.ndarray, thdd: np.ndarray) -> np.ndarray:
    """Torques that realise ``thdd``: rows th1..th4 of eq. 2 (``B_theta = [0; I4]``)."""
    return (Mth @ thdd + h)[1:]
