"""The recovery policy after the foot-strike (``controller.rescue``): phase-B sections.

At each phase-B section the policy reads the state (``sim.sections.SectionState``, phase "B") and
takes the recovery (returns its legs, ``sim/fast/sections.py`` re-plans the rest of phase B from the
actual state) where the section's maps (``learn.rescue``) say the kept plan will not reach a
mid-stance the next step can walk on (P < 0.5) and the recovery is likelier to; otherwise it keeps
the plan (returns None). An undisturbed step is always kept: its states are inside the kept plan's
valid region. One recovery per step. The rule is ``sim.recovery.recovery_choice`` on the maps'
table (:meth:`RescuePolicy.table`), the same compiled function MuJoCo's timestep loop decides
with inside the step (``sim.mujoco.loop``).
"""

from __future__ import annotations

import functools
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..learn.rescue import RescueMap, fit_rescue_map, sample_rescue, section_state
from ..parallel import map_ordered
from ..sim.recovery import B_DECIDE, REC_KEEP, REC_REACHED, REC_RESCUE, REC_TAKEN, legs_rows, recovery_choice
from ..sim.sections import SectionState


@dataclass
class RescueDecision:
    """A record of one decision: section time, P(ok) kept and recovered, whether it recovered, us."""

    time: float
    keep: float
    rescue: float
    rescued: bool
    microseconds: float


@dataclass
class RescuePolicy:
    """``policy(state) -> legs | None`` (module docstring); ``legs``: ((posture (4), duration), ...)."""

    maps: dict[float, RescueMap]
    legs: tuple[tuple[tuple[float, float, float, float], float], ...]
    log: list[RescueDecision] = field(default_factory=list)
    keep_log: bool = False

    @property
    def sections(self) -> tuple[float, ...]:
        return tuple(sorted(self.maps))

    def table(self) -> np.ndarray:
        """The maps of :attr:`sections` as ``sim.recovery``'s table (sections, 2, MAP_WIDTH)."""
        t = self.__dict__.get("_table")
        if t is None:
            t = np.array([[self.maps[k].keep.row(), self.maps[k].rescue.row()] for k in self.sections])
            self.__dict__["_table"] = t
        return t

    def __call__(self, s: SectionState) -> Sequence[tuple[Sequence[float], float]] | None:
        t0 = time.perf_counter()
        if s.time not in self.maps:
            return None
        out = np.empty(3)
        recovery_choice(self.table(), self.sections.index(s.time), section_state(s.th, s.thd), out)
        take = bool(out[0])
        if self.keep_log:
            self.log.append(RescueDecision(s.time, float(out[1]), float(out[2]), take,
                                           (time.perf_counter() - t0) * 1e6))
        return self.legs if take else None

    def compiled(self, sections: tuple[float, ...]):
        """What a compiled loop decides with at ``sections`` (its own: ``sim.mujoco.plant``)."""
        if tuple(sections) != self.sections:
            raise ValueError(f"b_sections {sections!r} are not this policy's {self.sections!r}")
        return B_DECIDE, -1, self.table(), legs_rows(self.legs)

    def observed(self, times: np.ndarray, records: np.ndarray) -> None:
        """A compiled step's decisions at the sections it reached, into the log (``keep_log``)."""
        if self.keep_log:
            for t, r in zip(times, records, strict=True):
                if r[REC_REACHED] == 1.0:
                    self.log.append(RescueDecision(float(t), float(r[REC_KEEP]), float(r[REC_RESCUE]),
                                                   bool(r[REC_TAKEN]), float("nan")))

    def __getstate__(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k != "_table"}


def rescue_legs(rescue, phase_b_target: Sequence[float]) -> tuple:
    """The recovery's legs from the config's ``controller.rescue``: to its posture, then (``back``
    > 0) back to phase B's own target."""
    legs = [(tuple(float(v) for v in rescue.posture), float(rescue.duration))]
    if rescue.back > 0.0:
        legs.append((tuple(float(v) for v in phase_b_target), float(rescue.back)))
    return tuple(legs)


def fit_rescue_policy(plant, rescue, phase_b_target: Sequence[float], box_low: np.ndarray,
                      box_high: np.ndarray, *, seed: int = 0, jobs: int = 1,
                      robots: Sequence = ()) -> RescuePolicy:
    """Sample and fit the maps of each of ``rescue.sections`` on the compiled ``plant`` (or over
    ``robots``, mismatched plants: ``learn.rescue.sample_rescue``), on ``jobs`` worker processes
    (each section seeded by its own index: the same maps on any number)."""
    legs = rescue_legs(rescue, phase_b_target)
    times = sorted(float(t) for t in rescue.sections)
    work = functools.partial(_fit_one_rescue, plant, rescue.samples, np.asarray(box_low, float),
                             np.asarray(box_high, float), legs, seed, tuple(robots))
    return RescuePolicy(dict(zip(times, map_ordered(work, times, jobs), strict=True)), legs)


def _fit_one_rescue(plant, samples: int, box_low: np.ndarray, box_high: np.ndarray, legs: tuple,
                    seed: int, robots: tuple, k: int, t: float) -> RescueMap:
    """The maps of section ``k`` at ``t`` (a task of ``map_ordered``)."""
    X, keep, res = sample_rescue(plant, t, samples, box_low, box_high, legs, seed=seed + k, robots=robots)
    return fit_rescue_map(t, X, keep, res, seed=seed)


__all__ = ["RescuePolicy", "RescueDecision", "fit_rescue_policy", "rescue_legs"]
