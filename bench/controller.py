"""Benchmark the deadbeat controller (paper 3.5-3.6): decision time and one-step error, fit vs exact.

    python bench/controller.py                                  # samples the paper grid and fits first
    python bench/controller.py --model artifacts/model.joblib   # use a fitted model
    python bench/controller.py --reference-n 0                  # skip the exact controller on the
                                                                # reference simulator (~5 s a decision)

On the same random start speeds (seeded, uniform in [--low, --high]) and one reference (default:
the periodic gait's mid-stance speed, eq. 16, by the reference simulator):

(a) the data-driven controller ``make_controller(model, cfg)``: time of each call (perf_counter
    around the call, after a warm-up pass), median and p99 over ``--repeat`` passes;
(b) the same controller over a model whose ``.mean`` goes through scikit-learn's ``predict``
    (the per-call overhead that ``StepMapModel.mean`` removes);
(c) the exact controller (``controller.kind: exact``: root finding on the simulator) with the fast
    simulator on every speed, and with ``simulation.simulator: reference`` on the first
    ``--reference-n`` speeds; time per decision and the ratio exact / data-driven (medians);
(d) each controller's one-step error ``|next - ref| / |ref|``, the step re-simulated with the chosen
    controls (fast simulator on all speeds; reference simulator on the subset).

Writes the numbers under the key "controller" of bench/results.json (read-modify-write under a lock).
"""

from __future__ import annotations

import argparse
import gc
import tempfile
import time
from pathlib import Path

import numpy as np
from common import RESULTS, ROOT, finish, now, print_table, start, update_results

from deadbeat_cli.config import load_config, replace
from deadbeat_cli.scenarios.controllers import load_model_for, make_controller
from deadbeat_cli.sim.build import build
from deadbeat_cli.stages import fit_stage

TARGET_RATIO = 10_000
TARGET_MEDIAN_US = 50.0


class _Delegate:
    """A fitted map's affine terms, passed through; subclasses change ``.mean``."""

    def __init__(self, model) -> None:
        self._model = model
        self.box = model.box

    def f(self, s: float) -> float:
        return self._model.f(s)

    def g1(self, s: float) -> float:
        return self._model.g1(s)

    def g2(self, s: float) -> float:
        return self._model.g2(s)


class SklearnMean(_Delegate):
    """A fitted map whose ``.mean`` calls scikit-learn's ``predict`` (one row) instead of FastGP."""

    def mean(self, s: float, a: float, p: float) -> float:
        x = np.array([s, a, p], dtype=float)
        return float(self._model.predict(x[None], warn=False).mean[0])


class CountingMean(_Delegate):
    """Counts ``.mean`` calls (how many evaluations of F_bar one decision makes)."""

    def __init__(self, model) -> None:
        super().__init__(model)
        self.calls = 0

    def mean(self, s: float, a: float, p: float) -> float:
        self.calls += 1
        return self._model.mean(s, a, p)


def fitted_model(cfg, model_path: str | None) -> tuple[object, dict, object]:
    """The model from ``--model``, or one sampled on the paper grid (fast simulator) and fitted here;
    (model, info, its valid-region classifier or None)."""
    from deadbeat_cli.learn.sampling import sample_stage

    if model_path:
        model, payload = load_model_for(cfg, model_path)
        return model, {"source": str(model_path), "scores": payload.get("scores"),
                       "n_train": payload.get("n_train")}, payload.get("valid_classifier")
    build_cfg = replace(cfg, **{"sample.design": "grid", "simulation.simulator": "fast"})
    with tempfile.TemporaryDirectory(prefix="bench-controller-") as tmp:
        t0 = time.perf_counter()
        s = sample_stage(build_cfg, tmp, jobs=1, plots=False)
        t1 = time.perf_counter()
        print(f"model: sampled the paper grid, {s['n']} points ({s['valid']} valid) in {t1 - t0:.1f} s; "
              "fitting affine + GP ...", flush=True)
        f = fit_stage(build_cfg, tmp, plots=False)
        t2 = time.perf_counter()
        model, payload = load_model_for(build_cfg, Path(tmp) / "model.joblib")
    sc = f["affine_gp"]
    print(f"model: fitted in {t2 - t1:.1f} s on {f['n_train']} rows (test: max rel error "
          f"{sc.get('max_rel_error', float('nan')):.2%}, within 2% {sc['within_2pct']:.1%})", flush=True)
    return model, {"source": "built: paper grid, fast simulator, fit_stage", "n": s["n"], "valid": s["valid"],
                   "sample_seconds": t1 - t0, "fit_seconds": t2 - t1, "n_train": f["n_train"],
                   "scores": {"affine": f["affine"], "affine_gp": f["affine_gp"]},
                   "kernel": f["kernel"]}, payload.get("valid_classifier")


