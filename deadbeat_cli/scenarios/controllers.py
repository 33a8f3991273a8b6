"""The closed loops' controllers, built from a config and a fitted model file.

Every controller is ``decide(measured speed, reference, fixed foot placement or None, next
foothold's height) -> Decision`` (``scenarios.loop.Controller``; the height is 0 on flat ground and
needs a fit with ``sample.height_range``, ``control/footholds.py``): eqs. 12-15 on the fitted map
(:func:`fit_controller`), on an online-corrected map (:class:`AdaptiveController`,
``controller.adapt``), or root finding on the simulator (``controller.kind: exact``,
``scenarios/exact.py``). On top of any of them (issue 22):
``controller.choose: max-margin`` picks the safest member of the family that reaches the target
(``control/maxmargin.py``, the model file's margin model), ``controller.two_step`` splits an
unreachable target over two steps (:class:`TwoStepController`, ``control/twostep.py``) and
``controller.filter: kalman`` decides on a filtered speed (:class:`FilteredController`,
``control/filter.py``).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import yaml
from scipy.linalg import solve_triangular
from scipy.spatial.distance import cdist

from ..config import PEER_KINDS, Config
from ..control import filter as kalman
from ..control.deadbeat import Decision, bounds_from_box, decide
from ..control.footholds import ask, at_height
from ..control.maxmargin import decide_max_margin
from ..control.peers import LAWS, PeerController, pendulum_of
from ..control.twostep import two_step
from ..errors import ConfigError, DataFileError, UserError
from ..io.modelfile import load_step_map
from ..learn.affine import with_height
from ..learn.local_variance import local_variance
from ..learn.online import AdaptiveStepMap
from ..learn.viability import ClassifierMargin
from ..model.chain import FIVE_LINK
from ..sim.build import build
from ..sim.step import Failure, mid_stance_state, step_from_speed
from .exact import exact_decide, sim_map
from .sections import WithSections


def load_model_for(cfg: Config, model_path: str | Path):
    """Load a fitted map and check it was fitted under the config's tracking model.

    The model file's margin model (``learn.viability.MarginModel``, None in files fitted without
    readable margins or before it existed) rides on the map as ``model.margin_model``, so every
    stage that builds a controller from a model file can choose by margins."""
    model, payload = load_step_map(model_path)
    tracking = payload.get("tracking", cfg.control.tracking)
    if tracking != cfg.control.tracking:
        raise DataFileError(f"{model_path}: fitted under tracking: {tracking}, but the config says "
                            f"tracking: {cfg.control.tracking}; refit or change control.tracking")
    model.margin_model = payload.get("margin_model")
    model.section_policy = payload.get("section_policy")
    model.rescue_policy = payload.get("rescue_policy")
    return model, payload


def fitted_config(payload: dict) -> dict:
    """The config a model file's map was fitted under, as a mapping ({} if unreadable)."""
    try:
        fitted = yaml.safe_load(str(payload.get("config", ""))) or {}
    except yaml.YAMLError:
        return {}
    return fitted if isinstance(fitted, dict) else {}


def fitted_simulator(payload: dict) -> str | None:
    """The simulator a model file's map was fitted on, None if its config does not say."""
    sim = fitted_config(payload).get("simulation", {})
    return sim.get("simulator") if isinstance(sim, dict) else None


def carried_over(cfg: Config, payload: dict) -> str | None:
    """The note a stage prints where the model file was fitted on another plant than the one the
    config walks (a controller carried over: used, and said), else None."""
    fitted_on = fitted_simulator(payload)
    if fitted_on in (None, cfg.simulation.simulator):
        return None
    return (f"note: the map was fitted on the {fitted_on} simulator and walks the "
            f"{cfg.simulation.simulator} plant (a controller carried over)")


def check_heights(cfg: Config, box_dims: int, source: str) -> None:
    """One line (UserError) where ``cfg``'s controller cannot be told foothold heights: a map fitted
    on flat ground (``box_dims`` inputs, 3), or ``controller.adapt`` / ``choose: max-margin``, which
    learn or choose on flat-ground rows only."""
    if box_dims < 4:
        raise UserError(f"{source}: footholds with heights need a fit with sample.height_range "
                        "(this model file was fitted on flat ground)")
    if cfg.controller.adapt or cfg.controller.choose == "max-margin":
        raise UserError(f"{source}: footholds with heights need controller.adapt: false and "
                        "controller.choose: one-sided (both learn or choose on flat ground only)")


