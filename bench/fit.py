"""The fit's speed and accuracy: the shipped fit against scikit-learn's exact GP on the same rows.

    python bench/fit.py                          # 4,096 Sobol steps of the paper's box, then the grid
    python bench/fit.py --config configs/robust.yaml --no-grid
    python bench/fit.py --n 1024 --test-n 500    # a quick look

1. Samples ``--n`` Sobol steps of the config's box and ``--test-n`` random steps the fit never sees
   (seed ``--test-seed``), on the config's plant.
2. Fits them twice in this run, on the same training rows (``fit.test_fraction``'s split):
   the shipped ``deadbeat fit`` as a whole (``fit_stage``: affine + GP, the valid-region
   classifier, the margins' model, any section and recovery maps), and scikit-learn's exact
   ``GaussianProcessRegressor`` alone (the same kernel family, ``normalize_y``, ``--restarts``
   restarts of its own L-BFGS-B optimiser) on the same affine residual. Both are scored on the
   random steps' valid rows: share within 2 %, RMSE, max error.
3. Unless ``--no-grid``: the paper's 891-point grid fitted both ways (the shipped fit and
   scikit-learn's GP with ``fit.restarts``), and the three scenarios walked with each model: their
   max errors side by side.

Wall times (both sides in this process, one after the other, the same machine state, BLAS on one
thread on both: the shipped fit runs so, and scikit-learn's gradient einsum is single-threaded
anyway, while its second BLAS thread spins whenever the other core is busy). Writes the key "fit"
(or "fit-<config stem>") of bench/results.json.
"""

from __future__ import annotations

import argparse
import tempfile
import time
import warnings
from pathlib import Path

from common import RESULTS, finish, now, print_table, start, update_results
from threadpoolctl import threadpool_limits

from deadbeat_cli.config import PAPER_CONFIG, load_config, replace
from deadbeat_cli.io.datasets import read_samples
from deadbeat_cli.io.modelfile import read_model_file, write_model_file
from deadbeat_cli.learn.fitting import accuracy, split_indices
from deadbeat_cli.learn.gp import Box, GPErrorModel, StepMapModel, gp_target, make_kernel
from deadbeat_cli.learn.sampling import sample_stage
from deadbeat_cli.robot import resolve
from deadbeat_cli.stages import fit_stage, gait_stage, pipeline_scenarios
from deadbeat_cli.stages.fit import training_box
from deadbeat_cli.stages.scenario import scenario_stage


def sklearn_gp(samples, cfg, restarts: int) -> tuple[StepMapModel, float]:
    """scikit-learn's exact GP on the shipped fit's training rows and affine residual; its wall time."""
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.gaussian_process import GaussianProcessRegressor

    from deadbeat_cli.learn.affine import ControlAffineModel

    X, y = samples.inputs[samples.valid], samples.next_speed[samples.valid]
    box = Box(*training_box(samples))
    tr, _ = split_indices(len(y), cfg.fit.test_fraction, cfg.fit.seed)
    aff = ControlAffineModel().fit(X[tr], y[tr])
    residual = gp_target(y[tr], aff.predict(X[tr]), cfg.fit.gp_target)
    t0 = time.perf_counter()
    gpr = GaussianProcessRegressor(make_kernel(cfg.fit.kernel, X.shape[1]), normalize_y=True,
                                   n_restarts_optimizer=restarts, random_state=cfg.fit.seed)
    with warnings.catch_warnings(), threadpool_limits(1):
        warnings.simplefilter("ignore", ConvergenceWarning)
        gpr.fit(box.scale(X[tr]), residual)
    seconds = time.perf_counter() - t0
    gp = GPErrorModel(box, kernel=cfg.fit.kernel, restarts=restarts, seed=cfg.fit.seed)
    gp.gpr_ = gpr
    return StepMapModel(aff, gp, box, cfg.fit.gp_target), seconds


def held_out(model: StepMapModel, test) -> dict:
    acc = accuracy(model.predict(test.inputs[test.valid], warn=False).mean, test.next_speed[test.valid])
    return {k: acc[k] for k in ("n", "within_2pct", "rmse", "max_abs_error")}


