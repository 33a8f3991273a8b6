"""The compiled simulator against the reference one on the whole 891-point grid (paper 4.2).

    python bench/grid_agreement.py                 # both tracking models, 2 processes
    python bench/grid_agreement.py --tracking ideal --jobs 1
    python bench/grid_agreement.py --tracking computed-torque-rest   # references from rest

For each tracking model: failure codes equal on how many of the 891 rows, and the largest
difference of the next mid-stance speed, step time and step length where both walk. The tests keep
every 7th row under ideal tracking and every 23rd under computed-torque with references from rest
(``computed-torque-rest``: ``control.reference_start: rest``; tests/sim/test_fast.py); this is the
whole grid. Writes the key "grid_agreement" of bench/results.json.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from common import RESULTS, finish, now, start, update_results
from joblib import Parallel, delayed

from deadbeat_cli.config import Config, replace
from deadbeat_cli.learn.designs import make_design
from deadbeat_cli.sim.build import build
from deadbeat_cli.sim.plant import make_plant

#: --tracking name -> config changes
TRACKINGS = {"ideal": {"control.tracking": "ideal"},
             "computed-torque": {"control.tracking": "computed-torque"},
             "computed-torque-rest": {"control.tracking": "computed-torque",
                                      "control.reference_start": "rest"}}


def _reference_rows(cfg: Config, rows: np.ndarray) -> np.ndarray:
    bp, st = build(replace(cfg, **{"simulation.simulator": "reference"}))
    v = make_plant(bp, st).evaluate(rows)
    return np.column_stack([v.failure, v.next_speed, v.step_time, v.step_length])


def compare(cfg: Config, jobs: int) -> dict:
    bp, st = build(cfg)
    x = make_design(cfg.sample)  # the paper's grid
    t = time.perf_counter()
    parts = Parallel(n_jobs=jobs)(delayed(_reference_rows)(cfg, c) for c in np.array_split(x, 16))
    ref = np.concatenate(parts)
    t_ref = time.perf_counter() - t
    got = make_plant(bp, st).evaluate(x)
    same = got.failure == ref[:, 0].astype(int)
    ok = same & (got.failure == 0)
    diff = {name: float(np.max(np.abs(col[ok] - ref[ok, k]))) if ok.any() else None
            for k, (name, col) in enumerate([("next_speed", got.next_speed), ("step_time", got.step_time),
                                             ("step_length", got.step_length)], start=1)}
    return {"rows": len(x), "failure_codes_equal": int(same.sum()), "valid": int(ok.sum()),
            "max_abs_diff": diff, "reference_wall_seconds": t_ref}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tracking", nargs="+", default=["ideal", "computed-torque"],
                    choices=list(TRACKINGS))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--results", default=str(RESULTS))
    args = ap.parse_args()
    machine = start("grid_agreement.py")
    out: dict = {}
    for tracking in args.tracking:
        res = compare(replace(Config(), **TRACKINGS[tracking]), args.jobs)
        out[tracking] = res
        d = res["max_abs_diff"]
        print(f"[{tracking}] failure codes equal on {res['failure_codes_equal']}/{res['rows']} rows, "
              f"{res['valid']} valid; max |d next speed| {d['next_speed']:.1e} rad/s, step time "
              f"{d['step_time']:.1e} s, step length {d['step_length']:.1e} m "
              f"(reference: {res['reference_wall_seconds']:.0f} s wall)", flush=True)
    machine = finish(machine)
    out.update(machine=machine, date=now())
    update_results(args.results, "grid_agreement", out)


if __name__ == "__main__":
    main()
