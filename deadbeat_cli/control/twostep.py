"""Two steps where one is not enough (``controller.two_step``).

Where the one-step decision cannot reach the reference (it saturates, or no control passes the
valid-region margin), the reference is split over two steps: this step aims at an intermediate
mid-stance speed ``r1`` between the current speed and the reference, chosen so that this step
reaches ``r1`` on the map *and* the reference is reachable from ``r1`` in one step (a two-step
deadbeat plan, the N-step capturability of Koolen et al., IJRR 2012, with N = 2, on the learnt
map). The candidates ``r1 = ref + (s - ref) k / (K + 1)``, k = 1..K, are tried nearest the
reference first; the first whose both legs converge to viable steps is taken. Where none qualifies,
the one-step (saturated) decision stands. The plan is re-made every step (receding horizon), so
the second leg is decided from the speed actually measured.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

from .deadbeat import Decision

#: intermediate targets tried between the speed and the reference
TWO_STEP_CANDIDATES = 8


def reaches(d: Decision) -> bool:
    """A decision that meets its target on the map with a step the classifier admits."""
    return d.converged and d.viable and not d.saturated


def two_step(decide: Callable[[float, float], Decision], speed: float, ref: float,
             candidates: int = TWO_STEP_CANDIDATES,
             second_leg: Callable[[float, float], Decision] | None = None) -> Decision:
    """The one-step decision where it reaches ``ref``; else the first leg of a two-step plan
    (``Decision.intermediate_target`` = its target ``r1``), or the one-step decision where no
    intermediate target lets both legs reach theirs. ``second_leg`` decides the second step (default
    ``decide``; another where the next step's ground differs, e.g. a foothold not yet seen)."""
    second = decide if second_leg is None else second_leg
    t0 = time.perf_counter()
    d = decide(speed, ref)
    if reaches(d):
        return d
    for k in range(1, candidates + 1):
        r1 = ref + (speed - ref) * k / (candidates + 1)
        first = decide(speed, r1)
        if reaches(first) and reaches(second(r1, ref)):
            return dataclasses.replace(first, intermediate_target=r1,
                                       microseconds=(time.perf_counter() - t0) * 1e6)
    return dataclasses.replace(d, microseconds=(time.perf_counter() - t0) * 1e6)
