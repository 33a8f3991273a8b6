"""One-step deadbeat control on the fitted step-to-step map (paper 3.5-3.6, eqs. 12-15).

Given the measured mid-stance speed ``s`` and the reference ``s_ref`` for the next mid-stance, pick
(foot placement, push-off) so that ``F_bar(s, a, p) = s_ref``:

1. *Two one-sided law* (eqs. 12-13), solved analytically on the affine part: too fast -> adjust
   the foot placement at nominal push-off; too slow -> adjust the push-off at nominal foot
   placement (see :func:`too_fast` for the two readings of "too fast"). Stepping stones fix the
   foot placement and solve for push-off alone.
2. *Refinement* on the full fit (eqs. 14-15) until ``|F_bar - s_ref| < eps``. The printed update
   signs assume positive speeds; here every update takes its sign from the model's own derivative
   (with negative speeds a larger foot placement makes the next speed *less* negative).
   ``fixed-gain`` is the paper's rule ``u <- u - lambda sign(dF/du) (F_bar - s_ref)``; ``secant``
   starts from the affine slope and uses secant steps (robust where the slope is steep).

Controls are bounded (training box, push-off >= 0); an unreachable target saturates and says so.
Two safeguards beyond the paper: a refinement that does not contract (or too slowly) falls back to
a bracketed root finder, so a decision never diverges silently (:func:`_refine_1d`); and with the
model file's valid-region classifier the answer must be a step it predicts valid with a margin
(:func:`decide`, ``learn/viability.py``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal, NamedTuple, Protocol

import numpy as np

Refinement = Literal["fixed-gain", "secant", "none"]
SideRule = Literal["predicted", "measured"]


class StepMap(Protocol):
    """What the controller needs of a fitted map: the affine terms and the full mean."""

    def f(self, s: float) -> float: ...
    def g1(self, s: float) -> float: ...
    def g2(self, s: float) -> float: ...
    def mean(self, s: float, a: float, p: float) -> float: ...


@dataclass(frozen=True)
class ControlBounds:
    """Allowed controls: foot placement [rad] and push-off [fraction of M sqrt(g L)]."""

    foot_placement: tuple[float, float]
    push_off: tuple[float, float]

    def __post_init__(self) -> None:
        lo, hi = self.push_off
        object.__setattr__(self, "push_off", (max(0.0, lo), hi))


@dataclass(frozen=True)
class Decision:
    """The controller's choice for one step."""

    foot_placement: float
    push_off: float
    mode: str  # "foot_placement" (too fast) or "push_off" (too slow, or stepping stones)
    iterations: int  # evaluations of F_bar during refinement
    predicted_next_speed: float
    analytic_foot_placement: float
    analytic_push_off: float
    converged: bool
    saturated: bool  # a control sits at its bound and the target is not met
    hit_iteration_cap: bool
    microseconds: float
    fell_back: bool = False  # the refinement did not contract and a bracketed root finder took over
    viable: bool = True  # False: no searched control passed any margin of controller.valid_probability
    valid_probability: float = math.nan  # the classifier's P(valid) at the chosen controls
    estimated_speed: float = math.nan  # controller.filter: the fused speed decided on (control/filter.py)
    intermediate_target: float = math.nan  # controller.two_step: this step's target r1 (control/twostep.py)


def _finite(name: str, x: float) -> float:
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x!r}")
    return x


def too_fast(nominal_next: float, speed: float, ref: float, rule: SideRule = "predicted") -> bool:
    """Which side of the two one-sided law applies, given the next speed at nominal controls.

    ``measured`` is the rule as printed (``|s| > |s_ref|``). ``predicted`` compares what the nominal
    controls would give, ``|F(s, a0, I0)| > |s_ref|``: the same choice away from the reference, but
    near it (e.g. holding a speed faster than the gait's own, where the stable map would slow the
    biped down by itself) it asks for push-off instead of a shorter, too-short step. Where the
    nominal step has no next speed (NaN: it fails), ``predicted`` falls back to ``measured``.
    """
    if rule == "measured" or not math.isfinite(nominal_next):
        return abs(speed) > abs(ref)
    return abs(nominal_next) > abs(ref)


def line_controls(model: StepMap, speed: float, ref: float, mode: str, foot_placement: float,
                  push_off: float) -> tuple[str, float, float]:
    """The affine law on one line: eq. 12 (``foot_placement``: alpha at the given push-off) or
    eq. 13 (``push_off``: push-off at the given foot placement); returns (mode, alpha, push-off)."""
    f, g1, g2 = model.f(speed), model.g1(speed), model.g2(speed)
    if mode == "foot_placement":
        return mode, (ref - f - g2 * push_off) / g1, push_off
    return mode, foot_placement, (ref - f - g1 * foot_placement) / g2


