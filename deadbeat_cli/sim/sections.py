"""What a plant shows a controller at a section within the step, and what it may answer.

The paper's once-per-step control "is oblivious of the timing of the disturbances ... We may
circumvent this issue by having multiple step-to-step maps along the trajectory." A section is a
time after mid-stance (phase A) at which the plant stops, shows the policy the state
(:class:`SectionState`) and takes a new plan (foot placement, push-off) or None (keep it); a new
foot placement re-plans the rest of phase A's reference from the actual state (compiled backend,
``sim/fast/sections.py``), a new push-off acts at foot-strike (eq. 3).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass(frozen=True)
class SectionState:
    """The state at a section: ``index`` into the step's sections, ``time`` after mid-stance (s),
    the angles ``th`` and rates ``thd`` (5 each; under computed torque the measured ones), the
    plan in force (``foot_placement``, ``push_off``), whether an earlier section of this step
    re-planned (``replanned``) and the step's mid-stance state (``start_th``, ``start_thd``)."""

    index: int
    time: float
    th: np.ndarray
    thd: np.ndarray
    foot_placement: float
    push_off: float
    replanned: bool
    start_th: np.ndarray
    start_thd: np.ndarray
    #: "A": ``time`` after mid-stance, the swing and push-off may change; "B": ``time`` after the
    #: foot-strike (``th``, ``thd`` in the new stance leg's labels), the rest of phase B may change
    phase: str = "A"


class SectionPolicy(Protocol):
    """``policy(state) -> (foot placement, push-off) | None``; ``sections`` are its times (s after
    mid-stance) and ``min_remaining`` the shortest re-planned reference (s)."""

    sections: tuple[float, ...]
    min_remaining: float

    def __call__(self, state: SectionState) -> tuple[float, float] | None: ...


__all__ = ["SectionState", "SectionPolicy"]