def make_controller(model, cfg: Config, viability=None, margins=None, gait_speed: float | None = None):
    """The config's deadbeat controller over a fitted map: (s, ref, fixed alpha) -> Decision.

    ``viability`` is the model file's valid-region classifier (None: search the whole box);
    ``margins`` its margin model (default: the one :func:`load_model_for` put on the map; where the
    file has none, the plant's margins being unreadable, the classifier's decision value,
    ``learn.viability.ClassifierMargin``), needed by ``controller.choose: max-margin``.
    ``controller.kind: exact`` root-finds on the simulator instead (the fit then only gives
    bounds; ``choose`` does not apply). ``controller.two_step`` and ``controller.filter`` wrap
    whichever decides.
    """
    c = cfg.controller
    if margins is None:
        margins = getattr(model, "margin_model", None)
    if c.choose == "max-margin" and c.kind == "fit" and margins is None and viability is not None:
        margins = ClassifierMargin(viability)  # no readable margins on this plant: the classifier's
    if c.choose == "max-margin" and c.kind == "fit" and margins is None:
        raise ConfigError("controller.choose: max-margin needs a margin model or a valid-region "
                          "classifier in the model file; refit with deadbeat fit (fit.classifier: svm) "
                          "or use one-sided")
    inner = _base_controller(model, cfg, viability, margins, gait_speed)
    if c.outside_fit == "exact" and c.kind == "fit":
        bounds = bounds_from_box(model.box.low, model.box.high)
        from_state = _FromState(cfg, bounds) if cfg.simulation.simulator in FROM_STATE else None
        inner = OutsideFitController(inner, _exact_controller(cfg, bounds),
                                     (float(model.box.low[0]), float(model.box.high[0])), from_state)
    if c.two_step:
        inner = TwoStepController(inner)
    if c.swing_guard and c.kind == "fit":
        inner = SwingGuard(inner, _FromState(cfg, bounds_from_box(model.box.low, model.box.high)),
                           float(model.box.high[1]))
    if c.filter == "kalman":
        inner = FilteredController(inner, model, c.sensor_noise, c.process_noise, c.filter_gate)
    policy = _policy_at(model, "section_policy", c.sections, "controller.sections", "section maps")
    rescue = _policy_at(model, "rescue_policy", c.rescue.sections, "controller.rescue.sections",
                        "recovery maps")
    if policy is not None or rescue is not None:
        inner = WithSections(inner, policy, rescue)
    return inner


def _policy_at(model, attribute: str, times, field: str, what: str):
    """The model file's policy ``attribute`` with maps at ``times`` (None: the config asks for none);
    a ConfigError naming ``field`` where the file has no maps at these times."""
    if not times:
        return None
    policy = getattr(model, attribute, None)
    if policy is None or sorted(policy.maps) != sorted(float(t) for t in times):
        raise ConfigError(f"{field}: {list(times)}: the model file has no {what} at these times; "
                          f"refit with deadbeat fit (it fits them when {field} is set)")
    return policy


def _base_controller(model, cfg: Config, viability, margins, gait_speed: float | None = None):
    bounds = bounds_from_box(model.box.low, model.box.high)
    c = cfg.controller
    if c.kind == "exact":
        return _exact_controller(cfg, bounds)
    if c.kind == "hzd":
        raise ConfigError("controller.kind: hzd walks a plant of its own: deadbeat scenario "
                          "perturbation | tracking and deadbeat robustness take it, this command does not")
    if c.kind in PEER_KINDS:
        return peer_controller(cfg, bounds, gait_speed)
    if c.adapt:
        return AdaptiveController(AdaptiveStepMap(model, window=c.adapt_window, sigma=c.adapt_sigma,
                                                  noise=c.adapt_noise), cfg, bounds, viability, margins)
    return fit_controller(model, cfg, bounds, viability, margins)


def _exact_controller(cfg: Config, bounds):
    """Root finding on the model's simulator (``scenarios/exact.py``): (s, ref, fixed, h) -> Decision."""
    bp, st = build(cfg)
    F = sim_map(bp, st)
    c = cfg.controller

    def exact(speed: float, ref: float, fixed: float | None = None, height: float = 0.0):
        return exact_decide(bp, st, speed, ref, nominal_foot_placement=cfg.nominal.foot_placement,
                            nominal_push_off=cfg.nominal.push_off, bounds=bounds,
                            fixed_foot_placement=fixed, rule=c.one_sided_rule,
                            step_map=F if height == 0.0 else lambda s, a, p: F(s, a, p, height))

    return exact


