"""Why a push lifts MuJoCo's stance foot and not the rigid plants': one step from the gait under
the robustness study's pushes, on MuJoCo at several pulse lengths and on the compiled plant.

    python bench/push_lift.py                  # 2,000 pushes per plant, about 2 minutes on 2 cores
    python bench/push_lift.py --n 500 --pulses 0.001 0.005
    python bench/push_lift.py --config configs/hardware.yaml --std 8 --figure '' --key push_lift_hardware

The rigid plants pin the stance foot: a horizontal impulse ``P`` on the torso changes the rates
by ``M_theta^-1 J_p^T P`` (computed torque) and the ground gives whatever impulse the body's
linear momentum then needs, ``Lambda = M_xy_theta dthd - (P, 0)`` (``model.impact.push_response``,
checked against pinocchio in ``tests/model/test_contact_independent.py``). Where its vertical part
is negative the pinned foot *pulls* on the ground. A real foot (MuJoCo's) can only stop pressing:
over a pulse of length T the ground can give up at most about ``m g T`` of the weight's impulse,
so a push whose pull exceeds that lifts the foot, more the shorter the pulse.

Each draw: the gait's mid-stance state (MuJoCo's gait on MuJoCo, the compiled plant's on it), the
nominal foot placement and push-off, one push of N(0, ``--std``) N s at ``robustness.push_height``
above the hip at a uniform time in the step (the study's draws, ``robustness.walks.push``). Counts
each plant's failure names, MuJoCo's flights within 30 ms of the push, and the rigid pull at each
push (from the compiled plant's undisturbed trajectory at the push time). Writes ``push_lift`` of
bench/results.json (``--key``) and docs/push-lift.png.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import os
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from common import RESULTS, ROOT, finish, print_table, start, update_results

from deadbeat_cli.config import load_config
from deadbeat_cli.model.impact import push_response
from deadbeat_cli.robustness.walks import periodic_gait
from deadbeat_cli.sim.build import build, simulated_plant
from deadbeat_cli.sim.step import Failure

CONFIG = ROOT / "configs" / "robust-mujoco.yaml"
#: a flight this soon after the push (s) is the push's own lift-off
AT_PUSH = 0.03
#: the pulse lengths (s) whose outcomes the figure draws
FIGURE_PULSES = (0.001, 0.005)
#: the rigid pulls (N s) drawn in the figure
PULL_LEVELS = (-4.0, -6.0)
#: bins of the rigid pull (N s) for the lift-off rates
PULL_BINS = (-np.inf, -8.0, -6.0, -4.0, -2.0, 0.0, np.inf)


def _config(path, simulator: str, pulse: float):
    cfg = load_config(path)
    return dataclasses.replace(cfg, simulation=dataclasses.replace(cfg.simulation, simulator=simulator),
                               mujoco=dataclasses.replace(cfg.mujoco, push_pulse=pulse))


def _gait_speed(cfg) -> float:
    return periodic_gait(cfg)[0]


def one_plant(args: tuple) -> dict:
    """The draws on one plant (MuJoCo at one pulse length, or the compiled plant)."""
    path, simulator, pulse, pushes = args
    cfg = _config(path, simulator, pulse)
    plant = simulated_plant(cfg, metrics=False)
    speed = _gait_speed(cfg)
    a, p = cfg.nominal.foot_placement, cfg.nominal.push_off
    codes, times, nxt = [], [], []
    t0 = time.perf_counter()
    for push in pushes:
        r = plant.step(*plant.mid_stance(speed), a, p, push=push)
        codes.append(int(r.failure))
        times.append(r.failure_time)
        nxt.append(r.next_speed if r.ok else float("nan"))
    return {"simulator": simulator, "pulse": pulse, "gait_speed": speed, "codes": codes,
            "failure_times": times, "next_speeds": nxt, "seconds": time.perf_counter() - t0}


def rigid_pull(path, pushes: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict]:
    """The pinned foot's vertical ground impulse at each push (N s; < 0 pulls), under computed
    torque, from the compiled plant's undisturbed gait step at the push time; and the pull per
    N s of push along that step (computed torque and ideal tracking) for the figure."""
    cfg = _config(path, "fast", 0.001)
    bp, _ = build(cfg)
    plant = simulated_plant(cfg, metrics=False)
    speed = _gait_speed(cfg)
    r = plant.step(*plant.mid_stance(speed), cfg.nominal.foot_placement, cfg.nominal.push_off,
                   dense=True, samples_per_phase=400)
    tr = r.trajectory
    h = cfg.robustness.push_height

    def at(t: float) -> np.ndarray:
        return tr.th[min(np.searchsorted(tr.t, t), len(tr.t) - 1)]

    pull = np.array([push_response(bp, at(t), P, h).ground_impulse[1] for P, _, t in pushes])
    grid = np.linspace(0.0, r.step_time, 200, endpoint=False)
    per = {"t": grid.tolist(), "swing_time": r.swing_time, "step_time": r.step_time,
           "computed_torque": [push_response(bp, at(t), 1.0, h).ground_impulse[1] for t in grid],
           "ideal": [push_response(bp, at(t), 1.0, h, ideal=True).ground_impulse[1] for t in grid]}
    return pull, bp.masses.sum() * cfg.model.g, per


def figure(per: dict, pushes: np.ndarray, runs: list[dict], weight: float, out) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    mj = [r for r in runs if r["simulator"] == "mujoco"]
    shown = [r for r in mj if r["pulse"] in FIGURE_PULSES] or mj[:2]
    fig, axes = plt.subplots(1 + len(shown), 1, figsize=(7.5, 3.0 + 2.6 * len(shown)), sharex=True)
    ax = axes[0]
    t = np.array(per["t"])
    ax.plot(t, per["computed_torque"], label="computed torque (MuJoCo's case)")
    ax.plot(t, per["ideal"], "--", label="ideal tracking")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.axvline(per["swing_time"], color="0.5", lw=0.8, ls=":")
    ax.set_ylabel("ground's vertical impulse\nper N s of forward push")
    ax.set_title("Pinned stance foot: where a forward push pulls (< 0) and a backward one (> 0)")
    ax.legend(fontsize=8)
    ct = np.array(per["computed_torque"])
    for ax, r in zip(axes[1:], shown, strict=True):
        codes = np.array(r["codes"])
        for code, style in ((0, dict(c="0.75", s=4, marker=".")),
                            (int(Failure.FLIGHT), dict(c="tab:red", s=18, marker="x")),
                            (int(Failure.FELL_BACKWARD), dict(c="tab:blue", s=14, marker="o"))):
            sel = codes == code
            ax.scatter(pushes[sel, 2], pushes[sel, 0], label=f"{Failure(code).name.lower()} ({sel.sum()})",
                       **style)
        other = ~np.isin(codes, [0, int(Failure.FLIGHT), int(Failure.FELL_BACKWARD)])
        if other.any():
            ax.scatter(pushes[other, 2], pushes[other, 0], c="k", s=14, marker="+",
                       label=f"other ({other.sum()})")
        for level, ls in ((PULL_LEVELS[0], "-"), (PULL_LEVELS[1], "--")):
            with np.errstate(divide="ignore"):
                edge = level / ct  # the push whose rigid pull is ``level``
            ok = (np.abs(edge) < 80) & (np.abs(t - per["swing_time"]) > t[1] - t[0])  # broken at the strike
            ax.plot(np.where(ok, t, np.nan), np.where(ok, edge, np.nan), "k", ls=ls, lw=0.8,
                    label=f"rigid pull {-level:g} N s")
        ax.axvline(per["swing_time"], color="0.5", lw=0.8, ls=":")
        ax.set_ylim(-70, 70)
        ax.set_ylabel("push (N s)")
        ax.set_title(f"MuJoCo, {r['pulse'] * 1e3:g} ms pulses: one step from the gait", fontsize=10)
        ax.legend(fontsize=7, loc="lower left", ncol=2)
    axes[-1].set_xlabel("push time after mid-stance (s); dotted: the foot-strike")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--config", default=str(CONFIG))
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--std", type=float, default=16.0)
    ap.add_argument("--pulses", type=float, nargs="+", default=[0.001, 0.002, 0.005, 0.01])
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--figure", default=str(ROOT / "docs" / "push-lift.png"), help="'' for none")
    ap.add_argument("--key", default="push_lift", help="the key of bench/results.json written")
    a = ap.parse_args()
    meta = start("push_lift.py")
    cfg = load_config(a.config)
    rng = np.random.default_rng(a.seed)
    step_time = periodic_gait(_config(a.config, "fast", 0.001))[1]  # the study's push times span a step
    pushes = np.column_stack([rng.normal(0.0, a.std, a.n), np.full(a.n, cfg.robustness.push_height),
                              rng.uniform(0.0, step_time, a.n)])
    tasks = [(a.config, "fast", 0.001, pushes)] + [(a.config, "mujoco", p, pushes) for p in a.pulses]
    with ProcessPoolExecutor(a.jobs) as ex:
        runs = list(ex.map(one_plant, tasks))
    pull, weight, per = rigid_pull(a.config, pushes)
    rows, record = [], {"config": os.path.relpath(a.config, ROOT), "n": a.n, "std": a.std, "seed": a.seed,
                        "plants": []}
    for r in runs:
        codes, ft = np.array(r["codes"]), np.array(r["failure_times"])
        names = collections.Counter(Failure(c).name.lower() for c in codes)
        lift = (codes == int(Failure.FLIGHT)) & (ft >= pushes[:, 2]) & (ft - pushes[:, 2] < AT_PUSH)
        fall = float(np.mean(codes != 0))
        label = ("compiled, computed-torque" if r["simulator"] == "fast"
                 else f"MuJoCo, {r['pulse'] * 1e3:g} ms")
        pulls = pull[lift]
        rows.append([label, f"{r['gait_speed']:.4f}", f"{100 * fall:.2f} %",
                     f"{1 / fall:.0f}" if fall else "inf", int(lift.sum()),
                     f"{np.median(pulls):.1f}" if lift.any() else "-",
                     ", ".join(f"{k} {v}" for k, v in sorted(names.items()) if k != "ok")])
        record["plants"].append({"plant": label, "pulse": r["pulse"], "gait_speed": r["gait_speed"],
                                 "fall_per_step": fall, "names": dict(names), "lift_at_push": int(lift.sum()),
                                 "median_rigid_pull_at_lift": float(np.median(pulls)) if lift.any() else None,
                                 "seconds": r["seconds"]})
    shortest = min((r for r in runs if r["simulator"] == "mujoco"), key=lambda r: r["pulse"])
    for row, r, rec in zip(rows, runs, record["plants"], strict=True):
        if r["simulator"] != "mujoco":
            row.append("-")
            continue
        # how much spreading the push over a longer pulse moves the step (both survived)
        d = np.abs(np.array(r["next_speeds"]) / np.array(shortest["next_speeds"]) - 1.0)
        d = d[np.isfinite(d)]
        rec["next_speed_vs_shortest"] = {"median": float(np.median(d)), "p95": float(np.percentile(d, 95))}
        row.append(f"{100 * np.median(d):.2f} / {100 * np.percentile(d, 95):.2f} %")
    print_table(["plant", "gait speed", "falls per step", "1 / that", "flights at the push",
                 "rigid pull there (N s)", "names", "next speed vs the shortest pulse (median / p95)"],
                rows,
                title=f"One step from the gait, {a.n} pushes N(0, {a.std:g}) N s, nominal controls")
    bins = np.digitize(pull, PULL_BINS[1:-1])
    names = [f"({PULL_BINS[i]:g}, {PULL_BINS[i + 1]:g}]" for i in range(len(PULL_BINS) - 1)]
    table, rates = [], {}
    for r in runs:
        if r["simulator"] != "mujoco":
            continue
        codes, ft = np.array(r["codes"]), np.array(r["failure_times"])
        lift = (codes == int(Failure.FLIGHT)) & (ft >= pushes[:, 2]) & (ft - pushes[:, 2] < AT_PUSH)
        per_bin = [(int(lift[bins == b].sum()), int((bins == b).sum())) for b in range(len(names))]
        rates[str(r["pulse"])] = per_bin
        table.append([f"{r['pulse'] * 1e3:g} ms"] + [f"{k}/{m}" for k, m in per_bin])
    print_table(["MuJoCo pulse"] + names, table,
                title="Flights at the push / pushes, by the rigid plant's pull at that push (N s)")
    record["lift_by_pull"] = {"bins": names, "rates": rates}
    pulling = pull < 0
    print(f"the pinned foot pulls on the ground at {100 * pulling.mean():.1f} % of the pushes; "
          f"by more than the weight over 1 ms ({weight * 1e-3:.2f} N s) at "
          f"{100 * np.mean(pull < -weight * 1e-3):.1f} %, "
          f"over 5 ms ({weight * 5e-3:.2f} N s) at {100 * np.mean(pull < -weight * 5e-3):.1f} %")
    record.update(pulling=float(pulling.mean()), weight=weight,
                  pull_beyond_1ms=float(np.mean(pull < -weight * 1e-3)),
                  pull_beyond_5ms=float(np.mean(pull < -weight * 5e-3)),
                  largest_pull_per_push=float(np.max(np.abs(per["computed_torque"]))))
    if a.figure:
        figure(per, pushes, [r for r in runs if r["simulator"] == "mujoco"], weight, a.figure)
        print("wrote", a.figure)
    update_results(RESULTS, a.key, {"machine": finish(meta), **record})


if __name__ == "__main__":
    main()
