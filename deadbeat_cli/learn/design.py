"""A swing reference designed for robustness (issue 22, item 1): search over the existing reference
parameters (``control.phase_a``, ``control.phase_b``) for the largest margins to the failure edges,
with the push-off solved for a given gait speed and the gait's peak joint torque within a budget.

For one candidate reference (:func:`evaluate_candidate`), on the compiled plant:

- the push-off that makes the mid-stance speed ``speed`` periodic at the nominal foot placement
  (eq. 16 solved for the push-off, as ``deadbeat gait --speed``), and the gait's step: walking speed,
  peak joint torques (ideal tracking: those of eq. 8 along the step), swing time;
- the **speed edges**: from the gait speed outward, the first start speed at which the nominal step
  (the gait's controls) fails, on the fast side and on the slow side, and how (``swing_too_short``,
  ``flight``, ``fell_backward``, ...), located by a scan then bisection to :data:`EDGE_TOL`;
- the **push edges**: over push times through the step, the smallest forward and backward torso
  push (N s, at ``push_height`` above the hip) that makes the gait's step fail;
- the swing foot's **clearance**: its least height in phase A before the final descent;
- (for the best few only, :func:`one_step_basin`) the one-step basin on the map: start speeds from
  which some controls in the sampling box reach the gait speed in one step.

The objective (:func:`objective`) is a smooth smallest of the normalised margins
(:data:`NORMALISERS`): each margin divided by a fixed scale, so that 1 means "one scale away from
the edge"; infeasible candidates (no periodic push-off, torque over the budget, walking slower than
``min_walking_speed``, a phase's reference unfinished too close to its end, a stepping stone out of
reach) score below every feasible one. The search
(:func:`search`): a scrambled Sobol design over :data:`PARAMETERS`' ranges, then Nelder-Mead from
the best few.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import brentq, minimize
from scipy.stats import qmc

from ..config import Config, replace
from ..errors import ConfigError
from ..model.dynamics import B_THETA, stance_dynamics
from ..model.kinematics import ANGLE_MATRIX, Biped
from ..sim.build import build
from ..sim.plant import make_plant
from ..sim.step import FAILURE_NAMES, Trajectory

#: the reference parameters searched and their ranges (rad, s); the foot placement stays nominal
PARAMETERS: dict[str, tuple[float, float]] = {
    "phase_a.duration": (0.12, 0.30),
    "phase_a.torso": (-0.10, 0.10),
    "phase_a.stance_knee": (-0.20, 0.10),
    "phase_a.swing_knee": (-0.30, 0.10),
    "phase_b.duration": (0.12, 0.30),
    "phase_b.torso": (-0.10, 0.10),
    "phase_b.swing_thigh": (-0.20, 0.40),
    "phase_b.stance_knee": (-0.20, 0.10),
    "phase_b.swing_knee": (-1.20, -0.30),
}
#: speed edges are located to this tolerance (rad/s)
EDGE_TOL = 1e-4
#: speed edges are sought within this range of start speeds (rad/s)
EDGE_RANGE = (-2.5, -0.05)
#: push edges: impulses up to this size (N s) at this many times through the gait's step
PUSH_MAX, PUSH_TIMES = 80.0, 32
#: the gait's next mid-stance must come this long (s) after the phase-B reference ends: a push or a
#: faster step that brings it before then leaves a state off the 1-D map (model notes)
MIN_PHASE_SLACK = 0.05
#: the margins in the objective and the scale each is divided by: speed margins in units of
#: 0.1 rad/s (the paper's reference sits 0.108 from its fast edge), push margins in units of 10 N s
NORMALISERS: dict[str, float] = {"fast_edge": 0.1, "slow_edge": 0.1, "push_forward": 10.0,
                                 "push_backward": 10.0}
#: score of a candidate that fails a constraint (below any feasible score)
INFEASIBLE = -10.0


@dataclass(frozen=True)
class Candidate:
    """One reference's gait and margins (NaN where a gait could not be found)."""

    params: dict[str, float]
    push_off: float = math.nan
    mid_stance_speed: float = math.nan
    walking_speed: float = math.nan  # m/s
    step_time: float = math.nan
    swing_time: float = math.nan
    peak_torque: list[float] = field(default_factory=lambda: [math.nan] * 4)
    fast_edge: float = math.nan  # rad/s between the gait speed and the first failing faster start
    fast_edge_speed: float = math.nan
    fast_edge_failure: str = ""
    slow_edge: float = math.nan
    slow_edge_speed: float = math.nan
    slow_edge_failure: str = ""
    push_forward: float = math.nan  # N s: the smallest failing forward push over push times
    push_forward_time: float = math.nan
    push_forward_failure: str = ""
    push_backward: float = math.nan
    push_backward_time: float = math.nan
    push_backward_failure: str = ""
    clearance: float = math.nan  # m
    clearance_time: float = math.nan
    #: the smallest friction coefficient the gait step needs (:func:`friction_needed`)
    friction_needed: float = math.nan
    #: (push time s, smallest failing forward push, backward push N s) through the step
    push_profile: list[list[float]] | None = None
    stone_push_offs: list[float] | None = None  # the periodic push-off at each stone foot placement
    basin: list[float] | None = None  # one-step basin [fast, slow] start speeds (rad/s)
    feasible: bool = False
    reason: str = ""
    score: float = INFEASIBLE

    @property
    def max_torque(self) -> float:
        return float(np.nanmax(self.peak_torque)) if np.any(np.isfinite(self.peak_torque)) else math.nan

    def summary(self) -> dict[str, Any]:
        d = asdict(self)
        d["max_torque"] = self.max_torque
        d["basin_width"] = None if self.basin is None else self.basin[1] - self.basin[0]
        for sigma in (8.0, 16.0):  # the pushed step's own failure rate, as steps per fall
            rate = math.nan if self.push_profile is None else push_fall_rate(self.push_profile, sigma)
            d[f"push_steps_per_fall_{sigma:g}"] = math.inf if rate == 0 else 1.0 / rate
        return d