#: rad and rad/s: a mid-stance state whose controlled joints are further than this from the 1-D
#: map's section (``sim.step.mid_stance_state``: the gait's posture, the joints at rest) is off it
OFF_SECTION = 0.01
#: the simulators on which a state off the section is decided on the model's compiled plant: where
#: that plant is the one the fit was sampled on. On MuJoCo the fit (MuJoCo's own steps) decides
#: there too: the compiled model is another plant, and deciding on it cost steps (hardware.yaml:
#: 83 -> 47 steps per fall at 8 N s, 9,946 -> 29 under sensor noise; docs/robust-walking.md)
FROM_STATE = frozenset({"fast"})


class _FromState:
    """Root finding on the model's compiled plant from a whole mid-stance state: ``(th, thd, ref,
    fixed, h) -> Decision``, and whether a state is off the 1-D map's section (:data:`OFF_SECTION`)."""

    def __init__(self, cfg: Config, bounds):
        from ..sim.fast import CompiledPlant  # noqa: PLC0415

        self.bp, self.st = build(cfg)
        self.plant = CompiledPlant.of(self.bp, self.st)
        self.cfg, self.bounds = cfg, bounds

    def off_section(self, th: np.ndarray, thd: np.ndarray) -> bool:
        th0, _ = mid_stance_state(self.st, float(thd[1]))
        c = list(FIVE_LINK.controlled)
        return max(np.max(np.abs(th[c] - th0[c])), np.max(np.abs(thd[c]))) > OFF_SECTION

    def __call__(self, th: np.ndarray, thd: np.ndarray, ref: float, fixed: float | None = None,
                 height: float = 0.0) -> Decision:
        def F(s: float, a: float, p: float, h: float = height) -> float:
            rates = thd.copy()
            rates[1] = s
            r = self.plant.step(th, rates, a, p, dh=h)
            return r.next_speed if r.ok else math.nan

        n = self.cfg.nominal
        return exact_decide(self.bp, self.st, float(thd[1]), ref, nominal_foot_placement=n.foot_placement,
                            nominal_push_off=n.push_off, bounds=self.bounds, fixed_foot_placement=fixed,
                            rule=self.cfg.controller.one_sided_rule, step_map=F)


def peer_controller(cfg: Config, bounds, gait_speed: float | None) -> PeerController:
    """``controller.kind``'s foot-placement law (``control/peers.py``) on the LIP of the gait step
    from ``gait_speed`` at the nominal controls, stepped once on the model's simulator."""
    if gait_speed is None or not math.isfinite(gait_speed):
        raise ConfigError(f"controller.kind: {cfg.controller.kind} needs the gait's mid-stance speed "
                          "(run deadbeat gait first, or set scenarios.reference_speed)")
    bp, st = build(cfg)
    n = cfg.nominal
    step = step_from_speed(bp, st, gait_speed, n.foot_placement, n.push_off)
    try:
        pend = pendulum_of(bp, step, mid_stance_state(st, gait_speed))
    except ValueError as exc:
        raise ConfigError(f"controller.kind: {cfg.controller.kind}: {exc} from the mid-stance speed "
                          f"{gait_speed:g} rad/s at the nominal controls") from None
    kind = cfg.controller.kind
    return PeerController(kind, pend, LAWS[kind](pend), bp, cfg.control, bounds, n.push_off)


class AdaptiveController:
    """The deadbeat controller on an online-corrected map (``controller.adapt``, learn/online.py):
    decides like :func:`fit_controller`; :meth:`observe` learns from the step the plant took and
    returns the map's error at it before and after the update (rad/s)."""

    def __init__(self, adaptive, cfg: Config, bounds, viability=None, margins=None):
        self.map = adaptive
        self._decide = fit_controller(adaptive, cfg, bounds, viability, margins)

    def __call__(self, speed: float, ref: float, fixed: float | None = None, height: float = 0.0):
        return self._decide(speed, ref, fixed, height)

    def observe(self, x: np.ndarray, next_speed: float) -> tuple[float, float]:
        before = self.map.mean(*x) - next_speed
        self.map.observe(x, next_speed)
        return before, self.map.mean(*x) - next_speed


