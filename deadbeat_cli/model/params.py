"""Biped parameters (paper section 2) as a small frozen dataclass of plain floats."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..config import ModelConfig


@dataclass(frozen=True)
class BipedParams:
    """Masses m, COM offsets c (from the proximal joint), inertias J about the COM, lengths l.

    Index 0 is the torso, 1 the thighs, 2 the calves (paper Figure 1b).
    """

    m0: float = 50.0
    c0: float = 0.5
    J0: float = 10.0
    l0: float = 1.0
    m1: float = 7.0
    c1: float = 0.25
    J1: float = 5.0
    l1: float = 0.5
    m2: float = 5.0
    c2: float = 0.25
    J2: float = 2.0
    l2: float = 0.5
    g: float = 9.81

    @classmethod
    def from_config(cls, cfg: ModelConfig) -> BipedParams:
        t, h, k = cfg.torso, cfg.thigh, cfg.calf
        return cls(t.mass, t.com, t.inertia, t.length, h.mass, h.com, h.inertia, h.length,
                   k.mass, k.com, k.inertia, k.length, cfg.g)

    @property
    def total_mass(self) -> float:
        """M = m0 + 2 m1 + 2 m2."""
        return self.m0 + 2 * self.m1 + 2 * self.m2

    @property
    def leg_length(self) -> float:
        """L = l1 + l2."""
        return self.l1 + self.l2

    @property
    def impulse_scale(self) -> float:
        """M sqrt(g L) in N s: push-off is given as a fraction of this (paper 4.1)."""
        return self.total_mass * math.sqrt(self.g * self.leg_length)
