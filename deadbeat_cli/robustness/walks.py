"""Walks of one controller on the config's plant under one disturbance (the robustness study's unit).

A walk is the closed loop of ``scenarios.loop``, ``x_{k+1} = P_plant(x_k, decide(s_k + noise_k),
push_k)`` on the full mid-stance state ``x`` (eq. 9), each step simulated by the plant
``simulation.simulator`` names (``sim.build.simulated_plant``: the reference, the compiled one or
MuJoCo) with the disturbance of that step; the controller sees the mid-stance speed ``s = th1dot``
only. A disturbance a plant cannot take is refused before any walk (:func:`check_plant`).
Under ideal tracking, and under matched computed torque without a push, ``x``
stays on the 1-D map's section (eq. 10); a push under computed torque leaves tracking errors that
the next step inherits.
A disturbance draws, per walk, everything random up front from a seed that depends on
(study seed, disturbance, magnitude, walk) and not on the controller, so every controller meets
the same sequence of pushes, noise and plants (:data:`DISTURBANCES`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..config import Config, RobustnessConfig, closed_form
from ..control.footholds import ask
from ..errors import ConfigError, NoFixedPointError
from ..model.kinematics import Biped
from ..scenarios.loop import Controller, closed_loop
from ..sim.build import build, simulated_plant
from ..sim.fast import NO_PUSH, CompiledPlant
from ..sim.gait import bracketed_root, periodic_residual
from ..sim.plant import PUSH_BACKENDS, TERRAIN_BACKENDS, Plant, make_plant
from ..sim.step import StepSettings

#: failure code of a walk whose controller returned controls that are not finite numbers
CONTROLLER_FAILED = 100


@dataclass(frozen=True)
class Draws:
    """One walk's disturbance: per-step sensor noise (rad/s) and pushes (impulse N s, height above the
    hip m, time after mid-stance s), and the plant's scale factors on (torso, thigh, calf) masses
    and COM offsets (ones: the model itself); on uneven ground each step's next foothold height
    over the stance foot (m) and whether the controller is told it (``lookahead``) or walks blind."""

    noise: np.ndarray  # (steps,)
    pushes: np.ndarray  # (steps, 3)
    scales: np.ndarray  # (6,): m0, m1, m2, c0, c1, c2
    heights: np.ndarray | None = None  # (steps,)
    lookahead: bool = True


def _pushes(rng: np.random.Generator, std: float, height: float, step_time: float, n: int) -> np.ndarray:
    """``n`` pushes of N(0, std) N s at ``height`` and uniform times in ``[0, step_time)``."""
    imp = rng.normal(0.0, std, n) if std > 0 else np.zeros(n)
    return np.column_stack([imp, np.full(n, height), rng.uniform(0.0, step_time, n)])


def push(rc: RobustnessConfig, m: float, rng: np.random.Generator, n: int, step_time: float) -> Draws:
    return Draws(np.zeros(n), _pushes(rng, m, rc.push_height, step_time, n), np.ones(6))


def sensor(rc: RobustnessConfig, m: float, rng: np.random.Generator, n: int, step_time: float) -> Draws:
    return Draws(rng.normal(0.0, m, n), np.tile(NO_PUSH, (n, 1)), np.ones(6))


def mismatch(rc: RobustnessConfig, m: float, rng: np.random.Generator, n: int, step_time: float) -> Draws:
    scales = rng.uniform(1.0 - m, 1.0 + m, 6)
    return Draws(np.zeros(n), _pushes(rng, rc.mismatch_push, rc.push_height, step_time, n), scales)


def terrain(rc: RobustnessConfig, m: float, rng: np.random.Generator, n: int, step_time: float) -> Draws:
    """Rough ground: each foothold ``N(0, m)`` m above the last (the map's input ``dh``; Byl and
    Tedrake, IJRR 2009, draw their rough terrain per step), the controller told the next one (one
    step of look-ahead, as a camera gives)."""
    return Draws(np.zeros(n), np.tile(NO_PUSH, (n, 1)), np.ones(6), heights=rng.normal(0.0, m, n))


def terrain_blind(rc: RobustnessConfig, m: float, rng: np.random.Generator, n: int,
                  step_time: float) -> Draws:
    """The same ground as :func:`terrain` (the same draws), the controller deciding as if it were flat."""
    return dataclasses.replace(terrain(rc, m, rng, n, step_time), lookahead=False)


DisturbanceFn = Callable[[RobustnessConfig, float, np.random.Generator, int, float], Draws]
#: name -> per-walk draws; the code (index) enters the walks' seeds
DISTURBANCES: dict[str, DisturbanceFn] = {"push": push, "sensor": sensor, "mismatch": mismatch,
                                          "terrain": terrain, "terrain_blind": terrain_blind}
#: disturbances whose walk is a Markov chain on the mid-stance speed (fresh draws every step); a
#: mismatched plant is a hidden parameter fixed for the whole walk, so it is not
MARKOV = ("push", "sensor", "terrain", "terrain_blind")
#: disturbances that draw another's sequence (blind walks meet the look-ahead walks' ground)
SAME_DRAWS = {"terrain_blind": "terrain"}


def magnitudes(cfg: Config, disturbance: str) -> tuple[float, ...]:
    """The disturbance's magnitudes in the config (none for terrain on flat ground)."""
    rc = cfg.robustness
    return tuple(getattr(rc, SAME_DRAWS.get(disturbance, disturbance)) or ())


