"""The safest deadbeat solution (``controller.choose: max-margin``).

A one-step target ``F_bar(s, a, p) = s_ref`` leaves a 1-D family of controls (two controls, one
equation). The paper's two one-sided law (eqs. 12-13) takes the member on the line through the
nominal controls; max-margin takes the member whose step keeps farthest from its failure edges.
The family is parametrised by the foot placement on ``FAMILY_POINTS`` values over the training box;
for each the push-off is solved on the map (eq. 13 on the affine part, then a few vectorised secant
steps on the full map), and members whose push-off leaves its bounds, or whose P(valid) is under the
strictest ``controller.valid_probability``, or that miss the target by ``controller.tolerance``
or more, are dropped. Of the rest the one with the largest margin score wins (the step's smallest
normalised failure margin, ``learn.viability.MarginModel``: maximising the distance to the boundary
of the viable set, in the spirit of the viability-kernel literature, Aubin 1991; Wieber, Humanoids
2002; Zaytsev, Hasaneini and Ruina, ICRA 2015); it reaches the target on the map like any other
decision. Where no member qualifies, the one-sided rule decides.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple, Protocol

import numpy as np

from .deadbeat import ControlBounds, Decision, StepMap, Viability, decide

#: foot placements the family is scanned at (over the training box)
FAMILY_POINTS = 21
#: secant steps on the push-off of every member at once
FAMILY_ITERATIONS = 4


class MarginScore(Protocol):
    """What max-margin needs of a margin model: a score per row of (s, a, p), larger = safer."""

    def score(self, X: np.ndarray) -> np.ndarray: ...


def solve_family(mean_batch: Callable[[np.ndarray], np.ndarray], speed: float, ref: float,
                 foot_placements: np.ndarray, push_off: tuple[float, float], f: float, g1: float,
                 g2: float, tolerance: float, iterations: int = FAMILY_ITERATIONS
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """The push-off that reaches ``ref`` at each foot placement: (push-offs, predicted next
    speeds, reached, passes over the family). Starts from eq. 13 on the affine part (slope
    ``g2``), then secant steps on ``mean_batch`` (the full map at N rows); ``reached``: within
    ``tolerance`` and the bounds."""
    a = np.asarray(foot_placements, dtype=float)
    X = np.empty((len(a), 3))
    X[:, 0], X[:, 1] = speed, a
    p = (ref - f - g1 * a) / g2
    X[:, 2] = p
    y = mean_batch(X)
    passes = 1
    slope = np.full(len(a), g2)
    for _ in range(iterations):
        e = y - ref
        if np.all(np.abs(e[np.isfinite(e)]) < tolerance):
            break
        p_new = np.where(np.isfinite(e), p - e / slope, p)
        X[:, 2] = p_new
        y_new = mean_batch(X)
        passes += 1
        dp, dy = p_new - p, y_new - y
        good = (np.abs(dp) > 1e-12) & np.isfinite(dy) & (dy != 0)
        slope = np.where(good, dy / np.where(good, dp, 1.0), slope)
        p, y = p_new, y_new
    lo, hi = push_off
    reached = np.isfinite(y) & (np.abs(y - ref) < tolerance) & (p >= lo) & (p <= hi)
    return p, y, reached, passes


class Member(NamedTuple):
    """The chosen member of the family."""

    foot_placement: float
    push_off: float
    next_speed: float  # predicted
    score: float
    valid_probability: float  # NaN without a classifier
    passes: int  # evaluations of the map over the family


def best_member(model: StepMap, mean_batch: Callable[[np.ndarray], np.ndarray], margins: MarginScore,
                speed: float, ref: float, bounds: ControlBounds, viability: Viability | None,
                min_probability: float, tolerance: float, points: int = FAMILY_POINTS) -> Member | None:
    """The family member with the largest margin score among those that reach ``ref`` within
    ``tolerance`` and pass ``min_probability``; None when none does."""
    a = np.linspace(*bounds.foot_placement, points)
    p, y, ok, passes = solve_family(mean_batch, speed, ref, a, bounds.push_off, model.f(speed),
                                    model.g1(speed), model.g2(speed), tolerance)
    if not ok.any():
        return None
    X = np.column_stack([np.full(int(ok.sum()), speed), a[ok], p[ok]])
    score = np.asarray(margins.score(X), dtype=float)
    prob = np.full(len(X), np.nan)
    if viability is not None and min_probability > 0:
        prob = viability.probability(X)
        score = np.where(prob >= min_probability, score, -np.inf)
    score = np.where(np.isfinite(score), score, -np.inf)
    i = int(np.argmax(score))
    if not score[i] > -np.inf:
        return None
    return Member(float(X[i, 1]), float(X[i, 2]), float(y[ok][i]), float(score[i]), float(prob[i]),
                  passes)


def decide_max_margin(model: StepMap, mean_batch: Callable[[np.ndarray], np.ndarray],
                      margins: MarginScore, speed: float, ref: float, *, bounds: ControlBounds,
                      fixed_foot_placement: float | None = None, viability: Viability | None = None,
                      valid_probability: Sequence[float] = (0.9, 0.5), tolerance: float = 1e-3,
                      points: int = FAMILY_POINTS, **decide_kwargs: Any) -> Decision:
    """``controller.choose: max-margin``: the safest member of the family that reaches ``ref``
    within ``tolerance`` (``mode`` "max-margin", ``iterations`` the passes over the family); the
    one-sided decision (:func:`control.deadbeat.decide`) where the foot placement is fixed
    (stepping stones) or no member qualifies."""
    t0 = time.perf_counter()
    kw = dict(bounds=bounds, viability=viability, valid_probability=valid_probability,
              tolerance=tolerance, **decide_kwargs)
    if fixed_foot_placement is not None:
        return decide(model, speed, ref, fixed_foot_placement=fixed_foot_placement, **kw)
    strict = max(valid_probability) if (viability is not None and len(valid_probability)) else 0.0
    m = best_member(model, mean_batch, margins, speed, ref, bounds, viability, strict, tolerance, points)
    if m is None:
        d = decide(model, speed, ref, **kw)
        return dataclasses.replace(d, microseconds=(time.perf_counter() - t0) * 1e6)
    return Decision(foot_placement=m.foot_placement, push_off=m.push_off, mode="max-margin",
                    iterations=m.passes, predicted_next_speed=m.next_speed,
                    analytic_foot_placement=m.foot_placement, analytic_push_off=m.push_off,
                    converged=True, saturated=False, hit_iteration_cap=False,
                    microseconds=(time.perf_counter() - t0) * 1e6, valid_probability=m.valid_probability)
