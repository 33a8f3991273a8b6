"""``deadbeat control``: one deadbeat decision (eqs. 12-15), optionally checked on the plant."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..config import MAX_SPEED, PEER_KINDS, Config
from ..errors import UserError
from ..robot import resolve
from ..scenarios.controllers import load_model_for, make_controller
from ..sim.build import simulated_plant
from .scenario import reference_speed


def control_stage(cfg: Config, out: str | Path, *, speed: float, ref: float,
                  foot_placement: float | None = None, model_path: str | Path | None = None,
                  verify: bool = False) -> dict[str, Any]:
    """``deadbeat control``: one decision (and, with ``verify``, the step on the plant)."""
    cfg = resolve(cfg)
    for name, v in (("--speed", speed), ("--ref", ref)):
        if not (np.isfinite(v) and -MAX_SPEED <= v < 0):
            raise UserError(f"{name}: {v!r} is out of range; allowed: -{MAX_SPEED:g} <= speed < 0 rad/s")
    model, payload = load_model_for(cfg, model_path or Path(out) / "model.joblib")
    if foot_placement is not None:
        lo, hi = model.box.low[1], model.box.high[1]
        if not (np.isfinite(foot_placement) and lo <= foot_placement <= hi):
            raise UserError(f"--foot-placement: {foot_placement!r} is out of range; allowed: "
                            f"{lo:g} <= foot placement <= {hi:g} rad (the training box)")
    in_box = bool(model.box.contains(np.array([[speed, model.box.low[1], model.box.low[2]]]))[0])
    gait_speed = reference_speed(cfg, Path(out) / "gait.h5", explicit=False)[0] \
        if cfg.controller.kind in PEER_KINDS else None  # the peers' laws are about the gait
    controller = make_controller(model, cfg, payload.get("valid_classifier"), gait_speed=gait_speed)
    controller(speed, ref, foot_placement)  # warm-up: first-call overheads are not the decision
    d = controller(speed, ref, foot_placement)
    summary: dict[str, Any] = {
        "foot_placement": d.foot_placement, "push_off": d.push_off, "iterations": d.iterations,
        "predicted_next_speed": d.predicted_next_speed, "saturated": d.saturated,
        "microseconds": d.microseconds, "mode": d.mode, "converged": d.converged,
        "hit_iteration_cap": d.hit_iteration_cap, "speed_in_training_box": in_box,
        "fell_back": d.fell_back, "viable": d.viable, "valid_probability": d.valid_probability,
    }
    if verify:
        plant = simulated_plant(cfg, metrics=False)
        r = plant.step(*plant.mid_stance(speed), d.foot_placement, d.push_off)
        summary["simulated_next_speed"] = r.next_speed
        summary["simulated_status"] = r.status
    return summary
