"""Benchmark one step of the compiled plant under a robot's hardware against the closed-form compiled
step and MuJoCo's step under the same hardware, in the same run; and how close the held-torque loop
comes to the closed form as its clock gets fast.

    python bench/hardware_step.py                  # 20 repeats at the gait point
    python bench/hardware_step.py --repeats 5 --results bench/results.json

Plants (each from the 1-D map's mid-stance state at its config's gait, after a warm-up call):
``closed form``: configs/hardware-compiled.yaml with ideal hardware and the pinned foot (eq. 8, the
tracking error in closed form); ``compiled, sliding foot``: ideal hardware, the foot sliding on the
cone (``simulation.max_slip``: the same loop as the next, under exact sensing); ``compiled +
hardware``: configs/hardware-compiled.yaml as shipped (all of eq. 2 by RK4 at 0.25 ms under the
motors' held torques, its foot sliding, ``sim.fast.hwloop``); ``MuJoCo + hardware``:
configs/hardware.yaml as shipped (MuJoCo's contact at 0.25 ms). Median wall and process CPU time
per step and the ratios to the closed form. Then the convergence check: paper.yaml under computed
torque, the layer on with every item ideal, at loop rates of 4, 20 and 100 kHz: the next speed's
relative difference from the closed form (first order in the tick: about 5x closer per 5x rate).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from common import ROOT, finish, print_table, start, update_results

from deadbeat_cli.config import load_config, replace
from deadbeat_cli.sim.build import build, simulated_plant
from deadbeat_cli.sim.fast import CompiledPlant

SPEED = -1.0837  # configs/hardware-compiled.yaml's gait (deadbeat run)


def _time(plant, cfg, repeats: int) -> tuple[float, float, float]:
    """Median wall and CPU seconds of one step from the gait state, and its next speed."""
    th, thd = plant.mid_stance(SPEED)
    a, p = cfg.nominal.foot_placement, cfg.nominal.push_off
    r = plant.step(th, thd, a, p)  # warm-up (compile or load the cache)
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        r = plant.step(th, thd, a, p)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return float(np.median(wall)), float(np.median(cpu)), float(r.thd[1]) if r.ok else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--results", default=None, help="JSON file to write the key 'hardware_step' of")
    args = ap.parse_args()
    machine = start("hardware_step.py")
    compiled = load_config(ROOT / "configs" / "hardware-compiled.yaml")
    ideal = replace(compiled, **{"hardware.control_rate": None, "hardware.latency": 0.0,
                                 "hardware.encoder_resolution": 0.0, "hardware.encoder_noise": 0.0,
                                 "hardware.imu_noise": 0.0, "hardware.gyro_noise": 0.0,
                                 "hardware.gyro_bias_drift": 0.0, "hardware.torque_limit": None,
                                 "hardware.motor_time_constant": 0.0})
    assert ideal.hardware.ideal
    plants = {"closed form": replace(ideal, **{"simulation.max_slip": None}), "compiled, sliding foot": ideal,
              "compiled + hardware": compiled}
    try:
        import mujoco  # noqa: F401, PLC0415

        plants["MuJoCo + hardware"] = load_config(ROOT / "configs" / "hardware.yaml")
    except ImportError:
        print("mujoco is not installed: its row is left out")
    times = {name: _time(simulated_plant(cfg), cfg, args.repeats) for name, cfg in plants.items()}
    base = times["closed form"][0]
    rows = [[name, f"{1e3 * w:.2f}", f"{1e3 * c:.2f}", f"{w / base:.0f}", f"{v:.5f}"]
            for name, (w, c, v) in times.items()]
    print_table(["plant", "wall ms", "cpu ms", "x closed form", "next speed"], rows,
                title=f"median time of one step from the gait state, {args.repeats} repeats")
    paper = replace(load_config(ROOT / "configs" / "paper.yaml"), **{"control.tracking": "computed-torque"})
    bp, st = build(paper)
    closed = CompiledPlant.of(bp, st)
    th, thd = closed.mid_stance(-1.09)
    a, p = paper.nominal.foot_placement, paper.nominal.push_off
    v0 = closed.step(th, thd, a, p).thd[1]
    conv = []
    for rate in (4_000.0, 20_000.0, 100_000.0):
        cfg = replace(paper, **{"mujoco.timestep": 1 / rate, "mujoco.control_rate": rate,
                                "hardware.torque_limit": [1e9, 1e9]})  # the layer on, every item ideal
        r = simulated_plant(cfg).step(th, thd, a, p)
        conv.append({"rate_hz": rate, "next_speed": float(r.thd[1]), "rel": float(abs(r.thd[1] / v0 - 1))})
    print_table(["loop rate Hz", "next speed", "|rel. difference| from the closed form"],
                [[f"{c['rate_hz']:,.0f}", f"{c['next_speed']:.7f}", f"{c['rel']:.2e}"] for c in conv],
                title=f"held torques against the closed form (paper.yaml, computed torque: {v0:.7f})")
    if args.results:
        update_results(args.results, "hardware_step", {
            "machine": finish(machine), "repeats": args.repeats,
            "per_step": {k: {"wall_ms": 1e3 * w, "cpu_ms": 1e3 * c, "next_speed": v}
                         for k, (w, c, v) in times.items()},
            "convergence": conv})


if __name__ == "__main__":
    main()