def with_params(cfg: Config, params: dict[str, float]) -> Config:
    """``cfg`` with the reference parameters ``params`` (keys of :data:`PARAMETERS`)."""
    return replace(cfg, **{f"control.{k}": float(v) for k, v in params.items()})


def reference_params(cfg: Config) -> dict[str, float]:
    """The config's values of :data:`PARAMETERS`."""
    out = {}
    for key in PARAMETERS:
        phase, name = key.split(".")
        out[key] = float(getattr(getattr(cfg.control, phase), name))
    return out


def swing_heights(bp: Biped, th: np.ndarray) -> np.ndarray:
    """``y_C2`` (paper 2.3) of each row of ``th`` (n, 5)."""
    p = bp.params
    a = np.asarray(th, dtype=float) @ ANGLE_MATRIX.T
    return (p.l1 * np.cos(a[:, 1]) - p.l1 * np.cos(a[:, 2]) + p.l2 * np.cos(a[:, 3])
            - p.l2 * np.cos(a[:, 4]))


def clearance(bp: Biped, t: np.ndarray, th: np.ndarray) -> tuple[float, float]:
    """(least swing-foot height before the final descent, its time) of a phase-A trajectory: the
    minimum of ``y_C2`` up to its last local maximum (the top of the swing before the foot-strike)."""
    y = swing_heights(bp, th)
    d = np.diff(y)
    tops = np.nonzero((d[:-1] > 0) & (d[1:] <= 0))[0] + 1
    end = int(tops[-1]) + 1 if len(tops) else 1
    i = int(np.argmin(y[:end]))
    return float(y[i]), float(t[i])


