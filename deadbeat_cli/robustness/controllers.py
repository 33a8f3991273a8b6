"""The controllers the robustness study compares, behind the scenarios' interface.

Every controller is ``decide(measured speed, reference, fixed foot placement or None) -> Decision``
(``scenarios.runner.Controller``), built from one :class:`Setting` by the :data:`CONTROLLERS`
registry:

- ``deadbeat``: the paper's one-step controller on the fitted map (eqs. 12-15), with the model
  file's valid-region classifier (``scenarios.controllers.make_controller``);
- ``partial``: the same, asked each step for ``s* + k (s - s*)`` instead of ``s*``, k in (0, 1): a
  slower correction in the spirit of the discrete control Lyapunov function of Bhounsule et al.
  (ASME J. Mechanisms Robotics 2017), which found one-step deadbeat the fastest but the most
  sensitive to model error;
- ``exact``: root finding on the model's simulator (``scenarios/exact.py``), no fit;
- ``linear``: deadbeat on the map linearised at the periodic gait (:class:`LinearStepMap`), what a
  user without the GP would do with the Poincare Jacobian and two control derivatives;
- ``nominal``: open loop, the nominal controls every step;
- ``robust`` (issue 22): ``deadbeat`` deciding on a Kalman-filtered speed, choosing the safest of
  the controls that reach the target and planning two steps where one cannot reach it, each part
  switched by ``robustness.robust_filter``, ``robust_choose`` and ``robust_two_step``
  (``scenarios.controllers.make_controller``);
- ``hlip``, ``capture-point`` and ``raibert`` (issue 32): the field's foot-placement laws, H-LIP
  stepping with its deadbeat gain, the capture point with the gait's offset and Raibert's neutral
  point, on the LIP of the gait step (``control/peers.py``); the fit gives only their bounds;
- ``hzd`` (issue 32): the package's HZD gait with its event-based update (``control/hzd.py``),
  walking its own plant (the ideal plant held on its constraints, ``sim.hzd``) about its own
  orbit (:class:`OwnPlant`).
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config import PEER_OFF, Config, replace
from ..control.deadbeat import ControlBounds, Decision
from ..control.footholds import ask
from ..model.kinematics import Biped
from ..scenarios.controllers import fit_controller, make_controller
from ..scenarios.loop import Controller
from ..sim.batch import evaluate_points
from ..sim.plant import TERRAIN_BACKENDS
from ..sim.step import StepSettings


@dataclass(frozen=True, eq=False)
class Setting:
    """What a controller may use: the config, the fitted map and classifier, the model's biped and
    step settings (never the plant's), the periodic gait's speed ``reference`` and the bounds."""

    cfg: Config
    model: Any  # learn.gp.StepMapModel
    classifier: Any  # learn.viability.ValidRegionClassifier or None
    bp: Biped
    st: StepSettings
    reference: float
    bounds: ControlBounds


@dataclass(frozen=True)
class LinearStepMap:
    """``F(s, a, p, h) ~ s* + J_s (s - s*) + J_a (a - a*) + J_p (p - p*) + J_h h`` at the periodic
    gait ``(s*, a*, p*)`` on flat ground: affine in the controls, so it satisfies
    ``control.deadbeat.StepMap`` with constant ``g1 = J_a``, ``g2 = J_p`` and eqs. 12-13 are exact on
    it; ``J_h`` is its drift per metre of the next foothold's height (``control.footholds``)."""

    heights = True

    speed: float
    foot_placement: float
    push_off: float
    j_speed: float
    j_foot_placement: float
    j_push_off: float
    j_height: float = 0.0

    def height_drift(self, s: float) -> float:
        return self.j_height

    def f(self, s: float) -> float:
        return (self.speed + self.j_speed * (s - self.speed) - self.j_foot_placement * self.foot_placement
                - self.j_push_off * self.push_off)

    def g1(self, s: float) -> float:
        return self.j_foot_placement

    def g2(self, s: float) -> float:
        return self.j_push_off

    def mean(self, s: float, a: float, p: float, h: float = 0.0) -> float:
        return self.f(s) + self.j_foot_placement * a + self.j_push_off * p + self.j_height * h


def linearise(bp: Biped, st: StepSettings, speed: float, foot_placement: float, push_off: float,
              h: float = 1e-4) -> LinearStepMap:
    """Central differences of the simulated 1-D map (eq. 10) at the gait; ``h`` in each input's unit.
    The foothold height's column only on a backend that steps onto one (else ``J_h = 0``)."""
    n = 4 if st.simulator in TERRAIN_BACKENDS else 3
    x0 = np.array([speed, foot_placement, push_off, 0.0][:n])
    rows = [x0 + d * h * e for e in np.eye(n) for d in (1.0, -1.0)]
    nxt = evaluate_points(bp, st, np.array(rows)).next_speed
    if not np.all(np.isfinite(nxt)):
        raise ValueError("linear controller: a step next to the periodic gait fails; cannot linearise")
    j = (nxt[0::2] - nxt[1::2]) / (2 * h)
    return LinearStepMap(speed, foot_placement, push_off, *(float(x) for x in j))


def deadbeat(s: Setting) -> Controller:
    return make_controller(s.model, once_per_step(s.cfg, "fit"), s.classifier)


class _Partial:
    """Asks the deadbeat controller for ``ref + k (s - ref)``; learns through it when it adapts."""

    def __init__(self, inner: Controller, k: float):
        self.inner, self.k = inner, k
        if hasattr(inner, "observe"):
            self.observe = inner.observe

    def __call__(self, speed: float, ref: float, fixed: float | None = None,
                 height: float = 0.0) -> Decision:
        return ask(self.inner, speed, ref + self.k * (speed - ref), fixed, height)


def partial(s: Setting) -> Controller:
    return _Partial(deadbeat(s), s.cfg.robustness.partial_gain)


def exact(s: Setting) -> Controller:
    return make_controller(s.model, once_per_step(s.cfg, "exact"), None)


def linear(s: Setting) -> Controller:
    n = s.cfg.nominal

    lin = linearise(s.bp, s.st, s.reference, n.foot_placement, n.push_off)
    return fit_controller(lin, s.cfg, s.bounds, None)


def nominal(s: Setting) -> Controller:
    a, p = s.cfg.nominal.foot_placement, s.cfg.nominal.push_off

    def controller(speed: float, ref: float, fixed: float | None = None, height: float = 0.0) -> Decision:
        t0 = time.perf_counter()  # the gait's controls whatever the ground: blind by construction
        return Decision(foot_placement=a if fixed is None else fixed, push_off=p, mode="nominal",
                        iterations=0, predicted_next_speed=float("nan"), analytic_foot_placement=a,
                        analytic_push_off=p, converged=True, saturated=False, hit_iteration_cap=False,
                        microseconds=(time.perf_counter() - t0) * 1e6)

    return controller


def peer(kind: str, s: Setting) -> Controller:
    """A foot-placement law of ``control/peers.py`` (``controller.kind`` ``kind``)."""
    return make_controller(s.model, peer_config(s.cfg, kind), None, gait_speed=s.reference)


class OwnPlant:
    """A controller that walks a plant of its own, aimed at its own orbit: ``plant_of(biped)`` is
    that plant for the simulated robot (the model's, or a mismatched one), ``reference`` the
    orbit's mid-stance speed and ``step_time`` its step's (the pushes' times are drawn in it); the
    study walks it there instead of the config's plant and gait."""

    def __init__(self, inner: Controller, plant_of: Callable, reference: float, step_time: float,
                 plant_name: str):
        self.inner, self.plant_of, self.plant_name = inner, plant_of, plant_name
        self.reference, self.step_time = reference, step_time

    def reset(self) -> None:
        self.inner.reset()

    def __call__(self, speed: float, ref: float, fixed: float | None = None, height: float = 0.0) -> Decision:
        return self.inner(speed, ref, fixed, height)


def hzd_walker(cfg: Config, bp: Biped) -> OwnPlant:
    """The package's HZD gait (``learn.hzd_design.HZD_GAIT``) with its event-based update
    (``control.hzd.EventUpdate``, its gains from the model's zero dynamics), walking the ideal
    plant held on its constraints (``sim.hzd.ZeroDynamicsPlant``), the computed-torque plant
    (``sim.hzd.ComputedTorqueHZDPlant``) or MuJoCo (``sim.mujoco.hzd``) under input-output
    linearisation: a ConfigError (one line) on any other plant, a DataFileError for another
    robot."""
    from ..config import config_to_dict
    from ..control.hzd import EventUpdate, orbit
    from ..errors import ConfigError
    from ..learn.hzd_design import HZD_GAIT, load_gait
    from ..sim.hzd import ZeroDynamicsPlant, event_gains, orbit_speed

    plant = (cfg.simulation.simulator, cfg.control.tracking)
    if plant not in (("fast", "ideal"), ("fast", "computed-torque"), ("mujoco", "computed-torque")):
        raise ConfigError(f"robustness.controllers: hzd walks the ideal plant held on its virtual "
                          f"constraints, the computed-torque plant under input-output linearisation "
                          f"(sim.hzd) or MuJoCo; this config's plant is {plant[0]} under {plant[1]} "
                          "tracking: drop hzd, or set simulation.simulator: fast or mujoco")
    if plant[0] == "fast" and not cfg.hardware.ideal:
        raise ConfigError("robustness.controllers: hzd on the compiled plant does not read hardware: "
                          "(MuJoCo's HZD loop does); drop hzd, or set simulation.simulator: mujoco")
    design = load_gait(HZD_GAIT, bp, config_to_dict(cfg)["model"])
    model_plant = ZeroDynamicsPlant(bp, design)
    speed, step_time = orbit_speed(model_plant, orbit(bp, design).mid_stance_speed)
    update = EventUpdate.from_slopes(speed, float(design.alpha[1, -1]), *event_gains(model_plant, speed))
    if plant[0] == "mujoco":
        from ..sim.mujoco.hzd import MujocoHZDPlant

        def on_mujoco(b: Biped) -> MujocoHZDPlant:  # the robot's senses and motors too (hardware:)
            return MujocoHZDPlant(b, cfg.mujoco, design, model=bp, hardware=cfg.hardware)

        return OwnPlant(update, on_mujoco, speed, step_time,
                        "MuJoCo, on the HZD constraints (IO linearisation)")
    if plant[1] == "computed-torque":
        from ..sim.hzd import ComputedTorqueHZDPlant

        speed, step_time = orbit_speed(ComputedTorqueHZDPlant(bp, design), speed)
        return OwnPlant(update, lambda b: ComputedTorqueHZDPlant(b, design, model=bp), speed,
                        step_time, "computed-torque (eq. 2), on the HZD constraints (IO linearisation)")
    return OwnPlant(update, lambda b: ZeroDynamicsPlant(b, design), speed, step_time,
                    "ideal, on the HZD constraints")


def hzd(s: Setting) -> Controller:
    from ..errors import ConfigError

    if s.cfg.robustness.terrain:
        raise ConfigError("robustness.terrain: hzd has no foothold law; drop hzd from "
                          "robustness.controllers or set robustness.terrain: null")
    return hzd_walker(s.cfg, s.bp)


def peer_config(cfg: Config, kind: str) -> Config:
    """The config a peer law (``control/peers.py``) decides with: the paper controller's parts off."""
    return replace(cfg, **{"controller.kind": kind, **PEER_OFF})


def once_per_step(cfg: Config, kind: str) -> Config:
    """The paper's controllers decide once per step: no sections, whatever ``controller.sections``."""
    return replace(cfg, **{"controller.kind": kind, "controller.sections": None,
                           "controller.rescue.sections": None})


def robust_config(cfg: Config) -> Config:
    """The config ``robust`` decides with: the fit, and the parts ``robustness.robust_*`` switch on."""
    rc = cfg.robustness
    return replace(cfg, **{"controller.kind": "fit", "controller.filter": rc.robust_filter,
                           "controller.choose": rc.robust_choose, "controller.two_step": rc.robust_two_step,
                           "controller.outside_fit": rc.robust_outside_fit})


def robust(s: Setting) -> Controller:
    return make_controller(s.model, robust_config(s.cfg), s.classifier)


def fit_config(name: str, cfg: Config) -> Config | None:
    """The config the controller ``name`` decides with on the fitted map (None: it does not use the
    fit's decisions: exact root-finds on the simulator, linear and nominal have maps of their own)."""
    if name in ("deadbeat", "partial"):
        return once_per_step(cfg, "fit")
    return robust_config(cfg) if name == "robust" else None


def carries_state(name: str, cfg: Config) -> bool:
    """Whether the controller ``name`` remembers earlier steps (it learns, or filters the speed) or
    acts within the step (the chain steps the plant without sections): its walk is then no Markov
    chain on the speed, and every walk needs a fresh one."""
    if name == "hzd":  # its plant keeps the step's constraints, its update the previous one
        return True
    if name == "robust":
        c = robust_config(cfg).controller
        return c.adapt or c.filter == "kalman" or bool(c.sections) or bool(c.rescue.sections)
    c = cfg.controller
    return name not in ("nominal", "linear", *PEER_NAMES) and (c.adapt or c.filter == "kalman")


#: the peers' names here (``controller.kind``'s peer kinds)
PEER_NAMES = ("hlip", "capture-point", "raibert")


#: name -> factory; the order is the tables' and plots' order
CONTROLLERS: dict[str, Callable[[Setting], Controller]] = {
    "deadbeat": deadbeat, "partial": partial, "exact": exact, "linear": linear, "nominal": nominal,
    "robust": robust, **{name: functools.partial(peer, name) for name in PEER_NAMES}, "hzd": hzd,
}
