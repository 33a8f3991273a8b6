"""Stochastic stability as mean first-passage time (Byl & Tedrake, "Metastable walking machines", IJRR 2009).

A walker's stochastic stability is its *mean first-passage time* (MFPT): the expected number of steps
until it falls. When falls are rare, walking until it falls is too slow, so Byl & Tedrake estimate the
MFPT from the step-to-step map viewed as a Markov chain: the state (here the 1-D mid-stance speed
``s`` in rad/s, negative when walking forward) is cut into bins, the probability of going from each
bin to each bin or to an absorbing "fallen" state is estimated by simulating steps from points in
the bin, and the MFPT from each bin is ``(I - Q)^{-1} 1`` with ``Q`` the transient-to-transient
block (:func:`estimate_chain`, :func:`mean_first_passage`). The largest eigenvalue ``lambda`` of
``Q`` gives the metastable MFPT ``1 / (1 - lambda)`` (:func:`metastable_mfpt`). A fall probability
of a few per cent in the bins a walker lives in needs many samples there and none elsewhere, so
:func:`refine_chain` spends a second budget in proportion to the expected visits from a start speed
(stratified sampling with proportional allocation).

:func:`counted_mfpt` is the direct estimate from walks that were stopped at a cap (censored), with an
exact Poisson confidence interval.

Step-count convention, everywhere: the step on which the walker falls counts, so a walker that falls
with probability ``p`` on every step has MFPT ``1 / p``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2


@dataclass(frozen=True, eq=False)
class Chain:
    """A binned step-to-step map as an absorbing Markov chain (Byl & Tedrake 2009).

    ``edges`` (n+1 strictly increasing speeds) bound the n bins ``[edges[i], edges[i+1])`` (the
    last bin also holds ``edges[-1]``); ``Q[i, j]`` is the probability of going from bin i to bin
    j in one step, ``fail[i]`` that of falling from bin i, so each row of ``[Q | fail]`` sums to 1;
    ``counts[i]`` is the number of simulated steps behind row i. The arrays are copied and made
    read-only (``eq=False``: chains compare by identity).
    """

    edges: np.ndarray
    Q: np.ndarray
    fail: np.ndarray
    counts: np.ndarray

    def __post_init__(self) -> None:
        edges = _frozen(np.array(self.edges, dtype=float))
        Q = _frozen(np.array(self.Q, dtype=float))
        fail = _frozen(np.array(self.fail, dtype=float))
        counts = _frozen(np.array(self.counts, dtype=np.int64))
        if edges.ndim != 1 or edges.size < 2 or not np.all(np.isfinite(edges)) or np.any(np.diff(edges) <= 0):
            raise ValueError("edges must be at least 2 finite, strictly increasing speeds")
        n = edges.size - 1
        if Q.shape != (n, n) or fail.shape != (n,) or counts.shape != (n,):
            raise ValueError(f"{n} bins need Q of shape ({n}, {n}) and fail, counts of shape ({n},); "
                             f"got {Q.shape}, {fail.shape}, {counts.shape}")
        if not (np.all(np.isfinite(Q)) and np.all(np.isfinite(fail))) or np.any(Q < 0) or np.any(fail < 0):
            raise ValueError("Q and fail must be finite, non-negative probabilities")
        rows = Q.sum(axis=1) + fail
        if not np.allclose(rows, 1.0, rtol=0.0, atol=1e-9):
            raise ValueError(f"rows of [Q | fail] must sum to 1; got {rows}")
        if np.any(counts < 0):
            raise ValueError("counts must be non-negative")
        for name, value in (("edges", edges), ("Q", Q), ("fail", fail), ("counts", counts)):
            object.__setattr__(self, name, value)

    @property
    def n_bins(self) -> int:
        """Number of transient bins."""
        return int(self.edges.size - 1)


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _bins(edges: np.ndarray, speeds: np.ndarray) -> np.ndarray:
    """Bin index of each speed; -1 for NaN/inf or outside ``[edges[0], edges[-1]]``."""
    idx = np.searchsorted(edges, speeds, side="right") - 1
    idx = np.where(speeds == edges[-1], edges.size - 2, idx)  # the last bin is closed on the right
    inside = np.isfinite(speeds) & (speeds >= edges[0]) & (speeds <= edges[-1])
    return np.where(inside, idx, -1)


def _check_edges(edges: np.ndarray) -> np.ndarray:
    edges = np.asarray(edges, dtype=float)
    if edges.ndim != 1 or edges.size < 2 or not np.all(np.isfinite(edges)) or np.any(np.diff(edges) <= 0):
        raise ValueError("edges must be at least 2 finite, strictly increasing speeds")
    return edges


def sample_transitions(step: Callable[[np.ndarray, np.random.Generator], np.ndarray], edges: np.ndarray,
                       samples: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Transition counts ``T`` (n, n + 1): ``samples[i]`` starts drawn uniformly in bin i, one
    vectorised ``step(speeds, rng)`` call per bin that has any; column n counts the falls (a NaN
    next speed, or one outside ``[edges[0], edges[-1]]``)."""
    edges = _check_edges(edges)
    n = edges.size - 1
    T = np.zeros((n, n + 1), dtype=np.int64)
    for i in range(n):
        m = int(samples[i])
        if m == 0:
            continue
        starts = rng.uniform(edges[i], edges[i + 1], size=m)
        nxt = np.asarray(step(starts, rng), dtype=float)
        if nxt.shape != starts.shape:
            raise ValueError(f"step returned shape {nxt.shape} for {m} start speeds")
        to = _bins(edges, nxt)
        T[i] = np.bincount(np.where(to < 0, n, to), minlength=n + 1)
    return T


