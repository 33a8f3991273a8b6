"""The biped's topology as data (paper section 2, Figure 1): one declaration that the kinematics,
the dynamics, the impact, the computed-torque law and both simulators read.

A :class:`Chain` says which absolute segment angle each coordinate combination is, which body
turns with which angle, how the legs swap at foot-strike, which coordinates the computed-torque
law controls and which joints carry an actuator, and where mid-stance is. The parameters (masses,
lengths, COMs) are not here: they are ``BipedParams``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Chain:
    """A planar serial chain with a point foot, in the relative coordinates ``th``."""

    #: absolute angles ``a = angle_matrix @ th`` (rows: segments, columns: coordinates)
    angle_matrix: tuple[tuple[int, ...], ...]
    #: which row of ``angle_matrix`` each body turns with, in ``body_names`` order
    body_angle: tuple[int, ...]
    body_names: tuple[str, ...]
    point_names: tuple[str, ...]
    #: the relabelling of the coordinates at foot-strike (stance and swing leg exchange)
    leg_swap: tuple[int, ...]
    #: the coordinates the computed-torque law drives along references (eqs. 4-7) ...
    controlled: tuple[int, ...]
    #: ... and the one it leaves to the dynamics (eq. 8)
    uncontrolled: int
    #: the coordinates with an actuator (the rows of B_theta = [0; I])
    actuated: tuple[int, ...]
    #: mid-stance is ``sum(th[mid_stance])`` = 0 (the Poincare section)
    mid_stance: tuple[int, ...]

    @property
    def A(self) -> np.ndarray:
        return np.array(self.angle_matrix, dtype=float)

    @property
    def n(self) -> int:
        return len(self.angle_matrix)


#: the paper's 5-link biped: th = [th0 torso (absolute), th1 / th2 stance / swing thigh relative to
#: the torso, th3 / th4 stance / swing calf relative to its thigh]
FIVE_LINK = Chain(
    angle_matrix=(
        (1, 0, 0, 0, 0),  # a0  torso
        (1, 1, 0, 0, 0),  # a1  stance thigh
        (1, 0, 1, 0, 0),  # a2  swing thigh
        (1, 1, 0, 1, 0),  # a13 stance calf
        (1, 0, 1, 0, 1),  # a24 swing calf
    ),
    body_angle=(0, 1, 3, 2, 4),
    body_names=("torso", "stance_thigh", "stance_calf", "swing_thigh", "swing_calf"),
    point_names=("stance_foot", "stance_knee", "hip", "torso_top", "swing_knee", "swing_foot"),
    leg_swap=(0, 2, 1, 4, 3),
    controlled=(0, 2, 3, 4),
    uncontrolled=1,
    actuated=(1, 2, 3, 4),
    mid_stance=(0, 1),
)

__all__ = ["Chain", "FIVE_LINK"]
