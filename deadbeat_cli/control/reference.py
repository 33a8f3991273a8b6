"""Quintic references for the controlled coordinates th_c = [th0, th2, th3, th4] (paper 4.1)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import ControlConfig


@dataclass(frozen=True)
class QuinticReference:
    """Quintic from ``start`` to ``end`` over ``duration`` s, zero rate and acceleration at both ends."""

    start: np.ndarray
    end: np.ndarray
    duration: float

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, rate, acceleration) at time ``t`` since the phase began."""
        T = self.duration
        d = self.end - self.start
        if t >= T:
            return self.end.copy(), np.zeros_like(d), np.zeros_like(d)
        if t <= 0.0:
            return self.start.copy(), np.zeros_like(d), np.zeros_like(d)
        s = t / T
        p = s**3 * (10 - 15 * s + 6 * s**2)
        v = 30 * s**2 * (1 - s) ** 2 / T
        a = 60 * s * (1 - s) * (1 - 2 * s) / T**2
        return self.start + d * p, d * v, d * a


def phase_a_target(ctrl: ControlConfig, foot_placement: float) -> np.ndarray:
    """Mid-stance to foot-strike target: [torso, foot placement alpha, stance knee, swing knee]."""
    pa = ctrl.phase_a
    return np.array([pa.torso, foot_placement, pa.stance_knee, pa.swing_knee])


def phase_b_target(ctrl: ControlConfig) -> np.ndarray:
    """Foot-strike to mid-stance target: [torso, swing thigh, stance knee, swing knee]."""
    pb = ctrl.phase_b
    return np.array([pb.torso, pb.swing_thigh, pb.stance_knee, pb.swing_knee])