def analytic_controls(model: StepMap, speed: float, ref: float, nominal_foot_placement: float,
                      nominal_push_off: float, fixed_foot_placement: float | None = None,
                      rule: SideRule = "predicted") -> tuple[str, float, float]:
    """Eqs. 12-13 (or 13 alone with a fixed foot placement): (mode, alpha, push-off).

    The side is decided on the affine part (closed form, no GP call).
    """
    if fixed_foot_placement is not None:
        return line_controls(model, speed, ref, "push_off", fixed_foot_placement, nominal_push_off)
    f, g1, g2 = model.f(speed), model.g1(speed), model.g2(speed)
    nominal_next = f + g1 * nominal_foot_placement + g2 * nominal_push_off
    # too fast: foot placement at nominal push-off (eq. 12); too slow: push-off at nominal foot
    # placement (eq. 13)
    mode = "foot_placement" if too_fast(nominal_next, speed, ref, rule) else "push_off"
    return line_controls(model, speed, ref, mode, nominal_foot_placement, nominal_push_off)


#: a refinement whose observed contraction would need more evaluations than this (in all) falls
#: back to bracketing, which needs about 4-6 from where it starts (measured on the robot family)
SLOW_REFINEMENT = 10


def _bracketed(F: Callable[[float], float], a: float, ea: float, b: float, eb: float, ref: float,
               tol: float, evals_left: int) -> tuple[float, float, int, bool]:
    """Safeguarded root of F(u) - ref on a sign-changing bracket [a, b] (Illinois false position).

    Converges superlinearly and never leaves the bracket (Dowell and Jarratt 1971); returns
    (u, F(u), evaluations, converged).
    """
    u, y = (a, ea + ref) if abs(ea) <= abs(eb) else (b, eb + ref)
    n = 0
    side = 0
    while n < evals_left:
        c = (a * eb - b * ea) / (eb - ea)
        if not (min(a, b) < c < max(a, b)):
            c = 0.5 * (a + b)
        y = F(c)
        n += 1
        ec = y - ref
        u = c
        if abs(ec) < tol:
            return u, y, n, True
        if (ec > 0) == (eb > 0):
            b, eb = c, ec
            if side == 1:
                ea *= 0.5
            side = 1
        else:
            a, ea = c, ec
            if side == -1:
                eb *= 0.5
            side = -1
    return u, y, n, False


def _refine_1d(F: Callable[[float], float], u0: float, lo: float, hi: float, slope0: float,
               ref: float, how: Refinement, gain: float, tol: float, max_iter: int
               ) -> tuple[float, float, int, bool, bool, bool]:
    """Drive F(u) to ref within [lo, hi] (eqs. 14-15).

    Returns (u, F(u), evaluations, converged, saturated, fell_back). A refinement whose error does
    not shrink (the fixed gain is too large for this map's slope, or secant steps oscillate), or
    shrinks so slowly that its observed rate would need more than :data:`SLOW_REFINEMENT`
    evaluations in all, falls back to a bracketed root finder on [lo, hi]; where F - ref keeps its
    sign there, the bound nearest the target is taken and the decision is saturated.
    """
    u = min(max(u0, lo), hi)
    y = F(u)
    n = 1
    e = y - ref
    if abs(e) < tol:
        return u, y, n, True, False, False
    seen = [(u, e)]
    slope = slope0
    u_prev = y_prev = None
    while n < max_iter and how != "none":
        if how == "secant" and u_prev is not None and u != u_prev and y != y_prev:
            slope = (y - y_prev) / (u - u_prev)
        if how == "fixed-gain":
            step = -gain * math.copysign(1.0, slope) * e  # eqs. 14-15, sign from dF/du
        else:
            step = -e / slope if slope != 0 else 0.0
        u_new = min(max(u + step, lo), hi)
        if u_new == u:  # pinned at a bound, pushing outward
            return u, y, n, False, True, False
        u_prev, y_prev, e_prev = u, y, e
        u = u_new
        y = F(u)
        n += 1
        e = y - ref
        seen.append((u, e))
        if abs(e) < tol:
            return u, y, n, True, False, False
        ratio = abs(e) / abs(e_prev)
        if ratio >= 1.0:  # not contracting: diverging or oscillating
            break
        if n + math.log(tol / abs(e)) / math.log(ratio) > min(SLOW_REFINEMENT, max_iter):
            break  # too slow: bracketing would get there sooner
    if how == "none":
        return u, y, n, False, u in (lo, hi), False
    # ---- safeguarded fallback: a bracket from what was seen, else from the bounds
    for bound in (lo, hi):
        if n < max_iter and all(v != bound for v, _ in seen):
            seen.append((bound, F(bound) - ref))
            n += 1
    pos = [(v, ev) for v, ev in seen if ev > 0]
    neg = [(v, ev) for v, ev in seen if ev < 0]
    if not pos or not neg:
        v, ev = min(seen, key=lambda t: abs(t[1]))
        # both bounds seen and no sign change: the target is out of reach on [lo, hi]
        reach_known = {lo, hi} <= {w for w, _ in seen}
        return v, ev + ref, n, False, reach_known and v in (lo, hi), True
    (a, ea), (b, eb) = min(pos, key=lambda t: t[1]), max(neg, key=lambda t: t[1])
    u, y, k, conv = _bracketed(F, a, ea, b, eb, ref, tol, max_iter - n)
    return u, y, n + k, conv, False, True