def fit_controller(model, cfg: Config, bounds, viability=None, margins=None):
    """Eqs. 12-15 on any map with the ``control.deadbeat.StepMap`` interface, with the config's
    refinement, side rule and valid-probability margins: (s, ref, fixed alpha) -> Decision.
    With ``margins`` (a margin model) and ``controller.choose: max-margin``, the safest member of
    the family that reaches the target (``control/maxmargin.py``); without, the one-sided rule."""
    c = cfg.controller
    kw = dict(nominal_foot_placement=cfg.nominal.foot_placement, nominal_push_off=cfg.nominal.push_off,
              bounds=bounds, refinement=c.refinement, gain=c.gain, tolerance=c.tolerance,
              max_iterations=c.max_iterations, rule=c.one_sided_rule, viability=viability,
              valid_probability=c.valid_probability)
    if c.choose == "max-margin" and margins is not None:
        means = map_means(model)

        def safest(speed: float, ref: float, fixed: float | None = None, height: float = 0.0):
            if height != 0.0:
                raise ValueError("controller.choose: max-margin decides on flat ground only; "
                                 "use one-sided for footholds with heights")
            return decide_max_margin(model, means, margins, speed, ref, fixed_foot_placement=fixed, **kw)

        return safest

    def controller(speed: float, ref: float, fixed: float | None = None, height: float = 0.0):
        m, v = at_height(model, viability, height)
        return decide(m, speed, ref, fixed_foot_placement=fixed, **{**kw, "viability": v})

    return controller


#: the Kalman filter's GP variance (``map_variance``) is exact up to this many training rows, and
#: beyond it conditioned on the ``LOCAL_VARIANCE_ROWS`` most correlated ones
EXACT_VARIANCE_ROWS = 512
LOCAL_VARIANCE_ROWS = 64


def _fast_gp(model):
    """The fitted map's precomputed GP (``learn.gp.FastGP``), or None (no GP, or another map)."""
    return getattr(model, "_fast", None) if hasattr(model, "gp") and hasattr(model, "target") else None


def _kernel_rows(fast, X: np.ndarray) -> np.ndarray:
    """The fitted GP's test-train covariances ``C k(x, X_train)`` at the rows of X (N, n; 3-column
    rows are flat ground for a fit with foothold heights)."""
    X = with_height(X, len(fast.box.low))
    z = (X - fast.box.low) / (fast.box.high - fast.box.low) / fast.ls
    r = cdist(z, fast.X)
    if fast.rbf:
        return fast.const * np.exp(-0.5 * r * r)
    r *= math.sqrt(5.0)
    return fast.const * (1.0 + r + r * r / 3.0) * np.exp(-r)


def map_means(model) -> Callable[[np.ndarray], np.ndarray]:
    """``F_bar`` at N rows at once, for max-margin's family: the fitted map's GP in one vectorised
    pass (the same formula as ``learn.gp.FastGP``, to rounding), or ``model.mean`` row by row."""
    fast = _fast_gp(model)
    if fast is None:
        return lambda X: np.array([model.mean(*x) for x in np.atleast_2d(X)])
    c = np.asarray(model.affine.coef_, dtype=float)

    def means(X: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(X)
        s = X[:, 0]
        aff = (c[0] + c[1] * s + c[2] * s * s + (c[3] + c[4] * s + c[5] * s * s) * X[:, 1]
               + (c[6] + c[7] * s + c[8] * s * s) * X[:, 2])
        if len(c) > 9 and X.shape[1] > 3:  # the height drift h (b0 + b1 s) of a 4-D fit
            aff = aff + X[:, 3] * (c[9] + c[10] * s)
        g = fast.y_std * (_kernel_rows(fast, X) @ fast.alpha) + fast.y_mean
        if model.target == "speed":
            return aff + g
        return -np.sqrt(np.maximum(aff * aff + g, 0.0))

    return means


def map_variance(model, neighbours: int = LOCAL_VARIANCE_ROWS,
                 exact_up_to: int = EXACT_VARIANCE_ROWS) -> Callable[..., float]:
    """``var(s, a, p, mean, h=0)``: the fitted GP's predictive variance of the next speed (rad/s)^2 at one
    point (as ``StepMapModel.predict``'s std, white noise included, first-order in the speed for the
    ``energy`` target); 0 for a map without a GP. An adaptive map's is its fitted map's. A GP of more
    than ``exact_up_to`` training rows gives the variance conditioned on its ``neighbours`` most
    correlated rows (``learn.local_variance``: an upper bound, 9 % above the exact one at the median
    on robust.yaml's 1,783 rows, in a tenth of the time)."""
    base = getattr(model, "model", model)
    fast = _fast_gp(base)
    if fast is None:
        return lambda s, a, p, mean, h=0.0: 0.0
    gpr = base.gp.gpr_
    white = float(gpr.kernel_.k2.noise_level) if hasattr(gpr.kernel_.k2, "noise_level") else 0.0
    L = gpr.L_
    jitter = float(np.ravel(gpr.alpha)[0])
    exact = len(fast.X) <= exact_up_to

    def var(s: float, a: float, p: float, mean: float, h: float = 0.0) -> float:
        k = _kernel_rows(fast, np.array([[s, a, p, h]] if h != 0.0 else [[s, a, p]]))[0]
        if exact:
            v = solve_triangular(L, k, lower=True, check_finite=False)
            g = fast.const + white - float(v @ v)
        else:
            g = local_variance(k, fast.X, neighbours, fast.const, white, jitter, bool(fast.rbf))
        g_var = max(g, 0.0) * fast.y_std ** 2
        per = 1.0 if base.target == "speed" else max(2.0 * abs(mean), 1e-12)
        return g_var / (per * per)

    return var


class _Wrapper:
    """A controller around another: what it does not define (``observe``, ``section_policy``,
    ``map``...) is the inner controller's, so the closed loop sees the inner one's abilities."""

    inner: object

    def __getattr__(self, name: str):
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)


