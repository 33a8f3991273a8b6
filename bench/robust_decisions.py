"""Time the decisions of one step of the ``robust`` controller: mid-stance plus the sections.

    python bench/robust_decisions.py --model OUT/model.joblib          # a fit of configs/robust.yaml
    python bench/robust_decisions.py --model OUT/model.joblib --pushes 8 --steps 300

Walks ``--steps`` steps of configs/robust.yaml's plant from its gait under torso pushes of std
``--pushes`` N s (like the robustness study's draw: a push at a uniform time in each step, at
``robustness.push_height``), with ``robust``'s controller (``robustness.controllers.robust_config``),
its section policy and its recovery policy after the strike. Times every mid-stance decision and
every section decision, in phase A and in phase B (perf_counter around each call), and sums them
per step: median and p90 per step, of each kind alone, and how many
sections re-planned. Then every re-planning section's state is decided again, ``--repeats`` times,
by the policy as configured (the candidates nearest the plan first) and by the same policy over the
whole grid of candidates (``lazy=False``), alternating: medians of both and their ratio, same run.
Writes the key "robust_decisions" of bench/results.json.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np
from common import RESULTS, ROOT, finish, print_table, start, update_results

from deadbeat_cli.config import load_config
from deadbeat_cli.robustness.controllers import robust_config
from deadbeat_cli.scenarios.controllers import load_model_for, make_controller
from deadbeat_cli.sim.build import simulated_plant


class _Timed:
    """A section policy that records how long each of its calls took."""

    def __init__(self, policy):
        self.policy, self.calls, self.replans = policy, [], []

    def __call__(self, state, reference=None):
        t0 = time.perf_counter()
        plan = self.policy(state) if reference is None else self.policy(state, reference)
        self.calls.append((time.perf_counter() - t0, plan is not None))
        if plan is not None:
            self.replans.append((state, reference))
        return plan


def ab_replans(policy, replans, repeats: int) -> tuple[float, float]:
    """Median seconds of one re-planning decision: as configured, and over the whole grid."""
    whole = dataclasses.replace(policy, lazy=False, keep_log=False)
    lazy = dataclasses.replace(policy, lazy=True, keep_log=False)
    t_lazy, t_whole = [], []
    for state, ref in replans:
        for _ in range(repeats):
            for pol, out in ((lazy, t_lazy), (whole, t_whole)):
                t0 = time.perf_counter()
                pol(state, ref)
                out.append(time.perf_counter() - t0)
    return float(np.median(t_lazy)), float(np.median(t_whole))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", type=Path, default=ROOT / "configs" / "robust.yaml")
    ap.add_argument("--model", type=Path, required=True)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--pushes", type=float, default=8.0, help="push std (N s)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=20, help="A/B repeats per re-planning state")
    ap.add_argument("--results", default=str(RESULTS))
    args = ap.parse_args()
    machine = start("robust_decisions.py")
    cfg = robust_config(load_config(args.config))
    model, payload = load_model_for(cfg, args.model)
    controller = make_controller(model, cfg, payload.get("valid_classifier"))
    timed = _Timed(controller.section_policy)
    rescue = getattr(controller, "rescue_policy", None)
    timed_b = _Timed(rescue) if rescue is not None else None
    within_b = {} if rescue is None else dict(b_sections=rescue.sections, b_policy=timed_b)
    plant = simulated_plant(cfg, metrics=False)
    rng = np.random.default_rng(args.seed)
    ref = -1.1148  # configs/robust.yaml's gait (the paper's speed)
    th, thd = plant.mid_stance(ref)
    mid, per_step, falls = [], [], 0
    controller(ref, ref)  # warm-up
    for _ in range(args.steps):
        n0 = len(timed.calls)
        nb = len(timed_b.calls) if timed_b is not None else 0
        t0 = time.perf_counter()
        d = controller(float(thd[1]), ref)
        mid.append(time.perf_counter() - t0)
        push = np.array([rng.normal(0.0, args.pushes), cfg.robustness.push_height, rng.uniform(0.0, 0.65)])
        r = plant.step(th, thd, d.foot_placement, d.push_off, push=push, sections=cfg.controller.sections,
                       policy=lambda s, _ref=ref: timed(s, _ref), **within_b)
        per_step.append(mid[-1] + sum(t for t, _ in timed.calls[n0:])
                        + (sum(t for t, _ in timed_b.calls[nb:]) if timed_b is not None else 0.0))
        if not r.ok:
            falls += 1
            th, thd = plant.mid_stance(ref)
            if hasattr(controller, "reset"):
                controller.reset()
        else:
            th, thd = r.th, r.thd
    sec = np.array([t for t, _ in timed.calls])
    replanned = np.array([p for _, p in timed.calls], dtype=bool)
    us = 1e6
    res = {"steps": args.steps, "falls": falls, "push_std": args.pushes,
           "per_step_median_us": float(np.median(per_step) * us),
           "per_step_p90_us": float(np.percentile(per_step, 90) * us),
           "mid_stance_median_us": float(np.median(mid) * us),
           "section_median_us": float(np.median(sec) * us) if sec.size else None,
           "section_replan_median_us": float(np.median(sec[replanned]) * us) if replanned.any() else None,
           "sections": int(sec.size), "replanned": int(replanned.sum())}
    if timed_b is not None and timed_b.calls:
        bsec = np.array([t for t, _ in timed_b.calls])
        res.update(phase_b_section_median_us=float(np.median(bsec) * us), phase_b_sections=int(bsec.size),
                   recovered=int(sum(1 for _, p in timed_b.calls if p)))
    if timed.replans:
        t_lazy, t_whole = ab_replans(controller.section_policy, timed.replans, args.repeats)
        res.update(replan_nearest_first_median_us=t_lazy * us, replan_whole_grid_median_us=t_whole * us,
                   replan_speedup=t_whole / t_lazy)
    print_table(["decisions of one step", "median us", "p90 us"],
                [["mid-stance + sections (phase A and B)", f"{res['per_step_median_us']:.0f}",
                  f"{res['per_step_p90_us']:.0f}"],
                 ["mid-stance alone", f"{res['mid_stance_median_us']:.0f}", ""],
                 ["one section (keeps the plan or re-plans)", f"{res['section_median_us'] or 0:.0f}", ""],
                 ["one re-planning section", f"{res['section_replan_median_us'] or 0:.0f}", ""],
                 ["one phase-B section (keeps or recovers)",
                  f"{res.get('phase_b_section_median_us') or 0:.0f}", ""]])
    print(f"{res['sections']} section calls, {res['replanned']} re-planned; "
          f"{res.get('phase_b_sections', 0)} phase-B section calls, {res.get('recovered', 0)} recovered; "
          f"{falls} falls in {args.steps} steps")
    if timed.replans:
        print(f"re-planning decision, A/B over {len(timed.replans)} states x {args.repeats}: nearest "
              f"first {res['replan_nearest_first_median_us']:.0f} us, whole grid "
              f"{res['replan_whole_grid_median_us']:.0f} us ({res['replan_speedup']:.1f}x)")
    update_results(args.results, "robust_decisions", {**res, "machine": finish(machine)})


if __name__ == "__main__":
    main()
