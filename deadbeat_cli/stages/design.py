"""``deadbeat design``: a swing reference searched for the largest failure margins (or the fewest
falls under pushes, ``--objective push-rate``) at a gait speed
and within a torque budget (``learn.design``); writes ``design.yaml`` and ``design.json``."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import yaml

from ..config import Config, closed_form, config_to_dict, replace
from ..errors import UserError
from ..io.atomic import atomic_path
from ..io.jsonsafe import json_safe
from ..learn.design import (
    NORMALISERS,
    OBJECTIVES,
    Candidate,
    evaluate_candidate,
    margins,
    reference_params,
    search,
    with_params,
)
from ..robot import resolve
from ..sim.build import build
from ..sim.gait import periodic_speed
from .common import Progress, quiet

#: the default torque budget: this multiple of the config's own reference's peak joint torque at the
#: speed, in whole N m rounded down (the paper's 778 N m gives 933)
BUDGET_FACTOR = 1.2
#: a design walks (step length / step time) at least this fraction of the config's own reference's
#: speed at the same mid-stance speed: robustness is not bought by walking slower
WALKING_SPEED_FACTOR = 0.99


def default_speed(cfg: Config) -> float:
    """The config's periodic gait speed at its nominal controls (the paper's: -1.1148 rad/s)."""
    bp, st = build(cfg)
    return periodic_speed(bp, st, cfg.nominal.foot_placement, cfg.nominal.push_off,
                          tuple(cfg.gait.speed_bracket), cfg.gait.xtol)


def _row(c: Candidate) -> dict[str, Any]:
    d = c.summary()
    d["margins"] = margins(c) if c.feasible else None
    return d


def design_yaml(cfg: Config, best: Candidate, speed: float, budget: float,
                objective: str = "margins") -> str:
    """The chosen ``control:`` section and its solved ``nominal.push_off``, as a partial config; its
    header says what ``objective`` (``learn.design.OBJECTIVES``) it maximised."""
    chosen = with_params(cfg, best.params)
    head = (f"# deadbeat design: the swing reference with the largest {OBJECTIVES[objective][1]} at "
            f"mid-stance speed {speed:.6g} rad/s\n# within a peak joint torque of {budget:g} N m (score "
            f"{best.score:.4g}); merge into your config (the rest as it was)\n")
    body = {"control": config_to_dict(chosen)["control"], "nominal": {"push_off": round(best.push_off, 8)}}
    return head + yaml.safe_dump(body, sort_keys=False)


def check_objective(objective: str) -> None:
    """Refuse an objective ``learn.design.OBJECTIVES`` does not name (``--objective``)."""
    if objective not in OBJECTIVES:
        raise UserError(f"--objective: {objective!r} is not known; allowed: {', '.join(OBJECTIVES)}")


def design_stage(cfg: Config, out: str | Path, *, speed: float | None = None,
                 budget: float | None = None, points: int = 256, refine: int = 3, iterations: int = 60,
                 keep: int = 5, seed: int = 0, clearance: float = 0.0, objective: str = "margins",
                 progress: Progress = quiet) -> dict[str, Any]:
    """``deadbeat design``: search (``learn.design.search``) for the largest ``objective``
    (``learn.design.OBJECTIVES``), write OUT/design.yaml and design.json."""
    check_objective(objective)
    cfg = resolve(cfg)
    if not closed_form(cfg.simulation.simulator, cfg.hardware, cfg.simulation.max_slip):
        if cfg.hardware.ideal and cfg.simulation.max_slip is not None:
            raise UserError(f"simulation.max_slip: {cfg.simulation.max_slip:g}; design searches on the "
                            "compiled plant's batched pushed steps, whose foot does not slide: allowed: "
                            "null (the cone, simulation.friction, is the design's constraint)")
        raise UserError(f"simulation.simulator: {cfg.simulation.simulator}"
                        + ("" if cfg.hardware.ideal else " under hardware:")
                        + "; design searches on the compiled plant's batched pushed steps: allowed: fast "
                          "with hardware: at its ideal defaults")
    out = Path(out)
    if speed is None:
        speed = default_speed(cfg)
    # the baselines (torque budget, slowest walking speed) are the config's own reference's on the
    # pinned foot: under a friction cone (simulation.friction) it may be what slips, and the design
    # is what has to walk within the cone
    pinned = cfg if cfg.simulation.friction is None else replace(cfg, **{"simulation.friction": None})
    ref = evaluate_candidate(pinned, reference_params(cfg), speed=speed, budget=math.inf)
    if not math.isfinite(ref.max_torque):
        raise UserError(f"--speed: the config's own reference has no periodic gait at {speed:g} rad/s "
                        "(no push-off in gait.push_off_bracket makes it periodic); allowed: a speed "
                        "it walks at")
    if budget is None:
        budget = float(math.floor(BUDGET_FACTOR * ref.max_torque))
    slowest = WALKING_SPEED_FACTOR * ref.walking_speed
    progress(f"design: speed {speed:.6g} rad/s, torque budget {budget:g} N m, walking at least "
             f"{slowest:.4g} m/s, swing clearance at least {1e3 * clearance:g} mm, {points} Sobol points")
    res = search(cfg, speed=speed, budget=budget, min_walking_speed=slowest, sobol=points, refine=refine,
                 iterations=iterations, keep=keep, seed=seed, min_clearance=clearance, score=objective,
                 progress=progress)
    if not res.best:
        raise UserError(f"design: no candidate of {res.evaluations} walks at {speed:g} rad/s within "
                        f"{budget:g} N m; allowed: a larger --budget-torque or another --speed")
    files = []
    with atomic_path(out / "design.yaml") as tmp:
        tmp.write_text(design_yaml(cfg, res.best[0], speed, budget, objective))
    files.append(str(out / "design.yaml"))
    summary = {
        "speed": speed, "budget_torque": budget, "min_walking_speed": slowest, "min_clearance": clearance,
        "evaluations": res.evaluations, "seconds": res.seconds,
        "feasible": sum(c.feasible for c in res.history),
        "objective": objective, "objective_means": OBJECTIVES[objective][1], "normalisers": NORMALISERS,
        "chosen": _row(res.best[0]), "reference": _row(res.reference), "best": [_row(c) for c in res.best],
    }
    record = {**summary, "candidates": [{k: v for k, v in _row(c).items() if k != "push_profile"}
                                        for c in res.history]}
    with atomic_path(out / "design.json") as tmp:
        tmp.write_text(json.dumps(json_safe(record)) + "\n")
    files.append(str(out / "design.json"))
    return {**summary, "files": files}