def friction_needed(bp: Biped, tr: Trajectory, impact_impulse: np.ndarray) -> float:
    """The smallest friction coefficient a step needs: the largest ``|F_x| / F_y`` of the stance
    foot's ground force (eq. 1's first two rows, ``F = M_xy thdd + h_xy`` with ``thdd`` from eq. 2
    and the step's torques) over its dense samples, and of the foot-strike's impulse on the new
    stance foot (eq. 3); inf where the foot is not pressed down. The rigid plants' friction cone
    (``simulation.friction``) lets the step walk at a coefficient above it and fails it ``slip``
    below."""
    worst = 0.0
    for th, thd, u in zip(tr.th, tr.thd, tr.torque, strict=True):
        Mth, h, Mxy, hxy = stance_dynamics(bp, th, thd)
        f = Mxy @ np.linalg.solve(Mth, B_THETA @ u - h) + hxy
        worst = max(worst, abs(f[0]) / f[1] if f[1] > 0 else math.inf)
    ix, iy = impact_impulse
    return max(worst, abs(ix) / iy if iy > 0 else math.inf)


def _push_off(plant: Any, speed: float, alpha: float, bracket: tuple[float, float]) -> float | None:
    """The push-off making ``speed`` periodic at ``alpha``: a batched scan of 41 push-offs, then Brent."""
    ps = np.linspace(*bracket, 41)
    v = plant.evaluate(np.column_stack([np.full_like(ps, speed), np.full_like(ps, alpha), ps]))
    r = v.next_speed - speed
    for i in range(len(ps) - 1):
        if np.isfinite(r[i]) and np.isfinite(r[i + 1]) and r[i] * r[i + 1] <= 0:
            def f(p: float) -> float:
                return float(plant.evaluate(np.array([[speed, alpha, p]])).next_speed[0] - speed)
            return float(brentq(f, ps[i], ps[i + 1], xtol=1e-12, rtol=4 * np.finfo(float).eps))
    return None


def speed_edge(plant: Any, speed: float, alpha: float, push_off: float, direction: int, *,
               step: float = 0.01, tol: float = EDGE_TOL,
               bounds: tuple[float, float] = EDGE_RANGE) -> tuple[float, int]:
    """(start speed, failure code) of the first failing nominal step from ``speed`` outward:
    ``direction`` -1 toward faster (more negative) starts, +1 toward slower. A scan on ``step`` then
    bisection to ``tol``; (the range's end, 0) if every start in :data:`EDGE_RANGE` is valid."""
    end = bounds[0] if direction < 0 else bounds[1]
    n = max(int(math.ceil(abs(end - speed) / step)), 1)
    s = speed + direction * step * np.arange(1, n + 1)
    s = s[(s >= bounds[0]) & (s <= bounds[1])]
    if len(s) == 0:
        return float(end), 0
    v = plant.evaluate(np.column_stack([s, np.full_like(s, alpha), np.full_like(s, push_off)]))
    bad = np.nonzero(v.failure != 0)[0]
    if len(bad) == 0:
        return float(end), 0
    k = int(bad[0])
    ok, fail, code = (speed if k == 0 else float(s[k - 1])), float(s[k]), int(v.failure[k])
    while abs(fail - ok) > tol:
        mid = 0.5 * (ok + fail)
        f = int(plant.evaluate(np.array([[mid, alpha, push_off]])).failure[0])
        if f == 0:
            ok = mid
        else:
            fail, code = mid, f
    return fail, code


