"""Quintic references for the controlled coordinates th_c = [th0, th2, th3, th4] (paper 4.1)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import ControlConfig


@dataclass(frozen=True)
class QuinticReference:
    """Quintic from ``start`` to ``end`` over ``duration`` s: rate ``start_rate`` (default zero) and
    zero acceleration at the start, zero rate and acceleration at the end.

    ``x(t) = start + d P(s) + v0 T H(s)``, ``s = t / T``, with the rest-to-rest quintic ``P`` and
    ``H(s) = s - 6 s^3 + 8 s^4 - 3 s^5`` (``H(0) = 0``, ``H'(0) = 1``, zero ``H''(0)`` and zero
    ``H, H', H''`` at 1): the velocity-matched reference (``control.reference_start: matched``).
    """

    start: np.ndarray
    end: np.ndarray
    duration: float
    start_rate: np.ndarray | None = None

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, rate, acceleration) at time ``t`` since the phase began."""
        T = self.duration
        d = self.end - self.start
        v0 = np.zeros_like(d) if self.start_rate is None else np.asarray(self.start_rate, float)
        if t >= T:
            return self.end.copy(), np.zeros_like(d), np.zeros_like(d)
        if t <= 0.0:
            return self.start.copy(), v0.copy(), np.zeros_like(d)
        s = t / T
        p = s**3 * (10 - 15 * s + 6 * s**2)
        v = 30 * s**2 * (1 - s) ** 2 / T
        a = 60 * s * (1 - s) * (1 - 2 * s) / T**2
        h = s - 6 * s**3 + 8 * s**4 - 3 * s**5
        hd = 1 - 18 * s**2 + 32 * s**3 - 15 * s**4
        hdd = (-36 * s + 96 * s**2 - 60 * s**3) / T
        return self.start + d * p + v0 * T * h, d * v + v0 * hd, d * a + v0 * hdd


def phase_a_target(ctrl: ControlConfig, foot_placement: float) -> np.ndarray:
    """Mid-stance to foot-strike target: [torso, foot placement alpha, stance knee, swing knee]."""
    pa = ctrl.phase_a
    return np.array([pa.torso, foot_placement, pa.stance_knee, pa.swing_knee])


def phase_b_target(ctrl: ControlConfig) -> np.ndarray:
    """Foot-strike to mid-stance target: [torso, swing thigh, stance knee, swing knee]."""
    pb = ctrl.phase_b
    return np.array([pb.torso, pb.swing_thigh, pb.stance_knee, pb.swing_knee])
