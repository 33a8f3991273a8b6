"""The closed loops' controllers, built from a config and a fitted model file.

Every controller is ``decide(measured speed, reference, fixed foot placement or None) -> Decision``
(``scenarios.loop.Controller``): eqs. 12-15 on the fitted map (:func:`fit_controller`), on an
online-corrected map (:class:`AdaptiveController`, ``controller.adapt``), or root finding on the
simulator (``controller.kind: exact``, ``scenarios/exact.py``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..config import Config
from ..control.deadbeat import bounds_from_box, decide
from ..errors import DataFileError
from ..io.modelfile import load_step_map
from ..learn.online import AdaptiveStepMap
from ..sim.build import build
from .exact import exact_decide, sim_map


def load_model_for(cfg: Config, model_path: str | Path):
    """Load a fitted map and check it was fitted under the config's tracking model."""
    model, payload = load_step_map(model_path)
    tracking = payload.get("tracking", cfg.control.tracking)
    if tracking != cfg.control.tracking:
        raise DataFileError(f"{model_path}: fitted under tracking: {tracking}, but the config says "
                            f"tracking: {cfg.control.tracking}; refit or change control.tracking")
    return model, payload


def make_controller(model, cfg: Config, viability=None):
    """The config's deadbeat controller over a fitted map: (s, ref, fixed alpha) -> Decision.

    ``viability`` is the model file's valid-region classifier (None: search the whole box).
    ``controller.kind: exact`` root-finds on the simulator instead (the fit then only gives bounds).
    """
    bounds = bounds_from_box(model.box.low, model.box.high)
    c = cfg.controller
    if c.kind == "exact":
        bp, st = build(cfg)
        F = sim_map(bp, st)

        def exact(speed: float, ref: float, fixed: float | None = None):
            return exact_decide(bp, st, speed, ref, nominal_foot_placement=cfg.nominal.foot_placement,
                                nominal_push_off=cfg.nominal.push_off, bounds=bounds,
                                fixed_foot_placement=fixed, rule=c.one_sided_rule, step_map=F)

        return exact

    if c.adapt:
        return AdaptiveController(AdaptiveStepMap(model, window=c.adapt_window, sigma=c.adapt_sigma,
                                                  noise=c.adapt_noise), cfg, bounds, viability)
    return fit_controller(model, cfg, bounds, viability)


class AdaptiveController:
    """The deadbeat controller on an online-corrected map (``controller.adapt``, learn/online.py):
    decides like :func:`fit_controller`; :meth:`observe` learns from the step the plant took and
    returns the map's error at it before and after the update (rad/s)."""

    def __init__(self, adaptive, cfg: Config, bounds, viability=None):
        self.map = adaptive
        self._decide = fit_controller(adaptive, cfg, bounds, viability)

    def __call__(self, speed: float, ref: float, fixed: float | None = None):
        return self._decide(speed, ref, fixed)

    def observe(self, x: np.ndarray, next_speed: float) -> tuple[float, float]:
        before = self.map.mean(*x) - next_speed
        self.map.observe(x, next_speed)
        return before, self.map.mean(*x) - next_speed


def fit_controller(model, cfg: Config, bounds, viability=None):
    """Eqs. 12-15 on any map with the ``control.deadbeat.StepMap`` interface, with the config's
    refinement, side rule and valid-probability margins: (s, ref, fixed alpha) -> Decision."""
    c = cfg.controller

    def controller(speed: float, ref: float, fixed: float | None = None):
        return decide(model, speed, ref, nominal_foot_placement=cfg.nominal.foot_placement,
                      nominal_push_off=cfg.nominal.push_off, bounds=bounds, refinement=c.refinement,
                      gain=c.gain, tolerance=c.tolerance, max_iterations=c.max_iterations,
                      fixed_foot_placement=fixed, rule=c.one_sided_rule, viability=viability,
                      valid_probability=c.valid_probability)

    return controller
