"""The HZD gait of the paper's robot (issue 32): designed, then walked on the ideal and the
computed-torque plants and in MuJoCo, and its event-based update from perturbed speeds.

    python bench/hzd_design.py             # design (2 min) -> deadbeat_cli/configs/hzd-paper.json, then walks
    python bench/hzd_design.py --walk-only # walk the shipped deadbeat_cli/configs/hzd-paper.json

The design: ``learn.hzd_design.design_gait`` at the paper gait's forward speed (1.2862 m/s on this
tool's ideal plant, 0.7325 m per 0.5695 s) within 933 N m per joint, first with the stance foot's
vertical force at least 0.2 of the weight from the paper's postures, then at least 0.5 from there
(the shipped gait: the first walks off the flight edge under an 8 N s push every 17 steps). The
walks: 100 steps of the closed-form restricted map (ideal plant) and of the full dynamics under
input-output linearisation (computed-torque plant: ``sim.hzd.io_linearised_step``, the Python law,
and ``sim.hzd.ComputedTorqueHZDPlant``, the study's, the compiled law) and in MuJoCo
(``sim.mujoco.hzd``), then recoveries from post-impact phase rates 20 % off the orbit with and
without the event-based update. Writes ``hzd`` of bench/results.json.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from common import RESULTS, ROOT, finish, print_table, start, update_results

from deadbeat_cli.config import config_to_dict, load_config
from deadbeat_cli.control.hzd import (
    event_update,
    orbit,
    phase_rate,
    restricted_map,
    step_constraints,
)
from deadbeat_cli.io.atomic import write_text_atomic
from deadbeat_cli.learn.hzd_design import HZD_GAIT, HZDDesign, design_gait, gait_figures, load_gait
from deadbeat_cli.sim.build import build
from deadbeat_cli.sim.hzd import io_linearised_step, on_constraints

GAIT_FILE = HZD_GAIT
PAPER_SPEED = 0.7325450581720951 / 0.5695361462090087  # the paper gait on this tool's ideal plant


def recover(bp, vc, rate, x0, steps, update):
    th, thd = on_constraints(vc, x0)
    xs = [x0]
    for _ in range(steps):
        x = phase_rate(vc, th, thd)
        u = event_update(bp, vc, th, thd, rate) if update else 0.0
        out = restricted_map(bp, step_constraints(bp, vc, th, thd, u), x)
        if out is None:
            break
        th, thd = out
        xs.append(phase_rate(vc, th, thd))
    return xs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--walk-only", action="store_true")
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--min-normal", default="0.2,0.5",
                    help="the designs' smallest vertical force (fractions of the weight), each started "
                         "from the last: 0.2 from the paper's postures, then 0.5 (the shipped gait)")
    args = ap.parse_args()
    meta = start("hzd_design.py")
    paper = load_config(ROOT / "configs" / "paper.yaml")
    bp, _ = build(paper)
    record: dict = {}
    if args.walk_only:  # the shipped gait's design record stands
        previous = json.loads(RESULTS.read_text()).get("hzd", {}) if RESULTS.exists() else {}
        record.update({k: previous[k] for k in ("design_seconds", "optimiser") if k in previous})
    else:
        t0 = time.perf_counter()
        start_from, runs = None, []
        for normal in (float(x) for x in args.min_normal.split(",")):
            d = HZDDesign(speed=PAPER_SPEED, min_normal=normal)
            res = design_gait(bp, d, start=start_from)
            start_from = (res.constraints.alpha[:, 2:], res.constraints.theta_minus)
            runs.append({"min_normal": normal, "success": res.success, "message": res.message,
                         "iterations": res.iterations, **gait_figures(bp, res.constraints)})
        record["design_seconds"] = time.perf_counter() - t0
        record["optimiser"] = runs
        figs = gait_figures(bp, res.constraints)
        text = json.dumps({"note": "The HZD gait of the paper's robot (bench/hzd_design.py, "
                           "learn/hzd_design.py): Bezier coefficients of [th0, th2, th3, th4] in the "
                           "stance leg's absolute angle, designed at the paper gait's forward speed "
                           "within 933 N m per joint. Not a config: read by learn.hzd_design.load_gait "
                           "(the hzd controller), for the robot of its model: section.",
                           "design": {"speed": d.speed, "budget": d.budget, "clearance": d.clearance,
                                      "min_normal": d.min_normal, "friction": d.friction},
                           **res.to_dict(), "figures": figs,
                           "model": config_to_dict(paper)["model"]}, indent=1) + "\n"
        write_text_atomic(GAIT_FILE, text)
    vc = load_gait(GAIT_FILE, bp)
    figs = gait_figures(bp, vc)
    record["figures"] = figs
    o = orbit(bp, vc, 81)
    rate = float(o.theta_dot[0])
    print_table(["figure", "value"], [[k, f"{v:.6g}"] for k, v in figs.items()], title="the HZD orbit")
    t0 = time.perf_counter()
    xs = recover(bp, vc, rate, rate, args.steps, update=False)
    ideal = {"steps": len(xs) - 1, "max_rate_error_pct": float(100 * np.max(np.abs(np.array(xs) / rate - 1))),
             "seconds": time.perf_counter() - t0}
    th, thd = on_constraints(vc, rate)
    t0 = time.perf_counter()
    peak, err, n = 0.0, 0.0, 0
    rates = []
    for _ in range(args.steps):
        r = io_linearised_step(bp, vc, th, thd)
        if r.status != "ok":
            break
        n += 1
        peak, err = max(peak, r.peak_torque), max(err, r.max_output_error)
        th, thd = r.th, r.thd
        rates.append(phase_rate(vc, th, thd))
    ct = {"steps": n, "peak_torque": peak, "max_output_error": err,
          "max_rate_error_pct": float(100 * np.max(np.abs(np.array(rates) / rate - 1))),
          "seconds": time.perf_counter() - t0}
    # the study's computed-torque plant: eq. 2 under the compiled law, mid-stance to mid-stance
    from deadbeat_cli.sim.hzd import ComputedTorqueHZDPlant, ZeroDynamicsPlant, orbit_speed

    plant = ComputedTorqueHZDPlant(bp, vc)
    own, _ = orbit_speed(ZeroDynamicsPlant(bp, vc), o.mid_stance_speed)
    t0 = time.perf_counter()
    th, thd = plant.mid_stance(own)
    mids, peaks, outs, n = [], [], [], 0
    for _ in range(args.steps):
        r = plant.step(th, thd, float(vc.alpha[1, -1]), 0.0)
        if not r.ok:
            break
        n += 1
        th, thd = r.th, r.thd
        mids.append(r.next_speed)
        peaks.append(float(np.max(r.peak_torque)))
        outs.append(float(np.max(np.abs(plant._vc.outputs(th)))))
    ct_plant = {"steps": n, "peak_torque": max(peaks), "max_output_error_mid_stance": max(outs),
                "max_speed_error_pct": float(100 * np.max(np.abs(np.array(mids) / own - 1))),
                "seconds": time.perf_counter() - t0}
    from deadbeat_cli.sim.mujoco.hzd import walk_mujoco

    mj_cfg = load_config(ROOT / "configs" / "robust-mujoco.yaml")
    t0 = time.perf_counter()
    mj = walk_mujoco(bp, mj_cfg.mujoco, vc, o.mid_stance_speed, args.steps)
    ok = [r for r in mj if r.status == "ok"]
    mids = np.array([r.mid_stance_speed for r in ok[1:]])
    speed = sum(r.step_length for r in ok[1:]) / sum(r.step_time for r in ok[1:])
    mujo = {"steps": len(ok), "failure": None if len(ok) == len(mj) else mj[-1].status,
            "speed": speed, "speed_vs_orbit_pct": 100 * (speed / figs["speed"] - 1),
            "mid_stance_speed": float(np.mean(mids)), "peak_torque": max(r.peak_torque for r in mj),
            "max_output_error": max(r.max_output_error for r in mj), "seconds": time.perf_counter() - t0}
    record["undisturbed"] = {"ideal": ideal, "computed_torque": ct, "computed_torque_plant": ct_plant,
                             "mujoco": mujo}
    print_table(["plant", "steps", "max |rate error| %", "peak torque", "max |y| (rad)", "s"],
                [["ideal (zero dynamics)", ideal["steps"], f"{ideal['max_rate_error_pct']:.2g}", "-", "-",
                  f"{ideal['seconds']:.1f}"],
                 ["computed torque (IO linearisation)", ct["steps"], f"{ct['max_rate_error_pct']:.2g}",
                  f"{ct['peak_torque']:.0f}", f"{ct['max_output_error']:.1e}", f"{ct['seconds']:.1f}"],
                 ["computed torque, the study's plant (compiled law, mid-stance to mid-stance)",
                  ct_plant["steps"], f"speed {ct_plant['max_speed_error_pct']:.2g}",
                  f"{ct_plant['peak_torque']:.0f}", f"{ct_plant['max_output_error_mid_stance']:.1e}",
                  f"{ct_plant['seconds']:.1f}"],
                 ["MuJoCo (IO linearisation, mujoco: of robust-mujoco.yaml)", mujo["steps"],
                  f"speed {mujo['speed_vs_orbit_pct']:+.2f}", f"{mujo['peak_torque']:.0f}",
                  f"{mujo['max_output_error']:.1e}", f"{mujo['seconds']:.1f}"]],
                title=f"{args.steps} undisturbed steps")
    rows = []
    for x0 in (0.8 * rate, 1.2 * rate):
        for upd in (True, False):
            xs = recover(bp, vc, rate, x0, 5, upd)
            rows.append([f"{x0:.4f}", "event-based" if upd else "none",
                         " ".join(f"{100 * (x / rate - 1):+.2f}" for x in xs[1:])])
    record["recovery"] = rows
    print_table(["post-impact rate", "update", "next rates' error, % of the orbit's"], rows,
                title="recovery on the ideal plant")
    update_results(RESULTS, "hzd", {"machine": finish(meta), **record})


if __name__ == "__main__":
    main()
