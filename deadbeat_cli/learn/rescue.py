"""Maps after the foot-strike: will phase B reach mid-stance, with or without the recovery?

The falls that remain under pushes come after the foot-strike: a backward push there leaves the
new stance leg too little momentum to vault over the foot (``fell_backward``); no decision at
mid-stance or in the swing changes it, since the step-to-step family all reach the next
mid-stance at the same speed. At a *phase-B section* ``t_k`` after the strike the controller may
replace the rest of phase B's reference by a recovery (``controller.rescue``: legs to a posture,
``sim/fast/sections.py``). Its two maps here give, from the state there, the probability that the
step reaches the next mid-stance at a speed the next step can walk on (faster than
:data:`STALL` rad/s) if the plan is kept, and if the recovery is taken: logistic regressions on
the quadratic monomials of the standardised state (Cox 1958), sampled on the compiled plant from
mid-stance states of the 1-D map's box and pushes of both signs before the section
(:data:`PUSH_RANGE`: forward ones up to 40 N s, so that a step a forward push made fast is inside
the sampled states; sampled up to 10 N s, the maps extrapolated a fall there and recovered steps
that walked on kept, whose next step, from the recovery's posture, then lifted the stance foot).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..sim.recovery import B_FORCE, B_RECORD, REC_REACHED, STATE, legs_rows, map_row

#: a step that reaches mid-stance slower than this (|th1dot|, rad/s) counts as stalled
STALL = 0.1
#: the largest backward and forward push sampled (N s; 2.5 sigma of the study's 16 N s forward)
PUSH_RANGE = (-80.0, 40.0)


@functools.cache
def _pairs(d: int) -> tuple[np.ndarray, np.ndarray]:
    """The (i, j), i <= j, of :func:`_features`' products, in its order."""
    return np.triu_indices(d)


def _features(z: np.ndarray) -> np.ndarray:
    """1, z_i, z_i z_j (i <= j) of the standardised state rows (N, d)."""
    d = z.shape[1]
    cols = [np.ones(len(z)), *(z[:, i] for i in range(d))]
    cols += [z[:, i] * z[:, j] for i in range(d) for j in range(i, d)]
    return np.column_stack(cols)


@dataclass(frozen=True)
class Logistic:
    """``P(ok | state) = 1 / (1 + exp(-w . phi(z)))``, ``z = (state - mean) / scale``; constant
    ``constant`` (0 or 1) where the samples had one class only."""

    mean: np.ndarray
    scale: np.ndarray
    weights: np.ndarray
    constant: float | None = None

    def row(self) -> np.ndarray:
        """This map as a row of ``sim.recovery``'s table."""
        if self.constant is not None:
            return map_row(None, None, None, self.constant)
        return map_row(self.mean, self.scale, self.weights, None)

    def probability(self, state: np.ndarray) -> float:
        if self.constant is not None:
            return self.constant
        z = (np.asarray(state, dtype=float) - self.mean) / self.scale
        i, j = _pairs(len(z))
        w = self.weights
        u = float(w[0] + w[1:len(z) + 1] @ z + w[len(z) + 1:] @ (z[i] * z[j]))
        return 1.0 / (1.0 + math.exp(-u)) if u > -500 else 0.0


def fit_logistic(states: np.ndarray, ok: np.ndarray, *, C: float = 10.0) -> Logistic:
    """The logistic regression of ``ok`` on the states' quadratic monomials (scikit-learn's L2
    logistic regression, ``C`` its inverse regularisation)."""
    from sklearn.linear_model import LogisticRegression  # noqa: PLC0415

    states = np.asarray(states, dtype=float)
    ok = np.asarray(ok, dtype=bool)
    mean, scale = states.mean(axis=0), states.std(axis=0)
    scale = np.where(scale > 1e-12, scale, 1.0)
    if ok.all() or not ok.any():
        return Logistic(mean, scale, np.zeros(0), float(ok.all()))
    phi = _features((states - mean) / scale)
    lr = LogisticRegression(C=C, max_iter=5000, fit_intercept=False).fit(phi, ok)
    return Logistic(mean, scale, np.ravel(lr.coef_).astype(float))


@dataclass(frozen=True)
class RescueMap:
    """A phase-B section's two maps: ``keep`` and ``rescue`` (module docstring), and their hit
    rates on held-out samples (``accuracy``: keep, rescue)."""

    time: float
    keep: Logistic
    rescue: Logistic
    accuracy: tuple[float, float]


