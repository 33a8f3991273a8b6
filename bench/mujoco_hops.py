"""What MuJoCo's stance foot does where the rigid sliding foot slides: it hops.

    python bench/mujoco_hops.py                                   # robust.yaml at friction 1
    python bench/mujoco_hops.py --config configs/hardware.yaml --phase B

Both plants at the same friction with the sliding foot (``simulation.max_slip`` and
``mujoco.max_slip``, 5 mm), ideal hardware, the config's swing under computed torque, on its grid
(``bench/mujoco_grid.py``'s). ``--phase A``: each (mid-stance speed, foot placement) whose first
push-off fails in phase A on either plant (push-off does not act before the foot-strike);
``--phase B``: each row that fails after the strike on either plant. It steps MuJoCo once and reads
its stance foot at every timestep of the phase (``MujocoPlant.contact_record``; in phase B after
the landing's impact, the torque-off window, as the slide rule does) where that foot travelled
past ``max_slip``: how far, how high it rose, on what share of the timesteps it moved (more than
1 um) it carried nothing, and the mean normal force on those timesteps. Grouped by the rigid
plant's name, MuJoCo's, and the hop's height (below or above 0.1 mm), against the robot's weight.
Writes ``mujoco_hops_<config stem>[_B]`` of bench/results.json (docs/friction.md, "A foot that
slides").
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np
from common import RESULTS, ROOT, finish, print_table, start, update_results

from deadbeat_cli.config import HardwareConfig, load_config, replace
from deadbeat_cli.learn.designs import make_design
from deadbeat_cli.sim.build import build
from deadbeat_cli.sim.plant import make_plant
from deadbeat_cli.sim.step import FAILURE_NAMES

#: a stance foot moving more than this over one timestep (m) is sliding, not creeping
MOVES = 1e-6
#: a hop higher than this (m) is a high one
HIGH = 1e-4


def _plants(path: Path, friction: float, max_slip: float):
    base = load_config(path)
    base = replace(dataclasses.replace(base, hardware=HardwareConfig()), **{
        "controller.sections": None, "controller.rescue.sections": None,
        "control.tracking": "computed-torque", "simulation.simulator": "fast"})
    rigid = replace(base, **{"simulation.friction": friction, "simulation.max_slip": max_slip})
    mj = replace(base, **{"simulation.simulator": "mujoco", "mujoco.friction": friction,
                          "mujoco.max_slip": max_slip})
    grid = make_design(replace(rigid, **{"sample.design": "grid"}).sample)
    rigid_bp = build(rigid)
    return make_plant(*rigid_bp), make_plant(*build(mj)), grid, rigid_bp[0].params


def _failed_in(r, phase: int) -> bool:
    """Whether step ``r`` failed in ``phase`` (0: A, before the strike; 1: B)."""
    before = not (r.failure_time > r.swing_time)  # a NaN swing time: before the strike
    return not r.ok and (before if phase == 0 else not before)


def hop(plant, row, phase: int, impact: float) -> tuple[bool, dict]:
    """One MuJoCo step of ``row``: whether it failed in ``phase``, and its stance foot there (in
    phase B from ``impact`` s after the strike)."""
    r = plant.step(*plant.mid_stance(row[0]), row[1], row[2])
    c = plant.contact_record()
    here = c["phase"] == phase
    if phase == 1:
        here &= c["t"] >= r.swing_time + impact
    x, f, h = c["x"][here], c["force"][here], c["height"][here]
    dx = np.abs(np.diff(x, prepend=x[0])) if len(x) else np.zeros(0)
    moving = dx > MOVES
    if not moving.any():
        return _failed_in(r, phase), {"failure": FAILURE_NAMES[int(r.failure)], "travel_m": 0.0}
    return _failed_in(r, phase), {
        "failure": FAILURE_NAMES[int(r.failure)], "travel_m": float(dx.sum()),
        "highest_m": float(h[moving].max()), "airborne_fraction": float((f[moving] == 0.0).mean()),
        "mean_force_n": float(f[moving].mean()), "peak_force_n": float(f.max())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", type=Path, default=ROOT / "configs" / "robust.yaml")
    ap.add_argument("--friction", type=float, default=1.0)
    ap.add_argument("--max-slip", type=float, default=0.005)
    ap.add_argument("--phase", choices=("A", "B"), default="A")
    ap.add_argument("--results", default=str(RESULTS))
    args = ap.parse_args()
    machine = start("mujoco_hops.py")
    rigid, mj, grid, params = _plants(args.config, args.friction, args.max_slip)
    weight = params.total_mass * params.g
    phase = "AB".index(args.phase)
    if phase == 0:  # push-off does not act in phase A: one row per (speed, foot placement)
        pairs_a = sorted({(float(r[0]), float(r[1])) for r in grid})
        rows = [(s, a, float(grid[:, 2].min())) for s, a in pairs_a]
    else:
        rows = [tuple(float(v) for v in r) for r in grid]
    pairs = []
    for row in rows:
        ref = rigid.step(*rigid.mid_stance(row[0]), row[1], row[2])
        mj_here, h = hop(mj, row, phase, mj.mujoco.torque_off)
        if (mj_here or _failed_in(ref, phase)) and h["travel_m"] > args.max_slip:  # the foot lost
            pairs.append({"speed": row[0], "foot_placement": row[1], "push_off": row[2],
                          "rigid": FAILURE_NAMES[int(ref.failure)], **h})
    groups: dict[tuple[str, str, str], list[dict]] = {}
    for p in pairs:
        height = "high" if p["highest_m"] > HIGH else "low"
        groups.setdefault((p["rigid"], p["failure"], height), []).append(p)

    def span(ps, key, scale=1.0, fmt="{:.0f}"):
        v = [scale * p[key] for p in ps]
        return f"{fmt.format(min(v))}-{fmt.format(max(v))}"

    print_table(["rigid", "MuJoCo", "hop", "rows", "MuJoCo's travel (mm)", "highest (um)",
                 "airborne, of moving timesteps (%)", "mean force while moving (N)", "of the weight"],
                [[r, m, hh, len(ps), span(ps, "travel_m", 1e3), span(ps, "highest_m", 1e6),
                  span(ps, "airborne_fraction", 100), span(ps, "mean_force_n"),
                  span(ps, "mean_force_n", 1 / weight, "{:.2f}")]
                 for (r, m, hh), ps in sorted(groups.items())],
                title=f"{args.config.name} at friction {args.friction:g}, max_slip {args.max_slip:g} m, "
                      f"phase-{args.phase} failures (weight {weight:.0f} N)")
    update_results(args.results, f"mujoco_hops_{args.config.stem}" + ("_B" if phase else ""), {
        "config": str(args.config), "phase": args.phase, "friction": args.friction,
        "max_slip": args.max_slip, "weight_n": weight, "pairs": pairs, "machine": finish(machine)})


if __name__ == "__main__":
    main()
