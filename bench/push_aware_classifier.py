"""A valid-region classifier that knows the pushes: a model file whose SVM says P(a step survives
its push), for ``deadbeat robustness --model`` (docs/hardware-pushes.md, "The targets on the swing before").

    python bench/push_aware_classifier.py --config configs/hardware.yaml \
        --model artifacts/hardware/model.joblib --sigma 16 --out /tmp/push16.joblib
    deadbeat robustness -c STUDY.yaml -o OUT --model /tmp/push16.joblib

Steps ``--rows`` uniform points of the model's box on the config's plant, each from a walk's first
state (its sensors converged) with one push drawn as ``deadbeat robustness`` draws them (N(0,
``--sigma``) N s at ``robustness.push_height``, at a uniform time of the gait's step), fits the
project's valid-region classifier (``learn.viability.ValidRegionClassifier``) on whether each
walked, and writes the model file with it in place of the fitted one (the map is untouched).
Prints the share that walked; writes ``push_aware_classifier`` of bench/results.json.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from common import RESULTS, finish, start, update_results
from joblib import Parallel, delayed

from deadbeat_cli.config import load_config
from deadbeat_cli.io.modelfile import read_model_file, write_model_file
from deadbeat_cli.learn.gp import Box
from deadbeat_cli.learn.viability import ValidRegionClassifier
from deadbeat_cli.robustness.walks import DISTURBANCES
from deadbeat_cli.sim.build import simulated_plant


def _walked(config: str, X: np.ndarray, pushes: np.ndarray, first: int) -> list[bool]:
    plant = simulated_plant(load_config(config))
    out = []
    for k, (row, push) in enumerate(zip(X, pushes, strict=True)):
        th, thd = plant.mid_stance(row[0])
        out.append(plant.step(th, thd, row[1], row[2], push=push, carry=plant.first_carry(first + k)).ok)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", required=True)
    ap.add_argument("--model", required=True, help="the fitted model file (deadbeat fit / run)")
    ap.add_argument("--sigma", type=float, default=16.0, help="std of the pushes (N s)")
    ap.add_argument("--rows", type=int, default=4096)
    ap.add_argument("--step-time", type=float, default=0.668, help="pushes fall uniformly in [0, this) s")
    ap.add_argument("--seed", type=int, default=12345)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", required=True, help="the model file to write")
    a = ap.parse_args()
    meta = start("push_aware_classifier.py")
    cfg = load_config(a.config)
    payload = read_model_file(a.model)
    box = Box(low=payload["box_low"], high=payload["box_high"])
    rng = np.random.default_rng(a.seed)
    X = box.low + rng.random((a.rows, 3)) * (box.high - box.low)
    pushes = DISTURBANCES["push"](cfg.robustness, a.sigma, rng, a.rows, a.step_time).pushes
    t0 = time.perf_counter()
    parts = np.array_split(np.arange(a.rows), 4 * a.jobs)
    walked = np.concatenate([np.asarray(w, dtype=bool) for w in Parallel(n_jobs=a.jobs)(
        delayed(_walked)(a.config, X[p], pushes[p], int(p[0])) for p in parts)])
    payload["valid_classifier"] = ValidRegionClassifier(box, seed=0).fit(X, walked)
    write_model_file(a.out, payload)
    seconds = time.perf_counter() - t0
    print(f"{walked.mean():.1%} of {a.rows} pushed steps walked ({seconds:.0f} s); wrote {a.out}")
    update_results(RESULTS, "push_aware_classifier", {
        "config": a.config, "model": a.model, "sigma": a.sigma, "rows": a.rows,
        "walked": float(walked.mean()), "out": a.out, "machine": finish(meta)})


if __name__ == "__main__":
    main()