def gait_reference(cfg) -> float:
    """Mid-stance speed of the periodic gait at the nominal controls (eq. 16), reference simulator."""
    from deadbeat_cli.sim.gait import periodic_speed

    bp, st = build(replace(cfg, **{"simulation.simulator": "reference"}))
    return periodic_speed(bp, st, cfg.nominal.foot_placement, cfg.nominal.push_off,
                          cfg.gait.speed_bracket, xtol=1e-10)


def time_decisions(controller, speeds: np.ndarray, ref: float, repeat: int, warm: bool = True
                   ) -> tuple[np.ndarray, list]:
    """Per-call times (us) of ``controller(s, ref, None)`` over ``repeat`` passes; last pass's decisions."""
    if warm:
        for s in speeds:
            controller(float(s), ref, None)
    gc.collect()
    times = np.empty(repeat * len(speeds))
    decisions: list = []
    k = 0
    for _ in range(repeat):
        decisions = []
        for s in speeds:
            t0 = time.perf_counter()
            d = controller(float(s), ref, None)
            times[k] = time.perf_counter() - t0
            k += 1
            decisions.append(d)
    return times * 1e6, decisions


def stats_us(t: np.ndarray) -> dict:
    return {"n_calls": int(len(t)), "median_us": float(np.median(t)), "p99_us": float(np.percentile(t, 99)),
            "mean_us": float(np.mean(t)), "min_us": float(np.min(t)), "max_us": float(np.max(t))}


def errors(next_speed: np.ndarray, ref: float) -> dict:
    """|next - ref| / |ref| over the steps that did not fail (failed steps are counted)."""
    e = np.abs(np.asarray(next_speed, float) - ref) / abs(ref)
    ok = np.isfinite(e)
    return {"n": int(len(e)), "failed_steps": int((~ok).sum()),
            "max_rel_error": float(np.max(e[ok])) if ok.any() else None,
            "median_rel_error": float(np.median(e[ok])) if ok.any() else None}


def controls(decisions: list) -> np.ndarray:
    return np.array([[d.foot_placement, d.push_off] for d in decisions], float)


def flags(decisions: list) -> dict:
    return {"not_converged": int(sum(not d.converged for d in decisions)),
            "saturated": int(sum(d.saturated for d in decisions)),
            "median_iterations": float(np.median([d.iterations for d in decisions]))}