def section_state(th: np.ndarray, thd: np.ndarray) -> np.ndarray:
    """The maps' input: the angles and rates at the section (10)."""
    return np.concatenate([np.asarray(th, dtype=float), np.asarray(thd, dtype=float)])


class SeeSection:
    """A phase-B policy that only looks: it records the state at its sections in ``seen`` and
    keeps the plan (the maps' sampler; on MuJoCo the loop records, :meth:`compiled`)."""

    def __init__(self) -> None:
        self.seen: list[np.ndarray] = []

    def __call__(self, state) -> None:
        self.seen.append(section_state(state.th, state.thd))

    def compiled(self, sections: tuple[float, ...]):
        return B_RECORD, -1, np.zeros(0), np.zeros((0, 5))

    def observed(self, times: np.ndarray, records: np.ndarray) -> None:
        self.seen.extend(r[:STATE].copy() for r in records if r[REC_REACHED] == 1.0)


class TakeRecovery:
    """A phase-B policy that takes the recovery ``legs`` ((posture, duration), ...) at its first
    section (the maps' sampler)."""

    def __init__(self, legs: Sequence[tuple[np.ndarray, float]]) -> None:
        self.legs = legs

    def __call__(self, state):
        return self.legs

    def compiled(self, sections: tuple[float, ...]):
        return B_FORCE, 0, np.zeros(0), legs_rows(self.legs)


def sample_rescue(plant, t_sec: float, n: int, box_low: np.ndarray, box_high: np.ndarray,
                  legs: Sequence[tuple[np.ndarray, float]], *, seed: int = 0, robots: Sequence = ()
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` steps from mid-stance states of the box (speed, foot placement, push-off uniform)
    with a push uniform in :data:`PUSH_RANGE` at a uniform time before the section: (states at
    the section (m, 10), kept ok (m,), recovered ok (m,)) for the m that reach it; step ``i`` on
    ``robots[i % len(robots)]`` when given (mismatched plants, ``controller.rescue.mismatch``), else
    on ``plant``."""
    rng = np.random.default_rng(seed)
    lo, hi = np.asarray(box_low, float)[:3], np.asarray(box_high, float)[:3]
    rows = rng.uniform(lo, hi, (n, 3))
    pushes = np.column_stack([rng.uniform(*PUSH_RANGE, n), np.full(n, 0.5),
                              rng.uniform(0.0, 0.3 + t_sec, n)])
    states, keep, rescue = [], [], []
    for i, ((s, a, p), push) in enumerate(zip(rows, pushes, strict=True)):
        plant_i = robots[i % len(robots)] if robots else plant
        th, thd = plant_i.mid_stance(float(s))
        look = SeeSection()
        kept = plant_i.step(th, thd, float(a), float(p), push=push, b_sections=(t_sec,), b_policy=look)
        if not look.seen:
            continue
        taken = plant_i.step(th, thd, float(a), float(p), push=push, b_sections=(t_sec,),
                             b_policy=TakeRecovery(legs))
        states.append(look.seen[0])
        keep.append(kept.ok and kept.next_speed < -STALL)
        rescue.append(taken.ok and taken.next_speed < -STALL)
    return np.array(states).reshape(-1, 10), np.array(keep, bool), np.array(rescue, bool)


def fit_rescue_map(t_sec: float, states: np.ndarray, keep: np.ndarray, rescue: np.ndarray, *,
                   test_fraction: float = 0.2, seed: int = 0) -> RescueMap:
    """Both maps of a section, their accuracy on a held-out ``test_fraction``, then refitted on all."""
    rng = np.random.default_rng(seed)
    idx = rng.permutation(len(states))
    n_test = int(round(test_fraction * len(states)))
    test, train = idx[:n_test], idx[n_test:]
    acc = []
    for y in (keep, rescue):
        m = fit_logistic(states[train], y[train])
        pred = np.array([m.probability(x) >= 0.5 for x in states[test]])
        acc.append(float(np.mean(pred == y[test])) if n_test else float("nan"))
    return RescueMap(float(t_sec), fit_logistic(states, keep), fit_logistic(states, rescue),
                     (acc[0], acc[1]))


__all__ = ["STALL", "Logistic", "RescueMap", "SeeSection", "TakeRecovery", "fit_logistic", "fit_rescue_map",
           "sample_rescue", "section_state"]
