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

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..control.footholds import ask
from ..learn.sections import SectionMap, UndisturbedSection
from ..sim.sections import SectionState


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
    """A section map evaluated at one state ``z`` over many (a, p): the map's affine part, GP mean
    and classifier with the state's share of every distance computed once per decision."""

    def __init__(self, m: SectionMap):
        self.coef = m.coef
        g = m.gp
        self.g_low, self.g_scale, self.g_X = g.low, g.scale, g.X
        self.g_alpha, self.g_std, self.g_mean = g.alpha, g.y_std, g.y_mean
        c = m.classifier
        self.c_low, self.c_span = c.box.low, c.box.high - c.box.low
        self.c_sv, self.c_dual, self.c_b, self.c_gamma = c.sv_, c.dual_, c.b_, c.gamma_
        self.platt = c.platt_

    def at(self, z: np.ndarray) -> None:
        z0, z1, z2 = float(z[0]), float(z[1]), float(z[2])
        q = np.array([1.0, z0, z1, z2, z0 * z0, z0 * z1, z0 * z2, z1 * z1, z1 * z2, z2 * z2])
        c = self.coef
        self.f, self.g1, self.g2, self.caa, self.cap = q @ c[0:10], q @ c[10:20], q @ c[20:30], c[30], c[31]
        u = (z - self.g_low[:3]) * self.g_scale[:3]
        self._gz = ((self.g_X[:, :3] - u) ** 2).sum(1)
        v = (z - self.c_low[:3]) / self.c_span[:3]
        self._cz = ((self.c_sv[:, :3] - v) ** 2).sum(1)

    def energy(self, a: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Affine part (squared next speed)."""
        return self.f + self.g1 * a + self.g2 * p + self.caa * a * a + self.cap * a * p

    def speed(self, a: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The full map (affine part plus the GP, ``learn.sections.SectionMap.predict``)."""
        ua = (a - self.g_low[3]) * self.g_scale[3]
        up = (p - self.g_low[4]) * self.g_scale[4]
        d2 = self._gz + (self.g_X[:, 3] - ua[:, None]) ** 2 + (self.g_X[:, 4] - up[:, None]) ** 2
        r = np.sqrt(5.0 * d2)
        k = (1.0 + r + r * r / 3.0) * np.exp(-r)
        e = self.energy(a, p) + self.g_std * (k @ self.g_alpha) + self.g_mean
        return -np.sqrt(np.maximum(e, 0.0))

    def probability(self, a: np.ndarray, p: np.ndarray) -> np.ndarray:
        va = (a - self.c_low[3]) / self.c_span[3]
        vp = (p - self.c_low[4]) / self.c_span[4]
        d2 = self._cz + (self.c_sv[:, 3] - va[:, None]) ** 2 + (self.c_sv[:, 4] - vp[:, None]) ** 2
        dec = np.exp(-self.c_gamma * d2) @ self.c_dual + self.c_b
        sa, sb = self.platt
        return 1.0 / (1.0 + np.exp(-(sa * dec + sb)))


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
    #: evaluate the candidates nearest the plan first, ``chunk`` at a time, and stop at the first
    #: that passes (the same choice as over the whole grid, in a fraction of the time)
    lazy: bool = True
    chunk: int = 3

    def __post_init__(self) -> None:
        self.sections = tuple(sorted(self.maps))
        self._grid = np.linspace(*self.foot_placement_range, self.candidates)
        self._fast = {t: _Candidates(m) for t, m in self.maps.items()}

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
        _, rate0 = self.undisturbed[s.time](float(s.start_thd[1]), s.foot_placement)
        if abs(float(s.thd[1]) - rate0) <= self.tolerance:
            return None
        z = np.array([s.foot_placement, s.th[1], s.thd[1]])
        c = self._fast[s.time]
        c.at(z)
        r2 = ref * ref
        plan = np.array([s.foot_placement])
        F = c.speed(plan, np.array([s.push_off]))
        if c.probability(plan, np.array([s.push_off]))[0] >= self.valid_probability[0] \
                and abs(F[0] - ref) <= self.speed_tolerance:
            self._last = float(F[0])
            return None
        grid = self._grid
        if not self.lazy:
            return self._choose(grid, *self._solve(c, grid, r2, s.push_off), ref, s.foot_placement)
        # the candidates nearest the plan's foot placement first: the first that passes the first
        # margin and reaches the reference is the choice, as over the whole grid
        order = np.argsort(np.abs(grid - s.foot_placement), kind="stable")
        parts = []
        for k in range(0, len(order), self.chunk):
            idx = order[k:k + self.chunk]
            p, F, P = self._solve(c, grid[idx], r2, s.push_off)
            parts.append((idx, p, F, P))
            hit = np.flatnonzero((P >= self.valid_probability[0]) & (np.abs(F - ref) <= self.speed_tolerance))
            if hit.size:
                self._last = float(F[hit[0]])
                return float(grid[idx[hit[0]]]), float(p[hit[0]])
        idx = np.concatenate([q[0] for q in parts])
        back = np.argsort(idx)
        p, F, P = (np.concatenate([q[j] for q in parts])[back] for j in (1, 2, 3))
        return self._choose(grid, p, F, P, ref, s.foot_placement)

    def _solve(self, c: _Candidates, a: np.ndarray, r2: float, fallback: float
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Push-off, predicted next speed and valid-region probability of each foot placement ``a``:
        the affine part solved for the push-off (eq. 13), then one Newton step on the full map, its
        push-off slope taken from the affine part (the GP's dependence on p is second order over one
        step) and the energy linearised there."""
        lo, hi = self.push_off_range
        slope = c.g2 + c.cap * a  # d(energy)/dp on the affine part
        with np.errstate(divide="ignore", invalid="ignore"):
            p = (r2 - c.energy(a, 0.0)) / slope
        p = np.clip(np.where(np.isfinite(p), p, fallback), lo, hi)
        e0 = c.speed(a, p) ** 2
        with np.errstate(divide="ignore", invalid="ignore"):
            dp = (r2 - e0) / slope
        p1 = np.clip(p + np.where(np.isfinite(dp), dp, 0.0), lo, hi)
        F = -np.sqrt(np.maximum(e0 + slope * (p1 - p), 0.0))
        return p1, F, c.probability(a, p1)

    def _choose(self, a: np.ndarray, p: np.ndarray, F: np.ndarray, P: np.ndarray, ref: float,
                plan: float) -> tuple[float, float] | None:
        """Of the candidates passing the first margin that can: the one reaching the reference
        closest to the plan's foot placement, else the closest to the reference; none: None."""
        err = np.abs(F - ref)
        for margin in self.valid_probability:
            ok = P >= margin
            if not ok.any():
                continue
            reach = ok & (err <= self.speed_tolerance)
            if reach.any():
                i = int(np.flatnonzero(reach)[np.argmin(np.abs(a[reach] - plan))])
            else:
                i = int(np.flatnonzero(ok)[np.argmin(err[ok])])
            self._last = float(F[i])
            return float(a[i]), float(p[i])
        return None


class WithSections:
    """A once-per-step controller plus a :class:`SectionPolicy`: the closed loop
    (``scenarios.loop``) passes ``section_policy`` to the plant's step."""

    def __init__(self, inner, policy: SectionPolicy):
        self.inner = inner
        self.section_policy = policy
        for name in ("observe", "reset"):  # learning and filtering pass through
            if hasattr(inner, name):
                setattr(self, name, getattr(inner, name))

    def __call__(self, speed: float, ref: float, fixed: float | None = None, height: float = 0.0):
        return ask(self.inner, speed, ref, fixed, height)


def fit_section_policy(plant, sections: Sequence[float], box_low: np.ndarray, box_high: np.ndarray, *,
                       samples: int = 2000, tolerance: float = 0.02, speed_tolerance: float = 0.001,
                       valid_probability: Sequence[float] = (0.9, 0.5), min_remaining: float = 0.05,
                       seed: int = 0) -> SectionPolicy:
    """Sample and fit each section's map (``learn.sections``) on the compiled ``plant`` over the
    1-D map's box (``box_low``, ``box_high``: speed, foot placement, push-off)."""
    from ..learn.sections import fit_section_map, fit_undisturbed, sample_section

    maps, und = {}, {}
    lo, hi = np.asarray(box_low, float), np.asarray(box_high, float)
    for k, t in enumerate(sections):
        X, fail, nxt = sample_section(plant, t, samples, lo, hi, min_remaining=min_remaining, seed=seed + k)
        maps[float(t)] = fit_section_map(t, X, fail, nxt, seed=seed)
        und[float(t)] = fit_undisturbed(plant, t, (lo[0], hi[0]), (lo[1], hi[1]), seed=seed)
    return SectionPolicy(maps, und, (float(lo[1]), float(hi[1])), (float(lo[2]), float(hi[2])),
                         tolerance=tolerance, speed_tolerance=speed_tolerance,
                         valid_probability=tuple(valid_probability), min_remaining=min_remaining)


__all__ = ["SectionPolicy", "SectionDecision", "WithSections", "fit_section_policy"]