class OutsideFitController(_Wrapper):
    """``controller.outside_fit: exact``: the fit's decision where the fit holds, root finding on
    the model outside it: at a speed outside the fit's sampled speed range (after a large push the
    walker may reach mid-stance far slower than any sampled step, where the fit only
    extrapolates) on the model's simulator, and from a mid-stance state off the 1-D map's section
    (``from_state``: the posture a recovery ends in, or tracking errors a push leaves under
    computed torque; the map was sampled on the section) on the model's compiled plant from that
    state, when the closed loop says it (``sees_state``). The state holds for the decision's calls
    at the speed of its first (a two-step plan's first legs), not for a plan's later steps."""

    def __init__(self, inner, exact, speed_range: tuple[float, float], from_state=None):
        self.inner, self.exact, self.from_state = inner, exact, from_state
        self.low, self.high = min(speed_range), max(speed_range)
        self._state = None
        self._speed = None

    def sees_state(self, th: np.ndarray, thd: np.ndarray) -> None:
        self._state, self._speed = (th, thd), None

    def __call__(self, speed: float, ref: float, fixed: float | None = None,
                 height: float = 0.0) -> Decision:
        if not self.low <= speed <= self.high:
            return self.exact(speed, ref, fixed, height)
        if self._state is not None and self.from_state is not None:
            if self._speed is None:
                self._speed = speed
            if speed == self._speed:
                th, thd = self._state[0], self._state[1].copy()
                thd[1] = speed
                if self.from_state.off_section(th, thd):
                    return self.from_state(th, thd, ref, fixed, height)
        return ask(self.inner, speed, ref, fixed, height)


#: the swing guard's search: foot placements GUARD_STEP apart (rad) from the decision's up to the
#: fit's box, the first at which the model's step walks, then GUARD_MARGIN past it where that walks
#: too (the scuff's edge on the robot lies within about 0.01 rad of the model's: docs/hardware.md)
GUARD_STEP = 0.005
GUARD_MARGIN = 0.01


class SwingGuard(_Wrapper):
    """``controller.swing_guard``: the inner decision, checked from the mid-stance state the robot
    reads (``sees_state``, its speed as measured) when it is off the 1-D map's section
    (:data:`OFF_SECTION`), on the model's compiled plant (``model``: a :class:`_FromState`). Where
    that step fails by ``swing_too_short`` (after a push the stance leg is fast and the joints off
    their posture, and a small foot placement lets the swing foot scuff the floor), the foot is
    placed further (the push-off kept): :data:`GUARD_MARGIN` past the first foot placement,
    :data:`GUARD_STEP` apart up to ``high`` (the fit's box), at which the model's step walks.
    Never a fixed foot placement (stepping stones) or a foothold off flat ground; where no foot
    placement walks on the model, the inner decision stands."""

    def __init__(self, inner, model: _FromState, high: float):
        self.inner, self.model, self.high = inner, model, high
        self._state = None

    def sees_state(self, th: np.ndarray, thd: np.ndarray) -> None:
        self._state = (th, thd)
        forward = getattr(self.inner, "sees_state", None)
        if forward is not None:
            forward(th, thd)

    def _fails(self, th: np.ndarray, thd: np.ndarray, a: float, p: float) -> Failure:
        return self.model.plant.step(th, thd, a, p).failure

    def __call__(self, speed: float, ref: float, fixed: float | None = None,
                 height: float = 0.0) -> Decision:
        d = ask(self.inner, speed, ref, fixed, height)
        state, self._state = self._state, None  # the state holds for this step's decision only
        if state is None or fixed is not None or height != 0.0:
            return d
        th, thd = state  # as measured: the speed too, not a filter's estimate (the scuff is the state's)
        p = d.push_off
        if (not self.model.off_section(th, thd)
                or self._fails(th, thd, d.foot_placement, p) != Failure.SWING_TOO_SHORT):
            return d
        a = further_foot_placement(lambda a: self._fails(th, thd, a, p) == Failure.OK, d.foot_placement,
                                   self.high)
        return d if a is None else dataclasses.replace(d, foot_placement=a)