class _Solved(NamedTuple):
    """One refinement on one line of controls (``decide``)."""

    foot_placement: float
    push_off: float
    next_speed: float  # predicted
    evaluations: int
    converged: bool
    saturated: bool
    fell_back: bool


class Viability(Protocol):
    """What the controller needs of a valid-region classifier (learn/viability.py)."""

    def probability(self, X: np.ndarray) -> np.ndarray: ...


#: controls scanned per decision for the valid interval of the searched line
VIABLE_SCAN = 41


def scan_validity(viability: Viability, speed: float, mode: str, a0: float, p0: float, lo: float,
                  hi: float) -> tuple[np.ndarray, np.ndarray]:
    """P(valid) at ``VIABLE_SCAN`` controls over [lo, hi] of the searched line: foot placement at
    push-off ``p0``, or push-off at foot placement ``a0``. Returns (controls, probabilities)."""
    u = np.linspace(lo, hi, VIABLE_SCAN)
    X = np.empty((VIABLE_SCAN, 3))
    X[:, 0] = speed
    X[:, 1] = u if mode == "foot_placement" else a0
    X[:, 2] = u if mode == "push_off" else p0
    return u, viability.probability(X)


def _along(viability: Viability, speed: float, mode: str, a0: float, p0: float) -> Callable[[float], float]:
    """P(valid) as a function of the searched control on one line."""
    def at(u: float) -> float:
        x = [speed, u, p0] if mode == "foot_placement" else [speed, a0, u]
        return float(viability.probability(np.array([x]))[0])
    return at


def viable_interval(u: np.ndarray, prob: np.ndarray, u0: float, min_probability: float,
                    edge: Callable[[float], float] | None = None, bisections: int = 8
                    ) -> tuple[float, float] | None:
    """Of the runs of scanned controls with P(valid) >= ``min_probability``, the one holding ``u0``
    (else the nearest to it); None if no control passes.

    With ``edge`` (P(valid) at one control), each end of the run that borders a failing scan point
    is moved to the margin's crossing by bisection, so the interval is not a scan step short.
    """
    ok = prob >= min_probability
    if not ok.any():
        return None
    edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(np.int8), [0]])))
    runs = [(int(i), int(j) - 1) for i, j in zip(edges[::2], edges[1::2], strict=True)]
    i, j = min(runs, key=lambda r: 0.0 if u[r[0]] <= u0 <= u[r[1]]
               else min(abs(u0 - u[r[0]]), abs(u0 - u[r[1]])))

    def crossing(inside: float, outside: float) -> float:
        for _ in range(bisections):
            mid = 0.5 * (inside + outside)
            if edge(mid) >= min_probability:
                inside = mid
            else:
                outside = mid
        return inside

    lo, hi = float(u[i]), float(u[j])
    if edge is not None and i > 0:
        lo = crossing(lo, float(u[i - 1]))
    if edge is not None and j < len(u) - 1:
        hi = crossing(hi, float(u[j + 1]))
    return lo, hi


