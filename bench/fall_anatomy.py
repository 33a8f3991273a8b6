"""Why each walk of a robustness study fell: its falls stepped again, on the study's own plant.

    python bench/fall_anatomy.py --config configs/hardware.yaml --study artifacts/hardware/robustness
    python bench/fall_anatomy.py --config C --study DIR --controller robust --disturbance push --jobs 2

For each fall of ``--controller`` under ``--disturbance`` in the study's CSV, the walk is walked
again (the study's draws and sensor-noise stream: ``robustness.walks.walk_rng`` and ``walk_stream``,
the controller rebuilt per walk as the study does) to the step it fell on, and that step is stepped
again from the same state and the same carried sensing and actuation (``StepResult.carry``):

- as walked: the fall must come back (else the replay is not the study's, and the script stops);
- without its push: where the step then walks, the **push within the step** ended the walk;
  where it still fails, the **start** did (the state a decision could not walk from: an earlier
  push, a decision of the step before);
- over a grid of controls (the fit's box: ``--placements`` foot placements by ``--push-offs``
  push-offs), with and without its push: how many of them walk. A fall at the start where some
  controls walk is one the decision missed; one where none walk is past the swing's reach.

Prints a row per fall and the counts per class; writes ``fall_anatomy`` (``--key``) of
bench/results.json. A study's CSVs list each fall's push (``fall_push``, N s, and
``fall_push_time``, s after mid-stance) and the one before it; this script says what they did.
"""

from __future__ import annotations

import argparse
import collections
import csv
import functools
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from common import RESULTS, ROOT, finish, print_table, start, update_results

from deadbeat_cli.config import load_config
from deadbeat_cli.robot import resolve
from deadbeat_cli.robustness import study as S
from deadbeat_cli.robustness.walks import DISTURBANCES, magnitudes, plant_for, walk_rng, walk_stream
from deadbeat_cli.scenarios.loop import closed_loop
from deadbeat_cli.sim.step import FAILURE_NAMES


class _Recorded:
    """The study's plant, its last ``step`` call kept (the state, controls and carried layer)."""

    def __init__(self, plant):
        self.plant, self.last = plant, None

    def __getattr__(self, name):
        return getattr(self.plant, name)

    def step(self, *args, **kw):
        self.last = (args, kw)
        return self.plant.step(*args, **kw)


@functools.lru_cache(maxsize=1)
def _study(config: str, model: str) -> S.Study:
    cfg = resolve(load_config(config))
    ref, step_time, length, energy = S.periodic_gait(cfg)
    return S.Study(cfg, str(Path(model).resolve()), ref, step_time, length, energy)


def one_fall(args: tuple) -> dict:
    """Walk one walk again to its fall and step the fatal step again (see the module's docstring)."""
    config, model, controller, disturbance, index, w, steps, n_steps, placements, push_offs = args
    study = _study(config, model)
    s, plant, plant_bp = S._setting(study)
    rc = study.cfg.robustness
    m = magnitudes(study.cfg, disturbance)[index]
    ctrl = S._controller(study, controller)
    d = DISTURBANCES[disturbance](rc, m, walk_rng(rc.seed, disturbance, index, w), n_steps,
                                  getattr(ctrl, "step_time", study.step_time))
    rec = _Recorded(plant_for(plant, plant_bp, s.st, s.bp, d.scales))
    t0 = time.perf_counter()
    last = None
    for last in closed_loop(rec, ctrl, study.reference, [study.reference] * n_steps, noise=d.noise,
                            pushes=d.pushes, stream=walk_stream(rc.seed, disturbance, index, w)):
        if not last.ok:
            break
    assert last is not None and not last.ok and last.index + 1 == steps, \
        f"walk {w}: the replay fell at step {None if last is None else last.index + 1}, the study at {steps}"
    (th, thd, a, p), kw = rec.last
    calm = {k: v for k, v in kw.items() if k != "push"}

    def fails(fp: float, po: float, pushed: bool) -> int:
        return int(rec.plant.step(th, thd, fp, po, **(kw if pushed else calm)).failure)

    again = fails(a, p, True)
    without = fails(a, p, False)
    lo, hi = s.model.box.low, s.model.box.high
    grid = [(float(x), float(y)) for x in np.linspace(lo[1], hi[1], placements)
            for y in np.linspace(lo[2], hi[2], push_offs)]
    walk_with = sum(fails(x, y, True) == 0 for x, y in grid)
    walk_without = sum(fails(x, y, False) == 0 for x, y in grid)
    push = kw.get("push")
    return {"walk": w, "step": steps, "failure": FAILURE_NAMES[int(last.result.failure)],
            "again": FAILURE_NAMES[again], "without_push": FAILURE_NAMES[without],
            "speed": float(thd[1]), "foot_placement": float(a), "push_off": float(p),
            "push": None if push is None else float(push[0]),
            "push_time": None if push is None else float(push[2]),
            "previous_push": float(d.pushes[steps - 2, 0]) if steps >= 2 else None,
            "previous_push_time": float(d.pushes[steps - 2, 2]) if steps >= 2 else None,
            "grid": len(grid), "grid_walks_with_push": walk_with, "grid_walks_without_push": walk_without,
            "seconds": time.perf_counter() - t0}