def grid_scenarios(cfg, folder: Path) -> dict:
    """The paper grid fitted both ways; the three scenarios' max errors with each model."""
    cfg = replace(cfg, **{"sample.design": "grid"})
    ship, ref = folder / "shipped", folder / "sklearn"
    gait_stage(cfg, ship, plots=False)
    sample_stage(cfg, ship, jobs=2, plots=False)
    t0 = time.perf_counter()
    fit_stage(cfg, ship, plots=False, jobs=2)
    t_ship = time.perf_counter() - t0
    payload = read_model_file(ship / "model.joblib")
    model, t_ref = sklearn_gp(read_samples(ship / "samples.h5"), cfg, cfg.fit.restarts)
    write_model_file(ref / "model.joblib", {**payload, "gp": model.gp, "kernel": str(model.gp.gpr_.kernel_)})
    rows = {}
    for name in pipeline_scenarios(cfg):
        a = scenario_stage(cfg, ship, name, plots=False)
        b = scenario_stage(cfg, ref, name, model_path=ref / "model.joblib",
                           gait_path=ship / "gait.h5", plots=False)
        rows[name] = {"shipped_pct": 100 * a["max_rel_error"], "sklearn_pct": 100 * b["max_rel_error"]}
    return {"fit_seconds": {"shipped_whole_fit": t_ship, "sklearn_gp": t_ref},
            "kernel": {"shipped": payload["kernel"], "sklearn": str(model.gp.gpr_.kernel_)},
            "scenarios": rows}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(PAPER_CONFIG))
    ap.add_argument("--n", type=int, default=4096, help="Sobol steps fitted (default 4096)")
    ap.add_argument("--test-n", type=int, default=2000, help="random held-out steps (default 2000)")
    ap.add_argument("--test-seed", type=int, default=12345)
    ap.add_argument("--restarts", type=int, default=3, help="restarts on both sides (default 3)")
    ap.add_argument("--no-grid", action="store_true", help="skip the paper grid's scenarios")
    ap.add_argument("--results", default=str(RESULTS))
    args = ap.parse_args()
    machine = start("fit.py")
    base = resolve(load_config(args.config))
    cfg = replace(base, **{"sample.design": "sobol", "sample.n": args.n, "fit.restarts": args.restarts})
    test_cfg = replace(base, **{"sample.design": "random", "sample.n": args.test_n,
                                "sample.seed": args.test_seed})
    with tempfile.TemporaryDirectory(prefix="bench-fit-") as tmp:
        tmp = Path(tmp)
        print(f"sampling {args.n} Sobol steps and {args.test_n} random held-out steps "
              f"({base.simulation.simulator} simulator, {base.control.tracking} tracking)", flush=True)
        sample_stage(cfg, tmp / "sobol", jobs=2, plots=False)
        sample_stage(test_cfg, tmp / "random", jobs=2, plots=False)
        samples = read_samples(tmp / "sobol" / "samples.h5")
        test = read_samples(tmp / "random" / "samples.h5")
        print("the shipped fit (deadbeat fit, whole stage) ...", flush=True)
        t0 = time.perf_counter()
        s = fit_stage(cfg, tmp / "sobol", test_data=tmp / "random" / "samples.h5", plots=False, jobs=2)
        t_ship = time.perf_counter() - t0
        print(f"scikit-learn's exact GP alone ({args.restarts} restarts) ...", flush=True)
        ref_model, t_ref = sklearn_gp(samples, cfg, args.restarts)
        ref_scores = held_out(ref_model, test)
        ship_scores = {k: s["test_data"][k] for k in ("n", "within_2pct", "rmse", "max_abs_error")}
        grid = None if args.no_grid else grid_scenarios(base, tmp / "grid")
    result = {
        "when": now(), "machine": finish(machine), "config": args.config,
        "rows": {"samples": int(len(samples.valid)), "valid": int(samples.valid.sum()),
                 "train": s["n_train"], "held_out_valid": ship_scores["n"]},
        "seconds": {"shipped_whole_fit": t_ship, "shipped_gp": s["seconds"], "sklearn_gp": t_ref},
        "ratio_whole_fit_to_sklearn_gp": t_ship / t_ref,
        "kernel": {"shipped": s["kernel"], "sklearn": str(ref_model.gp.gpr_.kernel_)},
        "held_out": {"shipped": ship_scores, "sklearn": ref_scores,
                     "rmse_ratio": ship_scores["rmse"] / ref_scores["rmse"]},
        "grid": grid,
    }
    print_table(["", "shipped", "scikit-learn GP", "ratio"], [
        ["wall time (s)", f"{t_ship:.1f} (GP {s['seconds']:.1f})", f"{t_ref:.1f}", f"{t_ship / t_ref:.3f}"],
        ["held-out within 2 %", f"{100 * ship_scores['within_2pct']:.2f} %",
         f"{100 * ref_scores['within_2pct']:.2f} %", ""],
        ["held-out RMSE (rad/s)", f"{ship_scores['rmse']:.3e}", f"{ref_scores['rmse']:.3e}",
         f"{ship_scores['rmse'] / ref_scores['rmse']:.3f}"],
        ["held-out max error (rad/s)", f"{ship_scores['max_abs_error']:.2e}",
         f"{ref_scores['max_abs_error']:.2e}", ""],
    ], title=f"{args.n} Sobol steps ({result['rows']['valid']} valid, {s['n_train']} training rows), "
             f"{ship_scores['n']} valid held-out random steps")
    print(f"kernels: shipped {s['kernel']}\n         sklearn {ref_model.gp.gpr_.kernel_}\n")
    if grid is not None:
        print_table(["scenario", "shipped max error", "scikit-learn GP max error", "difference"], [
            [k, f"{v['shipped_pct']:.4f} %", f"{v['sklearn_pct']:.4f} %",
             f"{v['shipped_pct'] - v['sklearn_pct']:+.4f} pt"] for k, v in grid["scenarios"].items()],
            title=f"the paper grid: whole fit {grid['fit_seconds']['shipped_whole_fit']:.1f} s, "
                  f"scikit-learn's GP alone {grid['fit_seconds']['sklearn_gp']:.1f} s")
    stem = Path(args.config).stem
    update_results(args.results, "fit" if stem == "paper" else f"fit-{stem}", result)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
