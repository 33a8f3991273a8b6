"""The section policy: the deadbeat decision (eqs. 12-15) taken again within the step, on the
section's own map (``learn.sections``), when a disturbance has moved the state off the plan.

The paper's once-per-step control "is oblivious of the timing of the disturbances"; at each section
(``controller.sections``) this policy reads the state and

- keeps the plan (returns None) when ``th1dot`` is within ``controller.section_tolerance`` of its
  undisturbed value for this step's mid-stance speed and plan (so an undisturbed walk is exactly the
  once-per-step one), or when the section's map says the plan is valid and still reaches the
  reference within ``controller.tolerance``;
- otherwise re-plans: over a grid of foot placements it solves the affine part for the push-off
  that reaches the reference, corrects it by one Newton step on the full map, and among the
  candidates whose valid-region probability passes the first margin of
  ``controller.valid_probability`` that can (the next where none can) picks the one that reaches the
  reference, closest to the plan's foot placement; none valid: keep the plan.

One re-plan per step: the section maps are sampled from the mid-stance plan's reference.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..control.footholds import ask
from ..learn.sections import SectionMap, UndisturbedSection
from ..model.chain import FIVE_LINK
from ..parallel import map_ordered
from ..sim.sections import SectionState
from .section_kernel import REPLAN, replan


@dataclass
class SectionDecision:
    """A record of one decision: section time, whether it re-planned, the chosen controls, the
    predicted next speed and the time it took (us)."""

    time: float
    replanned: bool
    foot_placement: float
    push_off: float
    predicted: float
    microseconds: float


class _Candidates:
    """A section map's arrays in the order of the compiled kernel (``section_kernel.replan``)."""

    def __init__(self, m: SectionMap):
        g, c = m.gp, m.classifier
        if g is None:
            gp = (np.zeros(5), np.zeros(5), np.zeros((0, 5)), np.zeros(0), 0.0, 0.0, False)
        else:
            gp = (np.ascontiguousarray(g.low, dtype=float), np.ascontiguousarray(g.scale, dtype=float),
                  np.ascontiguousarray(g.X, dtype=float), np.ascontiguousarray(g.alpha, dtype=float),
                  float(g.y_std), float(g.y_mean), True)
        self.params = (np.ascontiguousarray(m.coef, dtype=float), *gp,
                       np.ascontiguousarray(c.box.low, dtype=float),
                       np.ascontiguousarray(c.box.high - c.box.low, dtype=float),
                       np.ascontiguousarray(c.sv_, dtype=float), np.ascontiguousarray(c.dual_, dtype=float),
                       float(c.b_), float(c.gamma_), float(c.platt_[0]), float(c.platt_[1]))


@dataclass
class SectionPolicy:
    """``policy(state, reference) -> (foot placement, push-off) | None`` (module docstring)."""

    maps: dict[float, SectionMap]
    undisturbed: dict[float, UndisturbedSection]
    foot_placement_range: tuple[float, float]
    push_off_range: tuple[float, float]
    tolerance: float = 0.02  # rad/s on th1dot: keep the plan within it
    speed_tolerance: float = 0.001
    valid_probability: Sequence[float] = (0.9, 0.5)
    candidates: int = 17
    min_remaining: float = 0.05
    log: list[SectionDecision] = field(default_factory=list)
    keep_log: bool = False
    #: evaluate the candidates nearest the plan first and stop at the first that passes (the same
    #: choice as over the whole grid, in a fraction of the time)
    lazy: bool = True
    #: the plant the maps were sampled on (the controller's model), for the undisturbed state at a
    #: section of a step that starts off the 1-D map's section (``_undisturbed_rate``)
    model: Any = None
    #: rad/s: a step that starts with a controlled joint moving faster than this (computed torque
    #: after a push leaves tracking errors) keeps its plan: the maps, sampled from the 1-D map's
    #: mid-stance states (the controlled joints at rest), do not describe it
    start_tolerance: float = 0.01

    def __post_init__(self) -> None:
        self.sections = tuple(sorted(self.maps))
        self._grid = np.linspace(*self.foot_placement_range, self.candidates)
        self._fast = {t: _Candidates(m) for t, m in self.maps.items()}
        self._margins = np.asarray(self.valid_probability, dtype=float)
        self._out = np.empty(4)

    def __call__(self, s: SectionState, reference: float) -> tuple[float, float] | None:
        t0 = time.perf_counter()
        out = self._decide(s, reference)
        if self.keep_log:
            self.log.append(SectionDecision(s.time, out is not None, *(out or (s.foot_placement, s.push_off)),
                                            self._last, (time.perf_counter() - t0) * 1e6))
        return out

    def _decide(self, s: SectionState, ref: float) -> tuple[float, float] | None:
        self._last = float("nan")
        m = self.maps.get(s.time)
        if m is None or s.replanned:
            return None
        if np.max(np.abs(np.asarray(s.start_thd)[list(FIVE_LINK.controlled)])) > self.start_tolerance:
            return None
        rate0 = self._undisturbed_rate(s)
        if rate0 is not None and abs(float(s.thd[1]) - rate0) <= self.tolerance:
            return None
        z = np.array([s.foot_placement, s.th[1], s.thd[1]], dtype=float)
        out = self._out
        lo, hi = self.push_off_range
        replan(*self._fast[s.time].params, z, float(s.foot_placement), float(s.push_off), self._grid,
               float(ref), float(lo), float(hi), float(self.speed_tolerance), self._margins, self.lazy, out)
        self._last = float(out[3])
        return (float(out[1]), float(out[2])) if out[0] == REPLAN else None

    def _undisturbed_rate(self, s: SectionState) -> float | None:
        """``th1dot`` at the section of the undisturbed step: from the 1-D map's mid-stance state
        (``UndisturbedSection``) when the step starts there (the controlled joints at rest, as ideal
        tracking leaves them), else integrated by the model plant from the actual start (computed
        torque after a pushed step starts with tracking errors the 1-D fit does not see); None when
        the model's undisturbed phase A ends first."""
        if self.model is None or not np.any(np.asarray(s.start_thd)[list(FIVE_LINK.controlled)]):
            return self.undisturbed[s.time](float(s.start_thd[1]), s.foot_placement)[1]
        sec = self.model.undisturbed_section(s.start_th, s.start_thd, s.foot_placement, s.time)
        return None if sec is None else float(sec[6])

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        for derived in ("_fast", "_grid", "_margins", "_out", "sections", "_last"):
            state.pop(derived, None)
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self.__dict__.setdefault("lazy", True)
        self.__dict__.setdefault("model", None)
        self.__dict__.setdefault("start_tolerance", 0.01)
        self.__post_init__()