def push_edges(plant: Any, state: np.ndarray, alpha: float, push_off: float, step_time: float, *,
               height: float = 0.5, times: int = PUSH_TIMES, largest: float = PUSH_MAX,
               iterations: int = 10) -> dict[str, Any]:
    """``{"forward"|"backward": (smallest failing impulse N s, its push time s, failure code)}``
    over ``times`` push times evenly through the step ((``largest``, nan, 0) where none fails), and
    ``"profile"``: rows (time, forward, backward edge; ``largest`` where none fails)."""
    ts = np.linspace(0.0, step_time, times + 1)[:-1]
    n = len(ts)
    states = np.repeat(state[None], n, axis=0)
    controls = np.tile([alpha, push_off], (n, 1))
    out: dict[str, Any] = {}
    edges = {}
    for name, sign in (("forward", 1.0), ("backward", -1.0)):
        def fails(p: np.ndarray, sign: float = sign) -> np.ndarray:
            pushes = np.column_stack([sign * p, np.full(n, height), ts])
            return plant.state_steps(states, controls, pushes).failure
        hi = np.full(n, largest)
        code = fails(hi)
        lo = np.zeros(n)
        has = code != 0
        for _ in range(iterations):
            mid = 0.5 * (lo + hi)
            f = fails(mid)
            lo = np.where(f == 0, mid, lo)
            hi = np.where(f != 0, mid, hi)
            code = np.where(f != 0, f, code)
        edges[name] = np.where(has, hi, largest)
        if not np.any(has):
            out[name] = (largest, math.nan, 0)
            continue
        hi = np.where(has, hi, np.inf)
        i = int(np.argmin(hi))
        out[name] = (float(hi[i]), float(ts[i]), int(code[i]))
    out["profile"] = np.column_stack([ts, edges["forward"], edges["backward"]]).round(4).tolist()
    return out


def push_fall_rate(profile: Sequence[Sequence[float]], sigma: float) -> float:
    """The probability that one push N(0, ``sigma``) N s at a uniform time in the step makes that
    step fail, from a push-edge profile (:func:`push_edges`): the study's push model, for the
    pushed step alone (the next steps' recovery is the controller's)."""
    from scipy.stats import norm

    pr = np.asarray(profile, dtype=float)
    return float(np.mean(norm.sf(pr[:, 1] / sigma) + norm.sf(pr[:, 2] / sigma)))


def one_step_basin(cfg: Config, speed: float, *, starts: np.ndarray | None = None,
                   alphas: np.ndarray | None = None, push_offs: np.ndarray | None = None
                   ) -> list[float] | None:
    """[fast, slow] ends of the interval of start speeds around ``speed`` from which some controls
    in the sampling box (a grid) reach ``speed`` in one step on the map (a sign change of the next
    speed's error between neighbouring valid push-offs); None if the gait speed itself is not."""
    starts = np.linspace(-2.5, -0.3, 45) if starts is None else starts
    alphas = np.linspace(*cfg.sample.foot_placement, 17) if alphas is None else alphas
    push_offs = np.linspace(*cfg.sample.push_off, 21) if push_offs is None else push_offs
    bp, st = build(cfg)
    plant = make_plant(bp, st)
    S, A, P = np.meshgrid(starts, alphas, push_offs, indexing="ij")
    v = plant.evaluate(np.column_stack([S.ravel(), A.ravel(), P.ravel()]))
    e = (v.next_speed - speed).reshape(S.shape)
    ok = np.isfinite(e[..., :-1]) & np.isfinite(e[..., 1:])
    hit = (ok & (e[..., :-1] * e[..., 1:] <= 0)).any(axis=(1, 2))
    hit |= (np.abs(e) <= 0.01 * abs(speed)).any(axis=(1, 2))
    i0 = int(np.argmin(np.abs(starts - speed)))
    if not hit[i0]:
        return None
    lo = hi = i0
    while lo > 0 and hit[lo - 1]:
        lo -= 1
    while hi < len(starts) - 1 and hit[hi + 1]:
        hi += 1
    return [float(starts[lo]), float(starts[hi])]