def kind(r: dict) -> str:
    if r["without_push"] == "ok":
        return "the push within the step"
    return "the start, some controls walk" if r["grid_walks_without_push"] else "the start, no control walks"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", required=True)
    ap.add_argument("--study", required=True, help="the study's folder (OUT/robustness)")
    ap.add_argument("--model", default=None, help="the model file (default: the study's summary.json)")
    ap.add_argument("--controller", default="robust")
    ap.add_argument("--disturbance", default="push")
    ap.add_argument("--placements", type=int, default=13)
    ap.add_argument("--push-offs", type=int, default=5)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--key", default="fall_anatomy")
    a = ap.parse_args()
    meta = start("fall_anatomy.py")
    folder = Path(a.study)
    if not (folder / "summary.json").is_file() or not (folder / f"{a.disturbance}.csv").is_file():
        raise SystemExit(f"error: --study {folder}: no summary.json and {a.disturbance}.csv there "
                         "(the folder of a finished study, OUT/robustness)")
    summary = json.loads((folder / "summary.json").read_text())
    model = a.model or summary["model"]
    cfg = resolve(load_config(a.config))
    mags = list(magnitudes(cfg, a.disturbance))
    with open(folder / f"{a.disturbance}.csv") as f:
        walked = [r for r in csv.DictReader(f) if r["controller"] == a.controller]
    if not walked:
        raise SystemExit(f"error: --controller {a.controller}: the study walked none "
                         f"(robustness.controllers: {', '.join(summary['controllers'])})")
    rows = [r for r in walked if r["failed"] == "1"]
    tasks = [(a.config, model, a.controller, a.disturbance, mags.index(float(r["magnitude"])), int(r["walk"]),
              int(r["steps"]), int(summary["max_steps"]), a.placements, a.push_offs) for r in rows]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(a.jobs) as ex:
        falls = list(ex.map(one_fall, tasks))
    for r, row in zip(falls, rows, strict=True):
        r["magnitude"] = float(row["magnitude"])
        assert r["again"] == r["failure"], \
            f"walk {r['walk']}: stepped again it is {r['again']}, not {r['failure']}"

    def push_s(x, t):
        return "-" if x is None else f"{x:+.1f} at {t:.2f} s"

    print_table(["magnitude", "walk", "step", "failure", "speed", "controls", "its push", "the push before",
                 "without its push", f"controls walking (of {a.placements * a.push_offs}) with / without it"],
                [[f"{r['magnitude']:g}", r["walk"], r["step"], r["failure"], f"{r['speed']:+.3f}",
                  f"{r['foot_placement']:.3f} / {r['push_off']:.3f}", push_s(r["push"], r["push_time"]),
                  push_s(r["previous_push"], r["previous_push_time"]), r["without_push"],
                  f"{r['grid_walks_with_push']} / {r['grid_walks_without_push']}"] for r in falls],
                title=f"{a.controller}'s falls under {a.disturbance}, {summary['plant']['name']} "
                      f"({summary['plant'].get('floor', '')}), seed {cfg.robustness.seed}")
    counts = collections.Counter((r["magnitude"], kind(r), r["failure"]) for r in falls)
    print_table(["magnitude", "what ended the walk", "failure", "falls"],
                [[f"{m:g}", k, f, n] for (m, k, f), n in sorted(counts.items())])
    wall = time.perf_counter() - t0
    print(f"{len(falls)} falls stepped again in {wall:.0f} s")
    update_results(RESULTS, a.key, {
        "config": os.path.relpath(a.config, ROOT), "study": str(folder), "controller": a.controller,
        "disturbance": a.disturbance, "seed": cfg.robustness.seed, "plant": summary["plant"],
        "falls": falls, "wall_seconds": wall, "machine": finish(meta)})


if __name__ == "__main__":
    main()