def active_disturbances(cfg: Config) -> list[str]:
    """The disturbances the study walks: those with magnitudes."""
    return [d for d in DISTURBANCES if magnitudes(cfg, d)]


def disturbance_code(disturbance: str) -> int:
    """The code that enters the seeds: blind walks share the look-ahead walks'."""
    return list(DISTURBANCES).index(SAME_DRAWS.get(disturbance, disturbance))


def walk_rng(seed: int, disturbance: str, magnitude_index: int, walk: int) -> np.random.Generator:
    return np.random.default_rng([seed, disturbance_code(disturbance), magnitude_index, walk])


def walk_stream(seed: int, disturbance: str, magnitude_index: int, walk: int) -> int:
    """The hardware sensors' noise stream of one walk (``MujocoPlant.first_carry``): a nonzero
    integer from the same (study seed, disturbance, magnitude, walk) as :func:`walk_rng`, so the
    walks of a study meet independent sensor noise and every controller the same."""
    key = [seed, disturbance_code(disturbance), magnitude_index, walk]
    return 1 + int(np.random.SeedSequence(key).generate_state(1, np.uint32)[0])


def mismatched(bp: Biped, scales: np.ndarray) -> Biped:
    """The biped with its segment masses and COM offsets scaled (a COM stays within its link)."""
    p = bp.params
    m0, m1, m2, c0, c1, c2 = scales
    q = dataclasses.replace(p, m0=p.m0 * m0, m1=p.m1 * m1, m2=p.m2 * m2, c0=min(p.c0 * c0, p.l0),
                            c1=min(p.c1 * c1, p.l1), c2=min(p.c2 * c2, p.l2))
    return Biped.from_params(q)


def plant_for(plant: Plant, bp: Biped, st: StepSettings, model: Biped, scales: np.ndarray) -> Plant:
    """The plant of one walk: ``plant`` (the config's, simulating ``bp``), or the mismatched biped on
    the same backend under the model's settings ``st`` (the push-off command stays a fraction of the
    *model's* M sqrt(g L), as a controller would send it; on MuJoCo a model built from the scaled
    links, its controller's torques still computed on ``model``)."""
    if np.all(scales == 1.0):
        return plant
    return make_plant(mismatched(bp, scales), st, metrics=True, model=model)


def pushes_of(cfg: Config, disturbance: str) -> bool:
    """Whether the walks of ``disturbance`` push the torso within a step (any nonzero magnitude)."""
    rc = cfg.robustness
    if disturbance == "push":
        return any(m > 0 for m in magnitudes(cfg, disturbance))
    return disturbance == "mismatch" and rc.mismatch_push > 0


def check_plant(cfg: Config) -> None:
    """A ConfigError (one line) where a disturbance of the study cannot be walked on the config's
    plant: pushes within a step on the reference simulator, footholds with heights on MuJoCo's
    flat floor. Checked before any walk (nothing is substituted)."""
    sim = cfg.simulation.simulator
    for d in active_disturbances(cfg):
        if pushes_of(cfg, d) and sim not in PUSH_BACKENDS:
            field = "robustness.mismatch_push" if d == "mismatch" else "robustness.push"
            raise ConfigError(f"{field}: a push within the step needs simulation.simulator: "
                              f"{' or '.join(sorted(PUSH_BACKENDS))} (the plant here is {sim}); "
                              f"set it to null (or 0) or change the simulator")
        if d in ("terrain", "terrain_blind") and sim not in TERRAIN_BACKENDS:
            raise ConfigError(f"robustness.terrain: footholds with heights need simulation.simulator: "
                              f"{' or '.join(sorted(TERRAIN_BACKENDS))} ({sim}'s floor is flat); "
                              "set it to null or change the simulator")