def evaluate_candidate(cfg: Config, params: dict[str, float], *, speed: float, budget: float,
                       min_walking_speed: float = 0.0, min_phase_slack: float = MIN_PHASE_SLACK,
                       push_height: float = 0.5, min_clearance: float = 0.0,
                       score: Callable[[Candidate], float] | None = None) -> Candidate:
    """The gait at ``speed`` (push-off solved) of the reference ``params`` and its margins; the
    margins are measured only where the gait meets the constraints (:func:`_constraint`; the swing
    foot at least ``min_clearance`` m above the ground in phase A before its final descent), and
    scored by ``score`` (default :func:`objective`)."""
    try:
        c = with_params(cfg, params)
    except ConfigError as exc:
        return Candidate(params=dict(params), reason=f"config: {exc}")
    bp, st = build(c)
    plant = make_plant(bp, st)
    alpha = float(c.nominal.foot_placement)
    p = _push_off(plant, speed, alpha, tuple(c.gait.push_off_bracket))
    if p is None:
        return Candidate(params=dict(params), reason="no push-off makes the speed periodic")
    th, thd = plant.mid_stance(speed)
    g = make_plant(bp, st, metrics=True).step(th, thd, alpha, p, dense=True, samples_per_phase=400)
    tr = g.trajectory
    a = tr.phase == 0
    cl, cl_t = clearance(bp, tr.t[a], tr.th[a]) if np.any(a) else (math.nan, math.nan)
    cand = Candidate(params=dict(params), push_off=p, mid_stance_speed=float(g.next_speed),
                     walking_speed=float(g.step_length / g.step_time), step_time=float(g.step_time),
                     swing_time=float(g.swing_time), peak_torque=[float(x) for x in g.peak_torque],
                     clearance=cl, clearance_time=cl_t,
                     friction_needed=friction_needed(bp, tr, g.impact_impulse) if g.ok else math.nan)
    reason = _constraint(cand, c, speed, budget, min_walking_speed, min_phase_slack, min_clearance)
    if not reason:
        cand = _replace(cand, stone_push_offs=_stones(plant, c, speed))
        if not np.all(np.isfinite(cand.stone_push_offs)):
            reason = "a stepping stone's foot placement has no periodic push-off"
    if reason:
        return _replace(cand, reason=reason)
    fast, fast_code = speed_edge(plant, speed, alpha, p, -1)
    slow, slow_code = speed_edge(plant, speed, alpha, p, +1)
    pe = push_edges(plant, np.concatenate([th, thd]), alpha, p, float(g.step_time), height=push_height)
    cand = _replace(
        cand, fast_edge=abs(fast) - abs(speed), fast_edge_speed=fast,
        fast_edge_failure=FAILURE_NAMES[fast_code] if fast_code else "none in range",
        slow_edge=abs(speed) - abs(slow), slow_edge_speed=slow,
        slow_edge_failure=FAILURE_NAMES[slow_code] if slow_code else "none in range",
        push_forward=pe["forward"][0], push_forward_time=pe["forward"][1],
        push_forward_failure=FAILURE_NAMES[pe["forward"][2]] if pe["forward"][2] else "none",
        push_backward=pe["backward"][0], push_backward_time=pe["backward"][1],
        push_backward_failure=FAILURE_NAMES[pe["backward"][2]] if pe["backward"][2] else "none",
        push_profile=pe["profile"], feasible=True)
    return _replace(cand, score=(objective if score is None else score)(cand))


def _stones(plant: Any, cfg: Config, speed: float, n: int = 5) -> list[float] | None:
    """The push-off making ``speed`` periodic at ``n`` foot placements across the stepping stones'
    range (``scenarios.stone_foot_placement``; the sampling box's if ``auto``), NaN where none does:
    the stepping-stone scenario needs every one of them."""
    rng = cfg.scenarios.stone_foot_placement
    lo, hi = cfg.sample.foot_placement if rng == "auto" else rng
    out = []
    for a in np.linspace(lo, hi, n):
        p = _push_off(plant, speed, float(a), tuple(cfg.gait.push_off_bracket))
        out.append(math.nan if p is None else p)
    return out


