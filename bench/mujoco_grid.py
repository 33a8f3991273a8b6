"""MuJoCo against the compiled computed-torque plant on the whole 891-point grid (paper 4.2).

    python bench/mujoco_grid.py            # 2 processes
    python bench/mujoco_grid.py --jobs 1
    python bench/mujoco_grid.py --config configs/robust.yaml   # another config's swing and grid
    python bench/mujoco_grid.py --sweep    # the contact settings of docs/mujoco.md, one grid each

Both plants under ``control.tracking: computed-torque`` (the paper's config, or ``--config``'s with
``controller.sections: null``), on the config's box at its ``grid_step`` whatever its sample design
(891 rows for the paper's): on how many rows the failure names are equal (and a table of the
disagreements by pair of names), and on the rows valid on both, how many next mid-stance speeds
agree within 1 % (with the mean and worst relative difference). Writes the key "mujoco_grid" of
bench/results.json for the paper's config, "mujoco_grid_<config stem>" for another (e.g.
mujoco_grid_robust). ``--sweep``
runs the grid once per contact setting of ``SWEEP`` (MuJoCo's ``solref`` and ``impratio``) with
the gait-point step's next speed beside it, into "mujoco_contact_sweep". ``--friction MU`` puts the
same Coulomb friction on both plants (the compiled plant's cone, MuJoCo's floor; key suffix
``_friction<MU>``); with it, ``--max-slip M`` lets the compiled plant's stance foot slide
(``simulation.max_slip``, the rigid plant's sliding mode) and sets MuJoCo's ``mujoco.max_slip`` to
the same M (key suffix ``_slide<M>``). A config for MuJoCo or with a ``hardware:`` layer
(``configs/hardware.yaml``) is compared as its plants: the compiled plant from it, its hardware
ideal on both.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import time
from pathlib import Path

import numpy as np
from common import RESULTS, finish, print_table, start, update_results
from joblib import Parallel, delayed

from deadbeat_cli.config import Config, HardwareConfig, load_config, replace
from deadbeat_cli.learn.designs import make_design
from deadbeat_cli.sim.build import build
from deadbeat_cli.sim.plant import make_plant
from deadbeat_cli.sim.step import FAILURE_NAMES

CT = {"control.tracking": "computed-torque"}
#: (solref time constant s, damping ratio, impratio): from the prototype's contact to the default
SWEEP = ((0.002, 1.0, 1.0), (0.002, 1.0, 10.0), (0.002, 2.0, 10.0), (0.0015, 2.0, 10.0),
         (0.001, 2.0, 1.0), (0.001, 2.0, 10.0), (0.001, 3.0, 10.0))
GAIT_POINT = (-1.1148, 0.375, 0.18)


def _rows(cfg: Config, rows: np.ndarray) -> np.ndarray:
    v = make_plant(*build(cfg)).evaluate(rows)
    return np.column_stack([v.failure, v.next_speed])


def compare(jobs: int, base: Config | None = None, friction: float | None = None,
            max_slip: float | None = None) -> dict:
    """The grid on both plants; ``friction``: the same Coulomb friction on both (the compiled plant's
    cone ``simulation.friction``, MuJoCo's floor ``mujoco.friction``); ``max_slip``: the compiled
    plant's foot slides on that cone, both plants failing a slide past it (m)."""
    base = Config() if base is None else base
    if base.controller.sections is not None or base.controller.rescue.sections is not None:
        base = replace(base, **{"controller.sections": None, "controller.rescue.sections": None})
    if base.simulation.simulator != "fast" or not base.hardware.ideal:  # e.g. configs/hardware.yaml:
        # the plants compared, not the sensors (the rigid plant has no hardware layer)
        base = replace(dataclasses.replace(base, hardware=HardwareConfig()),
                       **{"simulation.simulator": "fast"})
    cone = {} if friction is None else {"simulation.friction": friction}
    floor = {} if friction is None else {"mujoco.friction": friction}
    if max_slip is not None:
        cone["simulation.max_slip"] = max_slip
        floor["mujoco.max_slip"] = max_slip
    compiled = replace(base, **CT, **cone)
    mj = replace(base, **CT, **floor, **{"simulation.simulator": "mujoco"})
    x = make_design(replace(compiled, **{"sample.design": "grid"}).sample)  # the box on its grid_step
    t = time.perf_counter()
    got = np.concatenate(Parallel(n_jobs=jobs)(delayed(_rows)(mj, c) for c in np.array_split(x, 16)))
    t_mj = time.perf_counter() - t
    if max_slip is None:
        ref = _rows(compiled, x)
    else:  # the sliding foot's plant integrates all of eq. 2: slower, in parallel
        ref = np.concatenate(Parallel(n_jobs=jobs)(delayed(_rows)(compiled, c) for c in np.array_split(x, 8)))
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


def sweep(jobs: int) -> list[dict]:
    """The grid and the gait-point step under each contact setting of ``SWEEP``."""
    out = []
    ref = _rows(replace(Config(), **CT), np.array([GAIT_POINT]))[0, 1]
    for tc, zeta, ir in SWEEP:
        base = replace(Config(), **{"mujoco.solref": (tc, zeta), "mujoco.impratio": ir})
        res = compare(jobs, base)
        gp = _rows(replace(base, **CT, **{"simulation.simulator": "mujoco"}), np.array([GAIT_POINT]))[0, 1]
        out.append({"solref": [tc, zeta], "impratio": ir, "gait_point_rel_diff": float(gp / ref - 1.0),
                    **res})
        print(f"solref ({tc}, {zeta}), impratio {ir}: names {100 * res['names_equal_fraction']:.1f} %, "
              f"within 1 % {100 * (res['within_1pct_fraction'] or 0):.1f} %, gait point "
              f"{100 * (gp / ref - 1.0):+.2f} %", flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--config", type=Path, default=None,
                    help="config file for both plants (default: the paper's); key mujoco_grid_<stem>")
    ap.add_argument("--results", default=str(RESULTS))
    ap.add_argument("--sweep", action="store_true", help="one grid per contact setting of SWEEP")
    ap.add_argument("--friction", type=float, default=None,
                    help="the same friction on both plants (the compiled plant's cone, MuJoCo's floor)")
    ap.add_argument("--max-slip", type=float, default=None,
                    help="with --friction: the compiled plant's foot slides on the cone; the slide both "
                         "plants allow (m)")
    args = ap.parse_args()
    if args.sweep:
        machine = start("mujoco_grid.py --sweep")
        rows = sweep(args.jobs)
        print_table(["solref", "impratio", "names equal", "next speed within 1 %", "gait-point step",
                     "disagreements"],
                    [[f"({r['solref'][0]:g}, {r['solref'][1]:g})", f"{r['impratio']:g}",
                      f"{100 * r['names_equal_fraction']:.1f} %",
                      f"{100 * (r['within_1pct_fraction'] or 0):.1f} %",
                      f"{100 * r['gait_point_rel_diff']:+.2f} %",
                      ", ".join(f"{k} {n}" for k, n in r["disagreements"].items())] for r in rows])
        update_results(args.results, "mujoco_contact_sweep", {"rows": rows, "machine": finish(machine)})
        return
    key = "mujoco_grid" if args.config is None else f"mujoco_grid_{args.config.stem}"
    if args.max_slip is not None and args.friction is None:
        ap.error("--max-slip needs --friction (the cone the foot slides on)")
    key += "" if args.friction is None else f"_friction{args.friction:g}"
    key += "" if args.max_slip is None else f"_slide{args.max_slip:g}"
    machine = start("mujoco_grid.py")
    res = compare(args.jobs, None if args.config is None else load_config(args.config), args.friction,
                  args.max_slip)
    print_table(["rows", "names equal", "valid (compiled / MuJoCo / both)", "next speed within 1 %",
                 "mean / worst rel. diff"],
                [[res["rows"], f"{res['names_equal']} ({100 * res['names_equal_fraction']:.1f} %)",
                  f"{res['valid_compiled']} / {res['valid_mujoco']} / {res['valid_both']}",
                  f"{res['within_1pct']} ({100 * (res['within_1pct_fraction'] or 0):.1f} %)",
                  f"{100 * (res['mean_rel_diff'] or 0):.2f} % / {100 * (res['max_rel_diff'] or 0):.2f} %"]])
    print("compiled -> MuJoCo where the names differ:", res["disagreements"])
    extra = {} if args.config is None else {"config": str(args.config)}
    extra.update({} if args.friction is None else {"friction": args.friction})
    extra.update({} if args.max_slip is None else {"max_slip": args.max_slip})
    update_results(args.results, key, {**res, **extra, "machine": finish(machine)})


if __name__ == "__main__":
    main()
