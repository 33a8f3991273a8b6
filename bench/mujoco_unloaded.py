"""What MuJoCo's mark of an unloaded stance foot carries: its contact's normal force at a given depth.

    python bench/mujoco_unloaded.py
    python bench/mujoco_unloaded.py --config configs/robust.yaml --results bench/results.json

MuJoCo's plant named a slide ``flight`` where the stance foot slid mostly while pressed less than
``UNLOADED`` (10 um) into the floor, until it named slides by the load its touch
sensors read (``bench/mujoco_hops.py``, docs/mujoco.md). This places the config's
robot (its hardware ideal) in the 1-D map's mid-stance state at the gait speed, at rest, the motors
off, with the stance sphere a depth into the floor, runs ``mj_forward`` and prints the contact's
normal force (``mj_contactForce``) against the robot's weight, for depths from 2 um to 0.5 mm. It
is the soft contact's instantaneous force (the robot held by it against gravity), the load a foot
at that depth carries (docs/friction.md, "A foot that slides").
"""

from __future__ import annotations

import argparse
import dataclasses

import mujoco
import numpy as np
from common import ROOT, finish, print_table, start, update_results

from deadbeat_cli.config import HardwareConfig, load_config
from deadbeat_cli.sim.build import build
from deadbeat_cli.sim.mujoco.loop import place
from deadbeat_cli.sim.plant import make_plant

#: the depth MuJoCo's slide rule once read as unloaded (m; a loaded foot sinks 0.1-0.7 mm)
UNLOADED = 1e-5
DEPTHS = (2e-6, 5e-6, 1e-5, 2e-5, 5e-5, 1e-4, 2e-4, 5e-4)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "hardware.yaml"))
    ap.add_argument("--speed", type=float, default=-1.08, help="mid-stance speed (rad/s)")
    ap.add_argument("--results", default=None, help="JSON file to write the key 'mujoco_unloaded' of")
    args = ap.parse_args()
    machine = start("mujoco_unloaded.py")
    cfg = dataclasses.replace(load_config(args.config), hardware=HardwareConfig())
    if cfg.simulation.simulator != "mujoco":
        raise SystemExit(f"{args.config}: simulation.simulator is {cfg.simulation.simulator}, not mujoco")
    plant = make_plant(*build(cfg))
    m, d = plant.model, plant.data
    th, _ = plant.mid_stance(args.speed)
    weight = float(sum(m.body_mass)) * cfg.model.g
    rows = []
    for depth in DEPTHS:
        place(d.qpos, d.qvel, plant._geo, th, np.zeros(5), depth)
        d.qvel[:] = 0.0
        d.ctrl[:] = 0.0
        mujoco.mj_forward(m, d)
        f, total = np.zeros(6), 0.0
        for i in range(d.ncon):
            mujoco.mj_contactForce(m, d, i, f)
            total += f[0]
        rows.append({"depth_m": depth, "normal_force_n": total, "weight_fraction": total / weight})
    print_table(["depth (um)", "normal force (N)", "of the weight"],
                [[f"{1e6 * r['depth_m']:g}" + (" (the mark)" if r["depth_m"] == UNLOADED else ""),
                  f"{r['normal_force_n']:.1f}", f"{100 * r['weight_fraction']:.1f} %"] for r in rows],
                title=f"{args.config}: the stance contact at rest, mid-stance posture of {args.speed} rad/s")
    if args.results:
        update_results(args.results, "mujoco_unloaded", {"config": args.config, "speed": args.speed,
                                                         "rows": rows, "machine": finish(machine)})


if __name__ == "__main__":
    main()
