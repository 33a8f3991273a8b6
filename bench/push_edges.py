"""The largest push the gait step survives at each time of the step, by any decision of the
paper's two controls, and what that bounds: the most steps per fall under N(0, std) pushes that a
controller choosing foot placement and push-off can reach from the gait itself (docs/hardware-pushes.md,
"What bounds 16 N s").

    python bench/push_edges.py --slide      # hardware.yaml's swing, its foot sliding on a cone of 1.0 (5 min)
    python bench/push_edges.py --cone 0     # the foot pinned, unlimited grip (20 s)
    python bench/push_edges.py --cone 0 --kp 400 --budget 1e9   # another tracking gain, no torque budget

On the compiled plant of ``--config`` (configs/hardware-compiled.yaml: hardware.yaml's robot and
swing under computed torque) with ideal sensing, the stance foot pinned on a friction cone of
``--cone`` (a step whose ground force leaves it is ``slip``; 0: no cone), or with ``--slide``
sliding on it as MuJoCo's foot does (the config's ``simulation.max_slip``: all of eq. 2, which
stops at no section, so there the edges are the kept controls'), from the 1-D gait state at
``--speed`` with the nominal controls: a torso push at each of ``--times`` times spread over the
gait step, bisected for the largest backward and forward impulse the walker survives:

- **kept**: the gait's foot placement and push-off;
- **any decision**: in phase A, also every one of a grid of (foot placement, push-off) over the
  fit's box, re-planned at the first 10 ms section after the push (the compiled plant's sections,
  ``sim/fast/sections.py``: the swing's reference re-planned from the state there); after the
  foot-strike both controls are spent (a recovery posture is ``bench/rescue_design.py``'s, which
  found none that survives more on this floor).

A push is survived where the step reaches mid-stance with its peak joint torque within
``--budget`` and the next step walks from the state it ends in, to a speed in [-1.7, -0.5] rad/s
within the budget, by some control: root finding on the same plant (``outside_fit: exact``'s
rule), or else any pair of the grid (a fast start walks only with a few, which root finding
toward the gait speed may miss). The
probability that the study's push (N(0, ``--std``) N s at ``robustness.push_height``, uniform in
time over the step) is past the edges is the fall rate of the gait step itself; its inverse bounds
the steps per fall from the gait state before any step-to-step spread, sensing or soft floor.
Prints the edges and the bound, draws ``--figure`` (with ``--slide``: docs/push-edges.png, the
pinned foot's edges of an earlier ``--cone 0`` run beside them), writes
``push_edges_<config>_<floor>`` of bench/results.json (floor ``pinned``, ``cone1``, ``cone1_slide``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np
from common import RESULTS, ROOT, finish, print_table, start, update_results
from joblib import Parallel, delayed
from scipy.stats import norm

from deadbeat_cli.config import HardwareConfig, load_config, replace
from deadbeat_cli.control.deadbeat import bounds_from_box
from deadbeat_cli.scenarios.controllers import _exact_controller
from deadbeat_cli.sim.build import build, simulated_plant
from deadbeat_cli.sim.fast import CompiledPlant
from deadbeat_cli.sim.plant import floor_name, plant_name

SECTION = 0.01  # s: re-planned at the first multiple of this after the push
CAP = 95.0  # N s: the largest push bisected
BUDGET = 933.0  # N m: the peak joint torque allowed by default (1.2x the paper gait's peak)
NEXT_SPEEDS = (-1.7, -0.5)
COLUMNS = ("back_kept", "back_any", "forward_kept", "forward_any")


class Edges:
    def __init__(self, config: str, cone: float, speed: float, budget: float, grid: tuple[int, int],
                 slide: bool = False, kp: float | None = None):
        cfg = load_config(config)
        if kp is not None:  # the tracking gain (eq. 7), critically damped as the config's kd: null is
            cfg = replace(cfg, **{"control.kp": kp, "control.kd": None})
        slip = cfg.simulation.max_slip if slide else None
        cfg = replace(cfg, **{"simulation.simulator": "fast", "simulation.max_slip": None,
                              "simulation.friction": cone or None, "controller.sections": None,
                              "controller.rescue.sections": None})
        # ideal sensing: the closed form (or, with the foot sliding, all of eq. 2, which takes no sections)
        cfg = dataclasses.replace(cfg, hardware=HardwareConfig(),
                                  simulation=dataclasses.replace(cfg.simulation, max_slip=slip))
        self.cfg, self.slide = cfg, slip is not None
        self.plant = (simulated_plant(cfg) if self.slide else CompiledPlant.of(*build(cfg), work=True))
        box = cfg.sample
        lo = np.array([box.speed[0], box.foot_placement[0], box.push_off[0]])
        hi = np.array([box.speed[1], box.foot_placement[1], box.push_off[1]])
        self.exact = _exact_controller(cfg, bounds_from_box(lo, hi))
        self.speed, self.budget = speed, budget
        self.a0, self.p0 = cfg.nominal.foot_placement, cfg.nominal.push_off
        self.height = cfg.robustness.push_height
        self.th, self.thd = self.plant.mid_stance(speed)
        gait = self.plant.step(self.th, self.thd, self.a0, self.p0)
        self.strike, self.step_time = gait.swing_time, gait.step_time
        self.grid = [(float(a), float(p)) for a in np.linspace(lo[1], hi[1], grid[0])
                     for p in np.linspace(lo[2], hi[2], grid[1])]

    def _walks(self, r) -> bool:
        return r.ok and max(r.peak_torque) <= self.budget and NEXT_SPEEDS[0] < r.next_speed < NEXT_SPEEDS[1]

    def _walks_on(self, r) -> bool:
        """The pushed step ``r`` walks and so does the next, by some control: root finding toward
        the gait speed first, else any (foot placement, push-off) of the grid."""
        if not r.ok or max(r.peak_torque) > self.budget:
            return False
        d = self.exact(float(r.thd[1]), self.speed)
        if (math.isfinite(d.foot_placement) and math.isfinite(d.push_off)
                and self._walks(self.plant.step(r.th, r.thd, d.foot_placement, d.push_off))):
            return True
        return any(self._walks(self.plant.step(r.th, r.thd, a, p)) for a, p in self.grid)

    def survives(self, impulse: float, t: float, replan: bool) -> bool:
        push = np.array([impulse, self.height, t])
        if self._walks_on(self.plant.step(self.th, self.thd, self.a0, self.p0, push=push)):
            return True
        sec = round(SECTION * (math.floor(t / SECTION + 1e-9) + 1), 6)
        if not replan or self.slide or sec >= self.strike:
            return False
        steps = [(c, self.plant.step(self.th, self.thd, self.a0, self.p0, push=push, sections=(sec,),
                                     policy=lambda s, c=c: c)) for c in self.grid]
        # the candidates that walk this step, those reaching mid-stance nearest the gait speed first
        walking = sorted((abs(r.next_speed - self.speed), i) for i, (_, r) in enumerate(steps) if r.ok)
        return any(self._walks_on(steps[i][1]) for _, i in walking)

    def edge(self, t: float, sign: float, replan: bool, iters: int = 9) -> float:
        """The largest impulse (N s, signed) in direction ``sign`` survived at ``t``."""
        if self.survives(sign * CAP, t, replan):
            return sign * CAP
        lo, hi = 0.0, CAP
        for _ in range(iters):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if self.survives(sign * mid, t, replan) else (lo, mid)
        return sign * lo


def _edges_at(args, t: float) -> dict:
    e = Edges(args.config, args.cone, args.speed, args.budget, (args.grid_a, args.grid_p), args.slide,
              args.kp)
    return {"time": t, **{f"{side}_{mode}": e.edge(t, sign, mode == "any")
                          for side, sign in (("back", -1.0), ("forward", 1.0)) for mode in ("kept", "any")}}


def _key(config: str, cone: float, slide: bool, kp: float | None = None, budget: float = BUDGET) -> str:
    """The run's key of bench/results.json: the config's name, the floor, and a tracking gain and a
    torque budget where they are not the default."""
    floor = ("pinned" if not cone else f"cone{cone:g}") + ("_slide" if slide else "")
    return (f"push_edges_{Path(config).stem}_{floor}" + ("" if kp is None else f"_kp{kp:g}")
            + ("" if budget == BUDGET else f"_budget{budget:g}"))


def _rate(back: np.ndarray, forward: np.ndarray, std: float) -> float:
    """P(an N(0, std) push at a uniform time is past the edges)."""
    return float(np.mean(norm.cdf(back / std) + norm.sf(forward / std)))


def _figure(rows: list[dict], e: Edges, std: float, path, pinned: list[dict] | None = None) -> None:
    """The edges over the step; on the sliding foot (no re-plan there) with the pinned foot's
    edges under any decision (``pinned``: that run's rows) beside them."""
    import matplotlib.pyplot as plt

    cone = e.cfg.simulation.friction
    floor = f"friction cone {cone:g}" if cone else "the foot pinned"
    floor += ", the foot sliding" if e.slide else ""
    lines = [(rows, "kept", "o-", "C0", f"{floor}: the gait's controls")]
    if e.slide and pinned:
        lines.append((pinned, "any", "s--", "C3", "the foot pinned, unlimited grip: any (foot placement, "
                                                   "push-off) re-planned after the push"))
    elif not e.slide:
        lines.append((rows, "any", "s--", "C3", f"{floor}: any (foot placement, push-off) re-planned"))
    fig, ax = plt.subplots(figsize=(8, 4.4))
    for k in (1, 2, 3):
        ax.axhspan(-k * std, k * std, color="0.5", alpha=0.08)
    for data, mode, style, color, label in lines:
        t = [r["time"] for r in data]
        for side in ("back", "forward"):
            ax.plot(t, [r[f"{side}_{mode}"] for r in data], style, color=color, ms=3,
                    label=label if side == "back" else None)
    ax.axvline(e.strike, color="k", lw=0.8)
    ax.text(e.strike, ax.get_ylim()[1] * 0.9, " foot-strike", fontsize=8)
    ax.set_xlabel("push time after mid-stance (s)")
    ax.set_ylabel("largest push survived (N s)")
    ax.set_title(f"the gait step's push edges (shaded: 1, 2, 3 std of {std:g} N s)", fontsize=10)
    ax.legend(fontsize=8, loc="center left", framealpha=0.9)  # between the edges, where no line runs
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "hardware-compiled.yaml"))
    ap.add_argument("--cone", type=float, default=1.0,
                    help="friction coefficient of the stance foot's cone (0: none, the foot pinned)")
    ap.add_argument("--speed", type=float, default=-1.1148, help="the gait's mid-stance speed (rad/s)")
    ap.add_argument("--budget", type=float, default=BUDGET, help="peak joint torque allowed (N m)")
    ap.add_argument("--std", type=float, default=16.0, help="the study's push std (N s)")
    ap.add_argument("--times", type=int, default=24)
    ap.add_argument("--grid-a", type=int, default=11, help="foot placements of the re-plan grid")
    ap.add_argument("--grid-p", type=int, default=7, help="push-offs of the re-plan grid")
    ap.add_argument("--slide", action="store_true",
                    help="the stance foot slides on the cone (the config's simulation.max_slip; all of "
                         "eq. 2, so no re-plan: the edges are the kept controls')")
    ap.add_argument("--kp", type=float, default=None,
                    help="the tracking gain K_p (eq. 7; K_d critical) in place of the config's")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--figure", default=None, help="default: docs/push-edges.png with --slide, else none")
    ap.add_argument("--results", default=str(RESULTS))
    a = ap.parse_args()
    meta = start("push_edges.py")
    e = Edges(a.config, a.cone, a.speed, a.budget, (a.grid_a, a.grid_p), a.slide, a.kp)
    times = [(i + 0.5) / a.times * e.step_time for i in range(a.times)]
    t0 = time.perf_counter()
    rows = Parallel(n_jobs=a.jobs)(delayed(_edges_at)(a, t) for t in times)
    seconds = time.perf_counter() - t0
    print_table(["push time (s)", "phase", "back kept", "back any", "forward kept", "forward any"],
                [[f"{r['time']:.3f}", "A" if r["time"] < e.strike else "B"] + [f"{r[k]:.1f}" for k in COLUMNS]
                 for r in rows])
    rate = {mode: _rate(np.array([r[f"back_{mode}"] for r in rows]),
                        np.array([r[f"forward_{mode}"] for r in rows]), a.std) for mode in ("kept", "any")}
    phase_b = [r for r in rows if r["time"] >= e.strike]
    after = _rate(np.array([r["back_any"] for r in phase_b]), np.array([r["forward_any"] for r in phase_b]),
                  a.std) * len(phase_b) / len(rows)
    c = e.cfg
    print(f"plant: {plant_name(c.simulation.simulator, c.control.tracking)}, ideal sensing, "
          f"{floor_name(c.simulation, c.mujoco)}")
    for mode, label in (("kept", "the gait's controls kept"), ("any", "any decision")):
        print(f"{label}: the gait step falls under {rate[mode]:.2%} of {a.std:g} N s pushes, "
              f"{1 / rate[mode]:.0f} steps per fall at most")
    print(f"of which pushes after the foot-strike alone: {after:.2%} ({1 / after:.0f} steps per fall at "
          f"most); {a.times} times in {seconds:.0f} s; the gait's strike {e.strike:.3f} s, step "
          f"{e.step_time:.3f} s")
    figure = a.figure or (str(ROOT / "docs" / "push-edges.png") if a.slide else None)
    if figure:
        pinned = json.loads(Path(a.results).read_text()).get(_key(a.config, 0.0, False), {}).get("rows") \
            if Path(a.results).exists() else None
        _figure(rows, e, a.std, figure, pinned)
    update_results(a.results, _key(a.config, a.cone, a.slide, a.kp, a.budget), {
        "plant": plant_name(c.simulation.simulator, c.control.tracking),
        "floor": floor_name(c.simulation, c.mujoco), "config": a.config, "cone": a.cone, "slide": a.slide,
        "speed": a.speed, "budget": a.budget, "kp": c.control.kp,
        "std": a.std,
        "grid": [a.grid_a, a.grid_p], "strike": e.strike, "step_time": e.step_time, "rows": rows,
        "fall_rate_kept": rate["kept"], "fall_rate_any": rate["any"], "fall_rate_after_strike": after,
        "steps_per_fall_bound": 1 / rate["any"], "seconds": round(seconds, 1), "machine": finish(meta)})


if __name__ == "__main__":
    main()
