"""MuJoCo against the compiled computed-torque plant on the whole 891-point grid (paper 4.2).

    python bench/mujoco_grid.py            # 2 processes
    python bench/mujoco_grid.py --jobs 1
    python bench/mujoco_grid.py --config configs/robust.yaml   # another config's swing and grid

Both plants under ``control.tracking: computed-torque`` (the paper's config, or ``--config``'s with
``controller.sections: null``): failure names equal on how many rows of the config's sample grid
(``make_design(cfg.sample)``, 891 for the paper's) (and a table of the disagreements by pair of
names), and on the rows valid on both, how many next mid-stance speeds agree within 1 % (with the
mean and worst relative difference). Writes the key "mujoco_grid" of bench/results.json for the
paper's config, "mujoco_grid_<config stem>" for another (e.g. mujoco_grid_robust).
"""

from __future__ import annotations

import argparse
import collections
import time
from pathlib import Path

import numpy as np
from common import RESULTS, finish, print_table, start, update_results
from joblib import Parallel, delayed

from deadbeat_cli.config import Config, load_config, replace
from deadbeat_cli.learn.designs import make_design
from deadbeat_cli.sim.build import build
from deadbeat_cli.sim.plant import make_plant
from deadbeat_cli.sim.step import FAILURE_NAMES

CT = {"control.tracking": "computed-torque"}


def _rows(cfg: Config, rows: np.ndarray) -> np.ndarray:
    v = make_plant(*build(cfg)).evaluate(rows)
    return np.column_stack([v.failure, v.next_speed])


def compare(jobs: int, base: Config | None = None) -> dict:
    base = Config() if base is None else base
    if base.controller.sections is not None:
        base = replace(base, **{"controller.sections": None})
    compiled = replace(base, **CT)
    mj = replace(base, **CT, **{"simulation.simulator": "mujoco"})
    x = make_design(compiled.sample)
    t = time.perf_counter()
    got = np.concatenate(Parallel(n_jobs=jobs)(delayed(_rows)(mj, c) for c in np.array_split(x, 16)))
    t_mj = time.perf_counter() - t
    ref = _rows(compiled, x)
    f_mj, f_ct = got[:, 0].astype(int), ref[:, 0].astype(int)
    same = f_mj == f_ct
    both = (f_mj == 0) & (f_ct == 0)
    rel = np.abs(got[both, 1] / ref[both, 1] - 1.0)
    pairs = collections.Counter((FAILURE_NAMES[a], FAILURE_NAMES[b]) for a, b in zip(f_ct[~same], f_mj[~same],
                                                                                        strict=True))
    return {"rows": len(x), "names_equal": int(same.sum()), "names_equal_fraction": float(same.mean()),
            "valid_compiled": int((f_ct == 0).sum()), "valid_mujoco": int((f_mj == 0).sum()),
            "valid_both": int(both.sum()), "within_1pct": int((rel <= 0.01).sum()),
            "within_1pct_fraction": float((rel <= 0.01).mean()) if rel.size else None,
            "mean_rel_diff": float(rel.mean()) if rel.size else None,
            "max_rel_diff": float(rel.max()) if rel.size else None,
            "disagreements": {f"{a} -> {b}": n for (a, b), n in pairs.most_common()},
            "mujoco_wall_seconds": t_mj}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--config", type=Path, default=None,
                    help="config file for both plants (default: the paper's); key mujoco_grid_<stem>")
    ap.add_argument("--results", default=str(RESULTS))
    args = ap.parse_args()
    key = "mujoco_grid" if args.config is None else f"mujoco_grid_{args.config.stem}"
    machine = start("mujoco_grid.py")
    res = compare(args.jobs, None if args.config is None else load_config(args.config))
    print_table(["rows", "names equal", "valid (compiled / MuJoCo / both)", "next speed within 1 %",
                 "mean / worst rel. diff"],
                [[res["rows"], f"{res['names_equal']} ({100 * res['names_equal_fraction']:.1f} %)",
                  f"{res['valid_compiled']} / {res['valid_mujoco']} / {res['valid_both']}",
                  f"{res['within_1pct']} ({100 * (res['within_1pct_fraction'] or 0):.1f} %)",
                  f"{100 * (res['mean_rel_diff'] or 0):.2f} % / {100 * (res['max_rel_diff'] or 0):.2f} %"]])
    print("compiled -> MuJoCo where the names differ:", res["disagreements"])
    extra = {} if args.config is None else {"config": str(args.config)}
    update_results(args.results, key, {**res, **extra, "machine": finish(machine)})


if __name__ == "__main__":
    main()