def speed_range(speeds: np.ndarray, mask: np.ndarray) -> list[float] | None:
    """[min, max] of the start speeds where ``mask`` holds (None if nowhere)."""
    return [float(speeds[mask].min()), float(speeds[mask].max())] if mask.any() else None


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.3g}%"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "paper.yaml"))
    ap.add_argument("--model", default=None, help="fitted model.joblib (default: sample and fit here)")
    ap.add_argument("--n", type=int, default=200, help="number of random start speeds")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--low", type=float, default=-1.3)
    ap.add_argument("--high", type=float, default=-0.9)
    ap.add_argument("--ref", type=float, default=None,
                    help="reference speed (default: the periodic gait's, computed; about -1.1148)")
    ap.add_argument("--repeat", type=int, default=5, help="timed passes of the data-driven controllers")
    ap.add_argument("--reference-n", type=int, default=5,
                    help="speeds for the exact controller on the reference simulator (0: skip)")
    ap.add_argument("--results", default=str(RESULTS))
    args = ap.parse_args()

    machine = start("controller.py")
    cfg = replace(load_config(args.config), **{"simulation.simulator": "fast", "controller.kind": "fit"})
    bp, st = build(cfg)
    from deadbeat_cli.sim.fast import evaluate_points_fast
    from deadbeat_cli.sim.step import step_from_speed

    evaluate_points_fast(bp, st, [[cfg.nominal.mid_stance_speed, cfg.nominal.foot_placement,
                                   cfg.nominal.push_off]])  # load the compiled kernels
    model, model_info, classifier = fitted_model(cfg, args.model)
    ref = gait_reference(cfg) if args.ref is None else args.ref
    print(f"reference speed {ref:.6f} rad/s ({'periodic gait, computed' if args.ref is None else '--ref'}); "
          f"{args.n} start speeds uniform in [{args.low}, {args.high}], seed {args.seed}", flush=True)
    speeds = np.random.default_rng(args.seed).uniform(args.low, args.high, args.n)

    # (a) data-driven, StepMapModel.mean (FastGP); (a2) the same with the valid-region classifier
    dd = make_controller(model, cfg)
    t_dd, dec_dd = time_decisions(dd, speeds, ref, args.repeat)
    dv = make_controller(model, cfg, classifier)
    t_dv, dec_dv = time_decisions(dv, speeds, ref, args.repeat)
    counting = CountingMean(model)
    cc = make_controller(counting, cfg)
    calls = []
    for s in speeds:
        counting.calls = 0
        cc(float(s), ref, None)
        calls.append(counting.calls)
    x_nom = np.column_stack([speeds, np.full(args.n, cfg.nominal.foot_placement),
                             np.full(args.n, cfg.nominal.push_off)])
    t0 = time.perf_counter()
    for _ in range(args.repeat):
        for s, a, p in x_nom:
            model.mean(s, a, p)
    us_per_mean = (time.perf_counter() - t0) / (args.repeat * args.n) * 1e6

    # (b) data-driven through scikit-learn's predict
    sk = make_controller(SklearnMean(model), cfg)
    t_sk, dec_sk = time_decisions(sk, speeds, ref, args.repeat)
    same = float(np.max(np.abs(controls(dec_sk) - controls(dec_dd))))

    # (c) exact controller, fast simulator (every speed) and reference simulator (a subset)
    ex_fast = make_controller(model, replace(cfg, **{"controller.kind": "exact"}))
    ex_fast(float(speeds[0]), ref, None)  # warm-up
    t_ex, dec_ex = time_decisions(ex_fast, speeds, ref, 1, warm=False)
    sub = speeds[:max(0, min(args.reference_n, args.n))]
    t_exr = np.array([])
    dec_exr: list = []
    if len(sub):
        ref_cfg = replace(cfg, **{"controller.kind": "exact", "simulation.simulator": "reference"})
        bp_r, st_r = build(ref_cfg)
        step_from_speed(bp_r, st_r, cfg.nominal.mid_stance_speed, cfg.nominal.foot_placement,
                        cfg.nominal.push_off)  # warm-up (imports, first integrator call)
        print(f"exact controller on the reference simulator: {len(sub)} decisions ...", flush=True)
        t_exr, dec_exr = time_decisions(make_controller(model, ref_cfg), sub, ref, 1, warm=False)

    # (d) one-step error with the chosen controls
    def simulate_fast(decisions: list, s: np.ndarray) -> np.ndarray:
        return evaluate_points_fast(bp, st, np.column_stack([s, controls(decisions)])).next_speed

    nxt_dd, nxt_ex = simulate_fast(dec_dd, speeds), simulate_fast(dec_ex, speeds)
    nxt_dv = simulate_fast(dec_dv, speeds)
    err = {"data_driven": errors(nxt_dd, ref), "exact_fast": errors(nxt_ex, ref),
           "data_driven_classifier": errors(nxt_dv, ref)}
    where = {"exact_fast_saturated": speed_range(speeds, np.array([d.saturated for d in dec_ex])),
             "exact_fast_failed_step": speed_range(speeds, ~np.isfinite(nxt_ex)),
             "data_driven_saturated": speed_range(speeds, np.array([d.saturated for d in dec_dd])),
             "data_driven_failed_step": speed_range(speeds, ~np.isfinite(nxt_dd))}
    if len(sub):
        nxt = [step_from_speed(bp_r, st_r, float(s), d.foot_placement, d.push_off).next_speed
               for s, d in zip(sub, dec_dd[:len(sub)], strict=True)]
        err["data_driven_subset_reference_sim"] = errors(np.array(nxt, float), ref)
        pred = np.array([d.predicted_next_speed for d in dec_exr], float)  # the reference simulator's
        err["exact_reference_subset_reference_sim"] = errors(pred, ref)

    s_dd, s_sk, s_ex, s_dv = stats_us(t_dd), stats_us(t_sk), stats_us(t_ex), stats_us(t_dv)
    e_dv = err["data_driven_classifier"]
    s_exr = stats_us(t_exr) if len(t_exr) else None
    ratio_fast = s_ex["median_us"] / s_dd["median_us"]
    ratio_ref = s_exr["median_us"] / s_dd["median_us"] if s_exr else None

    e_dd, e_ex = err["data_driven"], err["exact_fast"]
    rows = [
        ["data-driven (StepMapModel.mean)", len(t_dd), f"{s_dd['median_us']:.1f}", f"{s_dd['p99_us']:.1f}",
         "1", _pct(e_dd["median_rel_error"]), _pct(e_dd["max_rel_error"]), e_dd["failed_steps"],
         flags(dec_dd)["saturated"]],
        ["data-driven + valid-region classifier", len(t_dv), f"{s_dv['median_us']:.1f}",
         f"{s_dv['p99_us']:.1f}", f"{s_dv['median_us'] / s_dd['median_us']:.1f}",
         _pct(e_dv["median_rel_error"]), _pct(e_dv["max_rel_error"]), e_dv["failed_steps"],
         flags(dec_dv)["saturated"]],
        ["data-driven (sklearn predict)", len(t_sk), f"{s_sk['median_us']:.1f}", f"{s_sk['p99_us']:.1f}",
         f"{s_sk['median_us'] / s_dd['median_us']:.1f}", "(same controls)", "", "", ""],
        ["exact, fast simulator", len(t_ex), f"{s_ex['median_us']:.0f}", f"{s_ex['p99_us']:.0f}",
         f"{ratio_fast:.0f}", _pct(e_ex["median_rel_error"]), _pct(e_ex["max_rel_error"]),
         e_ex["failed_steps"], flags(dec_ex)["saturated"]],
    ]
    if s_exr:
        e1, e2 = err["data_driven_subset_reference_sim"], err["exact_reference_subset_reference_sim"]
        rows += [
            ["exact, reference simulator", len(t_exr), f"{s_exr['median_us']:.3g}", f"{s_exr['p99_us']:.3g}",
             f"{ratio_ref:.0f}", _pct(e2["median_rel_error"]), _pct(e2["max_rel_error"]), e2["failed_steps"],
             flags(dec_exr)["saturated"]],
            ["data-driven, same subset, checked in reference sim", len(sub), "", "", "",
             _pct(e1["median_rel_error"]), _pct(e1["max_rel_error"]), e1["failed_steps"], ""],
        ]
    print()
    print_table(["controller", "calls", "median us", "p99 us", "x data-driven", "median |err|/|ref|",
                 "max |err|/|ref|", "failed", "saturated"], rows,
                title=f"decision time per call and one-step error (reference {ref:.4f} rad/s; errors in the "
                      "fast simulator unless noted)")
    print(f"StepMapModel.mean: {us_per_mean:.1f} us per call; F_bar evaluations per decision: median "
          f"{np.median(calls):.0f}, max {max(calls)}; the sklearn variant's controls differ by at most "
          f"{same:.1e}")
    for k, v in where.items():
        if v is not None:
            print(f"{k.replace('_', ' ')}: start speeds {v[0]:.3f} .. {v[1]:.3f} rad/s")
    ok_ratio = ratio_ref is not None and ratio_ref >= TARGET_RATIO
    msg = f"target data-driven >= {TARGET_RATIO:,}x faster than exact: "
    if ratio_ref:
        msg += f"reference simulator {ratio_ref:,.0f}x ({'met' if ok_ratio else 'NOT met'}); "
    print(msg + f"fast simulator {ratio_fast:,.0f}x ({'met' if ratio_fast >= TARGET_RATIO else 'NOT met'})")
    print(f"target data-driven median < {TARGET_MEDIAN_US:g} us: {s_dd['median_us']:.1f} us "
          f"({'met' if s_dd['median_us'] < TARGET_MEDIAN_US else 'NOT met'})", flush=True)

    machine = finish(machine)
    update_results(args.results, "controller", {
        "reference_speed": ref, "n_speeds": args.n, "speed_range": [args.low, args.high], "seed": args.seed,
        "repeat": args.repeat, "model": model_info,
        "timing": "wall time (perf_counter) per call, after a warm-up pass",
        "data_driven": {**s_dd, **flags(dec_dd), "mean_us_per_call": us_per_mean,
                        "mean_calls_per_decision": {"median": float(np.median(calls)),
                                                    "max": int(max(calls))}},
        "data_driven_classifier": {**s_dv, **flags(dec_dv),
                                   "ratio_to_data_driven": s_dv["median_us"] / s_dd["median_us"]},
        "data_driven_sklearn_predict": {**s_sk, "max_control_difference": same,
                                        "ratio_to_data_driven": s_sk["median_us"] / s_dd["median_us"]},
        "exact_fast": {**s_ex, **flags(dec_ex), "ratio_to_data_driven": ratio_fast},
        "exact_reference": ({**s_exr, **flags(dec_exr), "ratio_to_data_driven": ratio_ref,
                             "n_speeds": len(sub)} if s_exr else None),
        "one_step_error": err, "speed_ranges": where,
        "targets": {"ratio_min": TARGET_RATIO, "median_us_max": TARGET_MEDIAN_US,
                    "ratio_met_reference": ok_ratio if ratio_ref else None,
                    "ratio_met_fast": ratio_fast >= TARGET_RATIO,
                    "median_met": s_dd["median_us"] < TARGET_MEDIAN_US},
        "machine": machine, "date": now(),
    })
    print(f"load average at end: {machine['load_average_end']}; wrote key 'controller' of {args.results}")


if __name__ == "__main__":
    main()