@dataclass(frozen=True)
class Walk:
    """One walk: ``steps`` taken (the step it fell on counts), whether it ``failed`` and how
    (``failure``: sim.step.Failure code, or CONTROLLER_FAILED), and per step that succeeded: the
    next-speed error (rad/s), the inputs (the plant's true speed and the decided controls), step
    time and length, and the energy spent (J: the joints' positive work plus the push-off's work;
    NaN unless the plant computes work, ``CompiledPlant.of(..., work=True)``) and the peak |torque|
    over its joints and steps (N m; NaN if none succeeded). ``fall``: the step it fell on, its
    inputs (the true speed it started from and the decided controls; NaN controls where the
    controller gave none), so that the fall can be stepped again (None: no fall)."""

    steps: int
    failed: bool
    failure: int
    errors: np.ndarray
    inputs: np.ndarray  # (successful steps, 3)
    step_time: np.ndarray
    step_length: np.ndarray
    energy: np.ndarray
    peak_torque: float = math.nan
    fall: np.ndarray | None = None


def walk(plant: Plant, controller: Controller, start: float, reference: float,
         draws: Draws, stream: int = 0) -> Walk:
    """Walk from mid-stance speed ``start`` toward ``reference`` until a fall or ``len(draws.noise)``
    steps (``scenarios.loop``); the controller sees the speed plus that step's sensor noise. A
    controller with a belief about the speed (``reset``: a filtering one) starts the walk afresh.
    On a plant with a robot's sensors (``hardware:``) they draw from noise stream ``stream``
    (:func:`walk_stream`: one per walk, the same for every controller)."""
    if hasattr(controller, "reset"):
        controller.reset()
    errors, rows, times, lengths, energy = [], [], [], [], []
    steps, failure, peak, fall = 0, 0, math.nan, None
    for st in closed_loop(plant, controller, start, [reference] * len(draws.noise),
                          noise=draws.noise, pushes=draws.pushes, heights=draws.heights,
                          lookahead=draws.lookahead, stream=stream):
        steps = st.index + 1
        r = st.result
        if r is None or not r.ok:
            failure = CONTROLLER_FAILED if r is None else int(r.failure)
            fall = st.inputs
            break
        rows.append(st.inputs)
        times.append(r.step_time)
        lengths.append(r.step_length)
        energy.append(r.positive_work + r.push_off_work)
        errors.append(r.next_speed - reference)
        peak = float(np.fmax(peak, np.nanmax(np.abs(r.peak_torque), initial=math.nan)))
    return Walk(steps, failure != 0, failure, np.array(errors), np.array(rows).reshape(-1, 3),
                np.array(times), np.array(lengths), np.array(energy), peak, fall)