def chain_from_counts(edges: np.ndarray, T: np.ndarray) -> Chain:
    """The maximum-likelihood chain of transition counts ``T`` (n, n + 1; last column: falls).
    Every bin needs at least one sample."""
    counts = T.sum(axis=1)
    if np.any(counts == 0):
        raise ValueError(f"bins {np.flatnonzero(counts == 0).tolist()} have no sampled step")
    P = T / counts[:, None]
    return Chain(edges=edges, Q=P[:, :-1], fail=P[:, -1], counts=counts)


def _counts_of(chain: Chain) -> np.ndarray:
    P = np.column_stack([chain.Q, chain.fail])
    return np.rint(P * chain.counts[:, None]).astype(np.int64)


def estimate_chain(step: Callable[[np.ndarray, np.random.Generator], np.ndarray], edges: np.ndarray,
                   samples_per_bin: int, rng: np.random.Generator) -> Chain:
    """Estimate the Markov chain of a stochastic step-to-step map (Byl & Tedrake 2009).

    For each bin, ``samples_per_bin`` start speeds are drawn uniformly in the bin and ``step(speeds,
    rng)`` is called once (vectorised); it returns the next mid-stance speed of each start, NaN where
    the step failed. A next speed outside ``[edges[0], edges[-1]]`` also counts as a fall: the chain
    covers only the speeds it models, so leaving that range is treated as absorbing (choose edges
    wide enough that this is a fall in fact, or the MFPT is an underestimate).
    """
    edges = _check_edges(edges)
    m = int(samples_per_bin)
    if m != samples_per_bin or m < 1:
        raise ValueError(f"samples_per_bin must be a positive integer; got {samples_per_bin!r}")
    return chain_from_counts(edges, sample_transitions(step, edges, np.full(edges.size - 1, m), rng))


def expected_visits(chain: Chain, start_bin: int, horizon: int) -> np.ndarray:
    """Expected number of visits to each bin in the first ``horizon`` steps from ``start_bin``:
    ``sum_{k < horizon} e_start Q^k`` (finite even where the MFPT is not)."""
    v = np.zeros(chain.n_bins)
    v[start_bin] = 1.0
    total = np.zeros(chain.n_bins)
    for _ in range(int(horizon)):
        total += v
        v = v @ chain.Q
        if v.sum() < 1e-12:
            break
    return total


def refine_chain(step: Callable[[np.ndarray, np.random.Generator], np.ndarray], chain: Chain,
                 start: float, budget: int, horizon: int, rng: np.random.Generator) -> Chain:
    """Spend ``budget`` more sampled steps where a walk from ``start`` spends its time, and pool them
    with the chain's own counts.

    A fall probability of 1 % in the bins a walker lives in is invisible to a few samples per bin
    spread over the whole range, and it is what sets the MFPT. So the budget goes to the bins in
    proportion to their :func:`expected_visits` in ``horizon`` steps under the current estimate
    (stratified sampling with a proportional allocation); the pooled counts are again a
    maximum-likelihood chain.
    """
    visits = expected_visits(chain, bin_of(chain, start), horizon)
    alloc = np.floor(budget * visits / visits.sum()).astype(np.int64)
    extra = sample_transitions(step, chain.edges, alloc, rng)
    return chain_from_counts(chain.edges, _counts_of(chain) + extra)


