"""Robot-dependent defaults: ``auto`` fields of the config derived from the robot itself.

A user's biped differs from the paper's in size, so the paper's numbers in rad/s do not carry over;
angles and the push-off (a fraction of ``M sqrt(g L)``) are dimensionless and do. Speeds are scaled
by the pendulum rate ``sqrt(g / L)`` (dynamic similarity at equal Froude number: a robot with the
paper's proportions and leg length L walks the paper's gait at ``sqrt(g L / (g_p L_p))`` times its
speeds). Then:

- ``nominal.mid_stance_speed``: the paper's -1.0928 rad/s, scaled;
- ``nominal.push_off``: the push-off that makes that mid-stance speed periodic (eq. 16 solved for
  the push-off, on the config's simulator and tracking) at ``nominal.foot_placement``; with that
  ``auto`` too, at the foot placement nearest the paper's 0.375 rad (0.25-0.55 in 0.025 steps)
  whose gait keeps the nominal step valid from 0.8 to 1.2 times its speed (with the paper's
  references a robot of other proportions may sit at the swing-too-short edge at 0.375);
- ``sample.speed`` and ``gait.speed_bracket``: the paper's box [-1.5, -0.7] rad/s, scaled (9 grid
  values, ``sample.grid_step``: the paper's, with the speed step scaled);
- ``scenarios.reference_speed``: the nominal mid-stance speed; ``perturbation_speeds`` the paper's
  -0.9 and -1.3, scaled; ``tracking_amplitude`` the paper's 0.08 rad/s, scaled (7 % of the speed);
- ``scenarios.stone_foot_placement``: chosen inside the fitted valid region by the scenario stage
  (:func:`deadbeat_cli.stages.scenario.auto_stones`), since it needs the fit.
"""

from __future__ import annotations

import math

import numpy as np

from .config import AUTO, AUTO_FIELDS, Config, replace
from .errors import ConfigError
from .sim.build import build
from .sim.plant import OWN_BACKENDS
from .sim.step import StepSettings

#: the paper's robot and numbers: the config's defaults (config.py keeps them in one place)
PAPER = Config()


#: ``robustness.walks`` / ``max_steps`` when ``auto``, on another plant (MuJoCo) or ours under a
#: robot's ``hardware:`` (all of eq. 2 at a fixed timestep, about as slow), and on our own
ROBUSTNESS_WALKS = {False: 4, True: 20}
ROBUSTNESS_STEPS = {False: 20, True: 100}


def speed_scale(cfg: Config) -> float:
    """rad/s of this robot per rad/s of the paper's at equal Froude number: sqrt(g/L) ratio."""
    leg = cfg.model.thigh.length + cfg.model.calf.length
    paper_leg = PAPER.model.thigh.length + PAPER.model.calf.length
    return math.sqrt((cfg.model.g / leg) / (PAPER.model.g / paper_leg))


def _periodic_push_off(bp, st, cfg: Config, speed: float, foot_placement: float) -> float | None:
    """The push-off that makes ``speed`` periodic at ``foot_placement`` (eq. 16), by a scan of the
    fast map over ``gait.push_off_bracket`` and Brent's method; None if there is none."""
    from .sim.batch import evaluate_points
    from .sim.gait import bracketed_root

    def residual(p: float) -> float:
        v = evaluate_points(bp, st, np.array([[speed, foot_placement, p]])).next_speed[0]
        return float(v - speed)

    return bracketed_root(residual, *cfg.gait.push_off_bracket, 41, 1e-10)


#: foot placements tried for an auto nominal gait, nearest the paper's 0.375 first (rad)
AUTO_FOOT_PLACEMENTS = tuple(sorted(np.round(np.arange(0.25, 0.5501, 0.025), 3),
                                    key=lambda a: (abs(a - PAPER.nominal.foot_placement), a)))


#: the nominal gait should stay valid at these multiples of its speed (the paper's scenarios span
#: 0.82-1.19 of its gait speed), so that the scenarios do not start at the edge of the valid region
SPEED_MARGIN = (0.8, 0.9, 1.1, 1.2)


