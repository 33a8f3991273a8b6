"""Benchmark one MuJoCo step against one compiled computed-torque step, in the same run.

    python bench/mujoco_step.py              # 30 repeats at the gait point and at 20 box inputs
    python bench/mujoco_step.py --repeats 10

Both plants step from the 1-D map's mid-stance state under ``control.tracking: computed-torque``
(paper config otherwise): ``sim.mujoco.MujocoPlant.step`` (MuJoCo's contact, the compiled controller
at every 0.25 ms timestep) and the compiled plant's ``step`` (``simulation.simulator: fast``), both
after a warm-up call. Median wall and process CPU times per step, and their ratio; the next speeds
side by side. Then a walk of ``--walk`` steps at the gait point's controls with MuJoCo's state carried
over from step to step: where it settles and its step-to-step jitter (the largest change of the
next speed between consecutive steps over the walk's second half). With ``--results PATH`` the
numbers are also written under the key "mujoco_step" of that JSON file (e.g. bench/results.json;
read-modify-write under a lock, other keys kept).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from common import finish, print_table, start, update_results

from deadbeat_cli.config import Config, MujocoConfig, replace
from deadbeat_cli.sim.build import build
from deadbeat_cli.sim.mujoco.plant import MujocoPlant
from deadbeat_cli.sim.plant import make_plant

GAIT = (-1.1148, 0.375, 0.18)


def _time(plant, inputs: np.ndarray, repeats: int) -> tuple[float, float, np.ndarray]:
    """Median wall and CPU seconds of one step over ``repeats`` passes through ``inputs``."""
    states = [plant.mid_stance(s) for s in inputs[:, 0]]
    plant.step(*states[0], *inputs[0, 1:])  # warm-up (compile or load the cache)
    wall, cpu, speeds = [], [], np.empty(len(inputs))
    for _ in range(repeats):
        for i, ((th, thd), (_, a, p)) in enumerate(zip(states, inputs, strict=True)):
            t0, c0 = time.perf_counter(), time.process_time()
            r = plant.step(th, thd, a, p)
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
            speeds[i] = r.next_speed
    return float(np.median(wall)), float(np.median(cpu)), speeds


def nominal_walk(plant: MujocoPlant, steps: int) -> dict:
    """``steps`` steps at the gait point's controls, each from the last one's full mid-stance state."""
    th, thd = plant.mid_stance(GAIT[0])
    speeds = []
    for _ in range(steps):
        r = plant.step(th, thd, *GAIT[1:])
        if not r.ok:
            return {"steps": len(speeds), "failure": r.status, "speeds": speeds}
        th, thd = r.th, r.thd
        speeds.append(float(r.next_speed))
    half = np.asarray(speeds[steps // 2:])
    jitter = float(np.max(np.abs(np.diff(half))))
    return {"steps": steps, "failure": None, "settles_at": speeds[-1], "jitter": jitter,
            "jitter_rel": jitter / abs(speeds[-1]), "speeds": speeds}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--n", type=int, default=20, help="random inputs from the sampling box")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--walk", type=int, default=40, help="steps of the carried-over nominal walk")
    ap.add_argument("--results", default=None, help="JSON file to write the key 'mujoco_step' of")
    args = ap.parse_args()
    machine = start("mujoco_step.py")
    cfg = replace(Config(), **{"control.tracking": "computed-torque", "simulation.simulator": "fast"})
    bp, st = build(cfg)
    rng = np.random.default_rng(args.seed)
    box = np.c_[rng.uniform(-1.5, -0.7, args.n), rng.uniform(0.2, 0.6, args.n), rng.uniform(0, 1, args.n)]
    sets = {"gait point": np.array([GAIT]), "box": box}
    t0 = time.perf_counter()
    mj = MujocoPlant(bp, st, MujocoConfig())
    mj.step(*mj.mid_stance(GAIT[0]), *GAIT[1:])
    first = time.perf_counter() - t0
    fast = make_plant(bp, st, metrics=True)
    rows, out = [], {}
    for name, x in sets.items():
        wm, cm, ym = _time(mj, x, args.repeats)
        wf, cf, yf = _time(fast, x, args.repeats)
        both = np.isfinite(ym) & np.isfinite(yf)
        rel = float(np.max(np.abs(ym[both] / yf[both] - 1))) if both.any() else float("nan")
        rows.append([name, len(x), f"{1e3 * wm:.2f}", f"{1e3 * wf:.3f}", f"{wm / wf:.0f}",
                     f"{1e3 * cm:.2f}", f"{1e3 * cf:.3f}", f"{int(both.sum())}", f"{100 * rel:.3f}"])
        out[name] = {"inputs": len(x), "mujoco_wall_ms": 1e3 * wm, "compiled_wall_ms": 1e3 * wf,
                     "ratio_wall": wm / wf, "mujoco_cpu_ms": 1e3 * cm, "compiled_cpu_ms": 1e3 * cf,
                     "valid_both": int(both.sum()), "max_rel_next_speed": rel,
                     "mujoco_next_speed": ym.tolist(), "compiled_next_speed": yf.tolist()}
    print_table(["inputs", "n", "MuJoCo ms", "compiled ms", "ratio", "MuJoCo cpu ms", "compiled cpu ms",
                 "valid both", "max |dv|/v %"], rows,
                title=f"median time of one step, {args.repeats} repeats (MuJoCo timestep "
                      f"{mj.mujoco.timestep * 1e3:g} ms; first MuJoCo step in this process "
                      f"{first:.2f} s with the plant's construction)")
    walk = nominal_walk(mj, args.walk)
    if walk["failure"] is None:
        print(f"nominal walk, state carried over: {walk['steps']} steps ok, settles at "
              f"{walk['settles_at']:.5f} rad/s, step-to-step jitter {walk['jitter']:.2e} rad/s "
              f"({100 * walk['jitter_rel']:.4f} %)")
    else:
        print(f"nominal walk: {walk['failure']} at step {walk['steps'] + 1}")
    if args.results:
        update_results(args.results, "mujoco_step", {"machine": finish(machine), "repeats": args.repeats,
                                                     "first_step_s": first, "results": out,
                                                     "nominal_walk": walk})


if __name__ == "__main__":
    main()