def _replace(c: Candidate, **kw: Any) -> Candidate:
    return Candidate(**{**{f: getattr(c, f) for f in c.__dataclass_fields__}, **kw})


def _constraint(c: Candidate, cfg: Config, speed: float, budget: float, min_walking_speed: float,
                min_phase_slack: float, min_clearance: float = 0.0) -> str:
    """Why the candidate is infeasible ('' if it is not)."""
    if not math.isfinite(c.mid_stance_speed) or abs(c.mid_stance_speed - speed) > 0.01 * abs(speed):
        return "the gait's step is not periodic at the speed"
    if not c.max_torque <= budget:
        return f"peak joint torque {c.max_torque:.0f} N m over the budget {budget:g}"
    if c.walking_speed < min_walking_speed:
        return f"walks at {c.walking_speed:.3f} m/s, under {min_walking_speed:.3f}"
    if c.swing_time < cfg.control.phase_a.duration:
        return "foot-strike before the phase-A reference ends"
    if c.step_time - c.swing_time < cfg.control.phase_b.duration + min_phase_slack:
        return f"mid-stance less than {min_phase_slack:g} s after the phase-B reference ends"
    if not c.clearance > 0:
        return "the swing foot touches the ground in phase A"
    if c.clearance < min_clearance:
        return f"swing clearance {1e3 * c.clearance:.1f} mm, under {1e3 * min_clearance:g} mm"
    return ""


def margins(c: Candidate) -> dict[str, float]:
    """The normalised margins of :data:`NORMALISERS`."""
    return {k: getattr(c, k) / s for k, s in NORMALISERS.items()}


def objective(c: Candidate) -> float:
    """A smooth smallest of the normalised margins, ``-log sum exp(-m)`` (larger is better): within
    ``log 4`` below the smallest, and, unlike the plain minimum, still rising with the others where
    one margin is at a ceiling (the backward push's fell-backward edge is near 33 N s for most
    references), so that Nelder-Mead is not left on a plateau."""
    m = np.array(list(margins(c).values()))
    return float(-np.log(np.sum(np.exp(-m))))


#: the push size (N s, the standard deviation of N(0, sigma)) whose fall rate ``push-rate`` scores:
#: the robustness study's hard cell (issue 31)
PUSH_RATE_SIGMA = 16.0


def push_rate_objective(c: Candidate) -> float:
    """``log10`` of the gait step's own steps per fall under the study's :data:`PUSH_RATE_SIGMA`
    pushes (:func:`push_fall_rate` on its push-edge profile; larger is better): the rate itself
    rather than the margins' smallest, which the backward push's edge at the foot-strike holds down
    for most references; at most 6 (a million steps per fall)."""
    return float(-math.log10(max(push_fall_rate(c.push_profile, PUSH_RATE_SIGMA), 1e-6)))


#: the design's objectives by name (``deadbeat design --objective``): each maps a feasible
#: candidate to a score, larger is better, and says what it is
OBJECTIVES: dict[str, tuple[Callable[[Candidate], float], str]] = {
    "margins": (objective, "smooth smallest normalised margin, -log sum exp(-m)"),
    "push-rate": (push_rate_objective, f"log10 of the gait step's steps per fall under "
                                       f"N(0, {PUSH_RATE_SIGMA:g}) N s torso pushes"),
}


def _unit(params: dict[str, float]) -> np.ndarray:
    return np.array([(params[k] - lo) / (hi - lo) for k, (lo, hi) in PARAMETERS.items()])


def _params(u: Sequence[float]) -> dict[str, float]:
    return {k: float(lo + min(max(x, 0.0), 1.0) * (hi - lo))
            for (k, (lo, hi)), x in zip(PARAMETERS.items(), u, strict=True)}


@dataclass(frozen=True)
class DesignResult:
    """What :func:`search` found: the reference's candidate, the best ones, all evaluations."""

    reference: Candidate
    best: list[Candidate]
    evaluations: int
    seconds: float
    history: list[Candidate]