def _auto_gait(cfg: Config, speed: float, foot_placement: float | str) -> tuple[float, float]:
    """(foot placement, push-off) of a periodic gait at ``speed`` (eq. 16).

    With a given foot placement, the push-off that makes ``speed`` periodic there. With ``auto``,
    the foot placement of :data:`AUTO_FOOT_PLACEMENTS` nearest the paper's 0.375 rad whose periodic
    gait keeps a valid step at the nominal controls from 0.8 to 1.2 times the speed (so that the
    biped does not walk at the edge of its valid region, where a faster reference cannot be met in
    one step); failing that, the nearest with a periodic gait at all.
    """
    from .sim.batch import evaluate_points

    bp, st = build(cfg)
    tried = AUTO_FOOT_PLACEMENTS if foot_placement == AUTO else (float(foot_placement),)
    found = []
    for a in tried:
        p = _periodic_push_off(bp, st, cfg, speed, a)
        if p is None:
            continue
        if len(tried) == 1:
            return float(a), p
        rows = np.array([[speed * f, a, p] for f in SPEED_MARGIN])
        if np.all(evaluate_points(bp, st, rows).valid):
            return float(a), p
        found.append((float(a), p))
    if found:
        return found[0]
    lo, hi = cfg.gait.push_off_bracket
    where = (f"at any foot placement in [{min(tried):g}, {max(tried):g}] rad" if len(tried) > 1
             else f"at foot placement {tried[0]:g} rad")
    raise ConfigError(
        f"nominal.push_off: auto: no push-off in gait.push_off_bracket [{lo:g}, {hi:g}] makes the "
        f"mid-stance speed {speed:.4g} rad/s periodic {where} for this robot (tracking: "
        f"{cfg.control.tracking}); set nominal.foot_placement, nominal.push_off and "
        "nominal.mid_stance_speed explicitly")


#: auto fields that ``resolve`` leaves to a later stage (the stones need the fit)
LATE_AUTO = ("scenarios.stone_foot_placement",)


def is_resolved(cfg: Config) -> bool:
    """True when no field of AUTO_FIELDS but those of LATE_AUTO is still ``auto``."""
    return all(getattr(getattr(cfg, section), name) != AUTO
               for section, name in (f.split(".") for f in AUTO_FIELDS if f not in LATE_AUTO))


def resolve(cfg: Config) -> Config:
    """The config with every ``auto`` field (but the stones') derived from its robot; idempotent."""
    if is_resolved(cfg):
        return cfg
    k = speed_scale(cfg)
    n, s, sc = cfg.nominal, cfg.sample, cfg.scenarios
    changes: dict = {}

    def pick(path: str, value, auto_value):
        if value == AUTO:
            changes[path] = auto_value() if callable(auto_value) else auto_value
            return changes[path]
        return value

    speed = pick("nominal.mid_stance_speed", n.mid_stance_speed, PAPER.nominal.mid_stance_speed * k)
    box = pick("sample.speed", s.speed, tuple(v * k for v in PAPER.sample.speed))
    step = PAPER.sample.grid_step
    pick("sample.grid_step", s.grid_step, ((box[1] - box[0]) / 8, step[1], step[2]))
    pick("gait.speed_bracket", cfg.gait.speed_bracket, tuple(box))
    pick("scenarios.reference_speed", sc.reference_speed, speed)
    pick("scenarios.perturbation_speeds", sc.perturbation_speeds,
         tuple(v * k for v in PAPER.scenarios.perturbation_speeds))
    pick("scenarios.tracking_amplitude", sc.tracking_amplitude, PAPER.scenarios.tracking_amplitude * k)
    own = cfg.simulation.simulator in OWN_BACKENDS and cfg.hardware.ideal
    pick("robustness.walks", cfg.robustness.walks, ROBUSTNESS_WALKS[own])
    pick("robustness.max_steps", cfg.robustness.max_steps, ROBUSTNESS_STEPS[own])
    partial = replace(cfg, **changes)
    if n.push_off == AUTO:
        alpha, push = _auto_gait(partial, speed, n.foot_placement)
        partial = replace(partial, **{"nominal.push_off": push, "nominal.foot_placement": alpha})
    elif n.foot_placement == AUTO:
        partial = replace(partial, **{"nominal.foot_placement": PAPER.nominal.foot_placement})
    if partial.simulation.riser == AUTO:  # half the flat step at the nominal foot placement
        partial = replace(partial, **{"simulation.riser": StepSettings.from_config(partial).riser})
    return partial


#: the family of robots around the paper's (issue "any point-foot 5-link biped"): per segment, mass
#: x U[0.2, 2], length x U[0.6, 1.4], COM at U[0.2, 0.8] of its link, inertia x U[0.1, 2]
FAMILY_RANGES = {"mass": (0.2, 2.0), "length": (0.6, 1.4), "com_fraction": (0.2, 0.8),
                 "inertia": (0.1, 2.0)}


def family_robot(seed: int, index: int) -> dict:
    """Robot ``index`` of the seeded family: a ``model:`` mapping for ``config_from_dict``."""
    from .config import ModelConfig

    rng = np.random.default_rng([seed, index])
    paper = ModelConfig()
    out: dict = {"g": paper.g}
    for name in ("torso", "thigh", "calf"):
        link = getattr(paper, name)
        r = {k: rng.uniform(*v) for k, v in FAMILY_RANGES.items()}
        length = link.length * r["length"]
        out[name] = {"mass": link.mass * r["mass"], "length": length, "com": r["com_fraction"] * length,
                     "inertia": link.inertia * r["inertia"]}
    return out