def _reaches(adj: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Nodes with a path (length >= 0) to a target node in the directed graph ``adj[i, j]``."""
    hit = targets.copy()
    while True:
        new = hit | adj[:, hit].any(axis=1)
        if np.array_equal(new, hit):
            return hit
        hit = new


def mean_first_passage(chain: Chain) -> np.ndarray:
    """Mean number of steps to fall from each bin: ``m = (I - Q)^{-1} 1`` (Byl & Tedrake 2009).

    The MFPT is infinite from a bin that can reach, with positive probability, a closed set of bins
    from which no fall is possible (``I - Q`` is then singular); such bins are found by graph
    reachability on ``Q > 0`` / ``fail > 0`` and get ``inf``. The system is solved on the others,
    which reach failure almost surely and never leave their own set except by falling.
    """
    adj = chain.Q > 0
    can_fall = _reaches(adj, chain.fail > 0)
    doomed_safe = _reaches(adj, ~can_fall)  # may end where falling is impossible
    finite = ~doomed_safe
    m = np.full(chain.n_bins, np.inf)
    if finite.any():
        Qf = chain.Q[np.ix_(finite, finite)]
        m[finite] = np.linalg.solve(np.eye(Qf.shape[0]) - Qf, np.ones(Qf.shape[0]))
    return m


def metastable_mfpt(chain: Chain) -> float:
    """Metastable MFPT ``1 / (1 - lambda)``, lambda the largest ``|eigenvalue|`` of Q (Byl & Tedrake 2009).

    ``inf`` if lambda is 1 (to 1e-12): the chain has a set of bins it never falls from.
    """
    lam = float(np.max(np.abs(np.linalg.eigvals(chain.Q))))
    if lam >= 1.0 - 1e-12:
        return math.inf
    return 1.0 / (1.0 - lam)


def bin_of(chain: Chain, speed: float) -> int:
    """Bin holding ``speed``; ValueError if it is outside ``[edges[0], edges[-1]]`` or not finite."""
    i = int(_bins(chain.edges, np.array([float(speed)]))[0])
    if i < 0:
        raise ValueError(f"speed {speed} is outside the chain's range "
                         f"[{chain.edges[0]}, {chain.edges[-1]}]")
    return i


def mfpt_from(chain: Chain, speed: float) -> float:
    """MFPT (steps) starting from ``speed``: :func:`mean_first_passage` at :func:`bin_of`."""
    return float(mean_first_passage(chain)[bin_of(chain, speed)])


def counted_mfpt(steps: np.ndarray, failed: np.ndarray, confidence: float = 0.95) -> dict:
    """MFPT from capped walks, with an exact Poisson confidence interval (cf. Byl & Tedrake 2009).

    ``steps[i]`` is the number of steps walk i took (counting the step it fell on), ``failed[i]``
    whether it ended in a fall (False: censored at the cap). Under the geometric model (a constant
    per-step fall probability) the maximum-likelihood fall rate is ``k / S`` (k falls, S steps walked
    by all walks, censored included), so MFPT = ``S / k``. The interval inverts the exact Poisson
    interval on the rate, ``[chi2(a/2; 2k) / 2S, chi2(1 - a/2; 2k + 2) / 2S]`` with ``a = 1 -
    confidence``; with k = 0 the mean is ``inf`` and the interval the one-sided
    ``[S / (chi2(confidence; 2) / 2), inf]``.

    Returns walks, falls, censored, steps_walked (ints); mean_steps_to_failure, ci95 ``[lo, hi]``
    (at ``confidence``, whatever its value), mean_steps_counted (the plain mean of ``steps`` over
    the walks that fell, biased low by censoring; nan if none fell) and confidence (floats, inf
    allowed).
    """
    steps = np.asarray(steps)
    failed = np.asarray(failed)
    if steps.ndim != 1 or steps.shape != failed.shape or steps.size == 0:
        raise ValueError(f"steps and failed must be 1-D and of one non-zero length; got {steps.shape}, "
                         f"{failed.shape}")
    if failed.dtype != bool:
        raise ValueError(f"failed must be boolean; got dtype {failed.dtype}")
    if not np.all(np.isfinite(steps)) or np.any(steps < 0) or np.any(steps != np.round(steps)):
        raise ValueError("steps must be non-negative whole numbers")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1); got {confidence}")
    S = int(np.sum(steps.astype(np.int64)))
    k = int(np.count_nonzero(failed))
    if S == 0:
        raise ValueError("no steps walked: the failure rate is undefined")
    a = 1.0 - confidence
    if k == 0:
        mean = math.inf
        ci = [S / (float(chi2.ppf(confidence, 2)) / 2.0), math.inf]
    else:
        mean = S / k
        rate_lo = float(chi2.ppf(a / 2.0, 2 * k)) / (2.0 * S)
        rate_hi = float(chi2.ppf(1.0 - a / 2.0, 2 * k + 2)) / (2.0 * S)
        ci = [1.0 / rate_hi, 1.0 / rate_lo if rate_lo > 0 else math.inf]
    return {
        "walks": int(steps.size),
        "falls": k,
        "steps_walked": S,
        "mean_steps_to_failure": float(mean),
        "ci95": [float(ci[0]), float(ci[1])],
        "censored": int(steps.size - k),
        "mean_steps_counted": float(np.mean(steps[failed])) if k else math.nan,
        "confidence": float(confidence),
    }