def search(cfg: Config, *, speed: float, budget: float, min_walking_speed: float = 0.0,
           min_phase_slack: float = MIN_PHASE_SLACK, sobol: int = 256, refine: int = 3,
           iterations: int = 60, keep: int = 5, seed: int = 0, push_height: float = 0.5,
           min_clearance: float = 0.0, score: str = "margins",
           progress: Callable[[str], None] = lambda m: None) -> DesignResult:
    """Sobol design over :data:`PARAMETERS` (``sobol`` points, the config's own reference first),
    then Nelder-Mead (at most ``iterations`` evaluations each) from the best ``refine`` feasible
    ones on the unit cube; returns the ``keep`` best distinct candidates by the objective named
    ``score`` (:data:`OBJECTIVES`), their one-step basins measured."""
    scorer = OBJECTIVES[score][0]
    t0 = time.perf_counter()
    history: list[Candidate] = []

    def ev(params: dict[str, float]) -> Candidate:
        c = evaluate_candidate(cfg, params, speed=speed, budget=budget,
                               min_walking_speed=min_walking_speed, min_phase_slack=min_phase_slack,
                               push_height=push_height, min_clearance=min_clearance, score=scorer)
        history.append(c)
        return c

    ref = ev(reference_params(cfg))
    pts = qmc.Sobol(len(PARAMETERS), scramble=True, seed=seed).random(sobol)
    for i, u in enumerate(pts):
        ev(_params(u))
        if (i + 1) % 32 == 0:
            feas = [c for c in history if c.feasible]
            progress(f"design: {i + 1}/{sobol} Sobol points, {len(feas)} feasible, best "
                     f"{max((c.score for c in feas), default=math.nan):.3f}")
    starts = sorted((c for c in history if c.feasible), key=lambda c: -c.score)[:refine]
    for k, c in enumerate(starts):
        res = minimize(lambda u: -ev(_params(u)).score, _unit(c.params), method="Nelder-Mead",
                       options={"maxfev": iterations, "initial_simplex": _simplex(_unit(c.params)),
                                "xatol": 1e-3, "fatol": 1e-4})
        progress(f"design: refinement {k + 1}/{len(starts)}: {c.score:.3f} -> {-res.fun:.3f}")
    best = _distinct(sorted((c for c in history if c.feasible), key=lambda c: -c.score), keep)
    progress("design: one-step basins of the best candidates")
    best = [_replace(c, basin=one_step_basin(with_params(cfg, c.params), speed)) for c in best]
    ref = _replace(ref, basin=one_step_basin(cfg, speed))
    return DesignResult(reference=ref, best=best, evaluations=len(history),
                        seconds=time.perf_counter() - t0, history=history)


def _simplex(u0: np.ndarray, size: float = 0.1) -> np.ndarray:
    """A Nelder-Mead start simplex of edge ``size`` on the unit cube, stepping inward at a face."""
    pts = [u0]
    for j in range(len(u0)):
        u = u0.copy()
        u[j] += size if u[j] + size <= 1 else -size
        pts.append(u)
    return np.array(pts)


def _distinct(cands: list[Candidate], n: int, tol: float = 0.02) -> list[Candidate]:
    """The first ``n`` of ``cands`` at least ``tol`` apart on the unit cube (refinement repeats)."""
    out: list[Candidate] = []
    for c in cands:
        if all(np.max(np.abs(_unit(c.params) - _unit(o.params))) > tol for o in out):
            out.append(c)
        if len(out) == n:
            break
    return out


__all__ = ["PARAMETERS", "NORMALISERS", "Candidate", "DesignResult", "evaluate_candidate", "search",
           "speed_edge", "push_edges", "clearance", "one_step_basin", "objective", "margins",
           "with_params", "reference_params"]