def markov_step(plant: Plant, controller: Controller, reference: float, rc: RobustnessConfig,
                disturbance: str, magnitude: float, step_time: float
                ) -> Callable[[np.ndarray, np.random.Generator], np.ndarray]:
    """``step(speeds, rng)`` for ``markov.estimate_chain``: one disturbed closed-loop step from each
    start speed (NaN where it falls); the disturbance is drawn fresh from ``rng`` for each start."""
    fn = DISTURBANCES[disturbance]
    sensors = getattr(plant, "first_carry", None)  # hardware: fresh sensor noise per start
    sensed = sensors is not None and sensors(1) is not None

    def step(speeds: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        d = fn(rc, magnitude, rng, len(speeds), step_time)
        h = np.zeros(len(speeds)) if d.heights is None else d.heights
        x = np.empty((len(speeds), 3 if d.heights is None else 4))
        for i, s in enumerate(speeds):
            dec = ask(controller, float(s + d.noise[i]), reference, None, float(h[i]) if d.lookahead else 0.0)
            x[i, :3] = (s, dec.foot_placement, dec.push_off)
        if d.heights is not None:
            x[:, 3] = h
        bad = ~np.all(np.isfinite(x), axis=1)
        x[bad, :3] = (-1.0, 0.3, 0.0)  # a placeholder step whose outcome is discarded
        streams = rng.integers(1, 2**53, len(speeds)) if sensed else None
        nxt = _next_speeds(plant, x, d.pushes, streams)
        nxt[bad] = math.nan
        return nxt

    return step


def _next_speeds(plant: Plant, x: np.ndarray, pushes: np.ndarray,
                 streams: np.ndarray | None = None) -> np.ndarray:
    """The next mid-stance speed of one step from each row of ``x`` (speed, foot placement, push-off
    [, foothold height]) with that row's push, NaN where it fails: the compiled plant's batch, or
    one ``Plant.step`` per row on another backend (under ``hardware:`` each row's sensors on its
    noise stream of ``streams``)."""
    if isinstance(plant, CompiledPlant):
        return plant.steps(x, pushes).next_speed
    nxt = np.full(len(x), math.nan)
    for i, row in enumerate(x):
        carry = {} if streams is None else {"carry": plant.first_carry(int(streams[i]))}
        r = plant.step(*plant.mid_stance(float(row[0])), float(row[1]), float(row[2]),
                       push=None if not np.any(pushes[i]) else pushes[i],
                       dh=float(row[3]) if len(row) > 3 else 0.0, **carry)
        if r.ok:
            nxt[i] = r.next_speed
    return nxt


def recovery(plant: Plant, controller: Controller, starts: np.ndarray, reference: float,
             steps: int) -> np.ndarray:
    """Undisturbed walks of ``steps`` steps from each start: next speeds (len(starts), steps), NaN
    from a fall on."""
    out = np.full((len(starts), steps), math.nan)
    quiet = Draws(np.zeros(steps), np.tile(NO_PUSH, (steps, 1)), np.ones(6))
    for i, s0 in enumerate(starts):
        w = walk(plant, controller, float(s0), reference, quiet)
        out[i, :len(w.errors)] = reference + w.errors
    return out


def basin(starts: np.ndarray, recovered: np.ndarray, reference: float) -> list[float]:
    """The contiguous run of recovered start speeds around ``reference``: [low, high] (rad/s), or
    [nan, nan] when the start nearest the reference is not recovered."""
    i = int(np.argmin(np.abs(starts - reference)))
    if not recovered[i]:
        return [math.nan, math.nan]
    lo = hi = i
    while lo > 0 and recovered[lo - 1]:
        lo -= 1
    while hi < len(starts) - 1 and recovered[hi + 1]:
        hi += 1
    return [float(starts[lo]), float(starts[hi])]


def _no_gait(cfg: Config, a: float, p: float) -> NoFixedPointError:
    lo, hi = cfg.gait.speed_bracket
    return NoFixedPointError(f"robustness: no periodic gait at the nominal controls (foot placement "
                             f"{a:g}, push-off {p:g}) for mid-stance speeds in gait.speed_bracket "
                             f"[{lo:g}, {hi:g}] rad/s")


def _plant_gait(cfg: Config, a: float, p: float) -> tuple[float, float, float, float]:
    """:func:`periodic_gait` on the configured backend's own map, through the ``Plant`` protocol."""
    plant = simulated_plant(cfg)
    lo, hi = cfg.gait.speed_bracket
    s = bracketed_root(periodic_residual(plant, a, p), lo, hi, 9, 1e-10)
    if s is None:
        raise _no_gait(cfg, a, p)
    r = plant.step(*plant.mid_stance(s), a, p)
    return s, r.step_time, r.step_length, r.positive_work + r.push_off_work


def periodic_gait(cfg: Config) -> tuple[float, float, float, float]:
    """The periodic gait at the nominal controls (eq. 16): (mid-stance speed, step time, step length,
    energy per step). The walks start there and aim at it, so ``nominal`` walks from its fixed
    point: on the compiled plant by its batched map, on another backend (the reference, MuJoCo) by
    that plant's own steps."""

    a, p = cfg.nominal.foot_placement, cfg.nominal.push_off
    if not closed_form(cfg.simulation.simulator, cfg.hardware, cfg.simulation.max_slip):
        return _plant_gait(cfg, a, p)
    plant = CompiledPlant.of(*build(cfg), work=True)

    def residual(s: float) -> float:
        return float(plant.steps(np.array([s, a, p]), NO_PUSH).next_speed[0]) - s

    lo, hi = cfg.gait.speed_bracket
    s = bracketed_root(residual, lo, hi, 9, 1e-12)
    if s is None:
        raise _no_gait(cfg, a, p)
    r = plant.steps(np.array([s, a, p]), NO_PUSH)
    return s, float(r.step_time[0]), float(r.step_length[0]), float(r.positive_work[0] + r.push_off_work[0])