def further_foot_placement(walks: Callable[[float], bool], start: float, high: float) -> float | None:
    """The swing guard's search: :data:`GUARD_MARGIN` past the first foot placement above ``start``,
    :data:`GUARD_STEP` apart up to ``high``, at which ``walks`` (that one itself where the margin
    does not walk); None where none does."""
    for a in np.arange(start + GUARD_STEP, high + 1e-12, GUARD_STEP):
        if walks(float(a)):
            far = min(float(a) + GUARD_MARGIN, high)
            return far if walks(far) else float(a)
    return None


class TwoStepController(_Wrapper):
    """``controller.two_step``: the inner controller's decision where it reaches the reference,
    else the first leg of a two-step plan (``control/twostep.py``); a fixed foot placement
    (stepping stones) leaves no second leg to plan, so it decides in one step."""

    def __init__(self, inner):
        self.inner = inner

    def __call__(self, speed: float, ref: float, fixed: float | None = None,
                 height: float = 0.0) -> Decision:
        if fixed is not None:
            return ask(self.inner, speed, ref, fixed, height)
        # the second leg's foothold is not known yet: it is planned on flat ground
        return two_step(lambda s, r: ask(self.inner, s, r, None, height), speed, ref,
                        second_leg=lambda s, r: self.inner(s, r, None))


class FilteredController(_Wrapper):
    """``controller.filter: kalman``: decides on the Kalman estimate of the mid-stance speed
    (``control/filter.py``, Kalman 1960) instead of the measurement. After each decision it
    predicts the next mid-stance speed on the map at (estimate, decided controls), with variance
    ``(dF/ds)^2 P + var_GP + process_noise^2``; the next call fuses that prediction with the
    measurement (variance ``sensor_noise^2``). :meth:`reset` forgets the belief (a new walk);
    ``Decision.estimated_speed`` is the speed decided on, ``microseconds`` includes the filter.
    ``gate`` (``controller.filter_gate``): the validation gate of ``control.filter.update``."""

    #: the step in speed of the central difference dF/ds (rad/s)
    SLOPE_STEP = 1e-4

    def __init__(self, inner, model, sensor_noise: float, process_noise: float,
                 gate: float | None = None):
        self.inner = inner
        self.map = getattr(inner, "map", model)  # an adaptive controller's corrected map
        self.sensor_noise, self.process_noise = float(sensor_noise), float(process_noise)
        self.gate = gate
        self._variance = map_variance(model)
        self.prior: kalman.Estimate | None = None

    def reset(self) -> None:
        self.prior = None

    def __call__(self, speed: float, ref: float, fixed: float | None = None,
                 height: float = 0.0) -> Decision:
        t0 = time.perf_counter()
        est = kalman.update(self.prior, speed, self.sensor_noise, self.gate)
        d = ask(self.inner, est.mean, ref, fixed, height)
        self.prior = self._predict(est, d, height)
        return dataclasses.replace(d, estimated_speed=est.mean,
                                   microseconds=(time.perf_counter() - t0) * 1e6)

    def _predict(self, est: kalman.Estimate, d: Decision, height: float = 0.0) -> kalman.Estimate | None:
        a, p = d.foot_placement, d.push_off
        if not (math.isfinite(a) and math.isfinite(p)):
            return None
        m, h = at_height(self.map, None, height)[0].mean, self.SLOPE_STEP
        mean = m(est.mean, a, p)
        slope = (m(est.mean + h, a, p) - m(est.mean - h, a, p)) / (2 * h)
        if not (math.isfinite(mean) and math.isfinite(slope)):
            return None
        return kalman.predict(est, mean, slope, self._variance(est.mean, a, p, mean, height),
                              self.process_noise)