class WithSections:
    """A once-per-step controller plus a :class:`SectionPolicy` (None: none) and a recovery policy
    after the foot-strike (``scenarios.rescue.RescuePolicy``, None: none): the closed loop
    (``scenarios.loop``) passes ``section_policy`` and ``rescue_policy`` to the plant's step."""

    def __init__(self, inner, policy: SectionPolicy | None, rescue=None):
        self.inner = inner
        self.section_policy = policy
        self.rescue_policy = rescue
        for name in ("observe", "reset", "sees_state"):  # learning, filtering, state pass through
            if hasattr(inner, name):
                setattr(self, name, getattr(inner, name))

    def __call__(self, speed: float, ref: float, fixed: float | None = None, height: float = 0.0):
        return ask(self.inner, speed, ref, fixed, height)


def fit_section_policy(plant, sections: Sequence[float], box_low: np.ndarray, box_high: np.ndarray, *,
                       samples: int = 2000, tolerance: float = 0.02, speed_tolerance: float = 0.001,
                       valid_probability: Sequence[float] = (0.9, 0.5), min_remaining: float = 0.05,
                       seed: int = 0, jobs: int = 1) -> SectionPolicy:
    """Sample and fit each section's map (``learn.sections``) on ``plant`` (compiled or MuJoCo) over the
    1-D map's box (``box_low``, ``box_high``: speed, foot placement, push-off); the sections on
    ``jobs`` worker processes (each seeded by its own index: the same maps on any number)."""
    lo, hi = np.asarray(box_low, float), np.asarray(box_high, float)
    work = functools.partial(_fit_one_section, plant, lo, hi, samples, min_remaining, seed)
    fitted = map_ordered(work, [float(t) for t in sections], jobs)
    maps = {float(t): m for t, (m, _) in zip(sections, fitted, strict=True)}
    und = {float(t): u for t, (_, u) in zip(sections, fitted, strict=True)}
    return SectionPolicy(maps, und, (float(lo[1]), float(hi[1])), (float(lo[2]), float(hi[2])),
                         model=plant, tolerance=tolerance, speed_tolerance=speed_tolerance,
                         valid_probability=tuple(valid_probability), min_remaining=min_remaining)


def _fit_one_section(plant, lo: np.ndarray, hi: np.ndarray, samples: int, min_remaining: float,
                     seed: int, k: int, t: float):
    """Section ``k`` at ``t``: its map and its undisturbed states (a task of ``map_ordered``)."""
    from ..learn.sections import fit_section_map, fit_undisturbed, sample_section

    X, fail, nxt = sample_section(plant, t, samples, lo, hi, min_remaining=min_remaining, seed=seed + k)
    return (fit_section_map(t, X, fail, nxt, seed=seed),
            fit_undisturbed(plant, t, (lo[0], hi[0]), (lo[1], hi[1]), seed=seed))


__all__ = ["SectionPolicy", "SectionDecision", "WithSections", "fit_section_policy"]