def decide(model: StepMap, speed: float, ref: float, *, nominal_foot_placement: float,
           nominal_push_off: float, bounds: ControlBounds, refinement: Refinement = "fixed-gain",
           gain: float = 0.5, tolerance: float = 1e-3, max_iterations: int = 50,
           fixed_foot_placement: float | None = None, rule: SideRule = "predicted",
           viability: Viability | None = None,
           valid_probability: Sequence[float] = (0.9, 0.5)) -> Decision:
    """One-step deadbeat controls for measured ``speed`` and reference ``ref`` (rad/s, < 0).

    With ``viability`` (a valid-region classifier) the answer must have a probability of a valid
    step of at least the first of ``valid_probability`` (its margins, strictest first). Where the
    box-wide answer has less, only the valid interval of the law's line (eq. 12 or 13), or of the
    other line where the law's has none, is searched; a looser margin is taken only where it reaches
    the target and the stricter one's interval does not. Where no margin reaches the target, the
    closest reachable next speed inside the strictest admitting margin's intervals is taken and the
    decision is ``saturated``; where no control passes any margin, the most probable one is taken
    and ``viable`` is False. ``valid_probability=(0,)`` turns the classifier off.
    """
    t0 = time.perf_counter()
    speed = _finite("mid-stance speed", speed)
    ref = _finite("reference speed", ref)
    if fixed_foot_placement is not None:
        fixed_foot_placement = _finite("foot placement", fixed_foot_placement)
    mode, a0, p0 = analytic_controls(model, speed, ref, nominal_foot_placement, nominal_push_off,
                                     fixed_foot_placement, rule)

    def solve(mode: str, a0: float, p0: float, lo: float, hi: float):
        if mode == "foot_placement":
            def F(u: float) -> float:
                return model.mean(speed, u, p0)
            u0, slope = a0, model.g1(speed)  # the model's own derivative: dF_affine/da = g1(s)
        else:
            def F(u: float) -> float:
                return model.mean(speed, a0, u)
            u0, slope = p0, model.g2(speed)  # dF_affine/dp = g2(s)
        u, y, n, conv, sat, fb = _refine_1d(F, u0, lo, hi, slope, ref, refinement, gain, tolerance,
                                            max_iterations)
        a, p = (u, p0) if mode == "foot_placement" else (a0, u)
        return _Solved(a, p, y, n, conv, sat, fb)

    def line_bounds(mode: str) -> tuple[float, float]:
        return bounds.foot_placement if mode == "foot_placement" else bounds.push_off

    def p_valid(a: float, p: float) -> float:
        return float(viability.probability(np.array([[speed, a, p]]))[0])

    a, p, y, n, conv, sat, fell_back = solve(mode, a0, p0, *line_bounds(mode))
    viable, prob = True, math.nan
    if viability is not None:
        prob = p_valid(a, p)
    margins = sorted(valid_probability, reverse=True)
    if viability is not None and margins and prob < margins[0]:
        # the box-wide answer is not admitted: search the valid intervals of the law's line, then
        # of the other line; the strictest margin first, looser ones only if the target is out of
        # reach inside it; with none reaching it, the strictest margin's closest reachable speed
        lines = [(mode, a0, p0)]
        if fixed_foot_placement is None:
            other = "foot_placement" if mode == "push_off" else "push_off"
            lines.append(line_controls(model, speed, ref, other, nominal_foot_placement,
                                       nominal_push_off))
        scans = [scan_validity(viability, speed, *line, *line_bounds(line[0])) for line in lines]
        fallback = None
        for margin in margins:
            for line, (u_scan, p_scan) in zip(lines, scans, strict=True):
                found = viable_interval(u_scan, p_scan, line[1] if line[0] == "foot_placement" else line[2],
                                        margin, _along(viability, speed, *line))
                if found is None:
                    continue
                res = solve(*line, *found)
                n += res.evaluations
                # a converged answer ends the search; else keep the strictest margin's closest
                # reachable next speed (a saturated step should at least be a safe one)
                closer = fallback is None or (fallback[2] == margin and abs(res.next_speed - ref)
                                              < abs(fallback[1].next_speed - ref))
                if res.converged or closer:
                    fallback = (line, res, margin)
                if res.converged:
                    break
            if fallback is not None and fallback[1].converged:
                break
        if fallback is None:  # no control on either line passes any margin: the most probable one
            viable = False
            u_scan, p_scan = scans[0]
            u_best = float(u_scan[int(np.argmax(p_scan))])
            fallback = (lines[0], solve(*lines[0], u_best, u_best), 0.0)
            n += fallback[1].evaluations
        (mode, a0, p0), (a, p, y, _, conv, sat, fell_back), _ = fallback
        prob = p_valid(a, p)
    return Decision(
        foot_placement=float(a), push_off=float(p), mode=mode, iterations=n,
        predicted_next_speed=float(y), analytic_foot_placement=float(a0), analytic_push_off=float(p0),
        converged=conv, saturated=sat or not viable,
        hit_iteration_cap=(not conv and not sat and viable and n >= max_iterations),
        fell_back=fell_back, viable=viable, valid_probability=prob,
        microseconds=(time.perf_counter() - t0) * 1e6,
    )


def bounds_from_box(low: np.ndarray, high: np.ndarray) -> ControlBounds:
    """Control bounds from a training box (speed, foot placement, push-off)."""
    return ControlBounds(foot_placement=(float(low[1]), float(high[1])),
                         push_off=(float(low[2]), float(high[2])))
