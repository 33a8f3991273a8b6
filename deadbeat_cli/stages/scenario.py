"""``deadbeat scenario NAME``: a closed loop on the plant (paper 4.3-4.5); CSV, figure, GIF."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from ..config import AUTO, Config, config_to_dict, replace
from ..control.footholds import step_length_for
from ..errors import DataFileError, UserError
from ..io.tables import read_columns_csv, write_csv
from ..learn.gp import Box
from ..model.kinematics import Biped
from ..robot import resolve
from ..scenarios.controllers import (
    carried_over,
    check_heights,
    fitted_config,
    load_model_for,
    make_controller,
)
from ..scenarios.loop import Controller
from ..scenarios.runner import (
    ScenarioResult,
    StepRecord,
    random_stones,
    run_closed_loop,
    sinusoid_references,
)
from ..scenarios.terrain import Course, foot_placements, rough, stairs
from ..sim.build import build, build_plant, simulated_plant
from ..sim.plant import Plant, plant_name
from .common import Progress, quiet


def reference_speed(cfg: Config, gait_path: Path, explicit: bool) -> tuple[float, str]:
    """The gait's own mid-stance speed from gait.h5 (same tracking), else the config's.

    A gait file named explicitly must exist and be one; the default one is optional.
    """
    if not gait_path.is_file():
        if explicit:
            raise DataFileError(f"--gait: gait file not found: {gait_path}")
        return cfg.scenarios.reference_speed, "config"
    try:
        with h5py.File(gait_path, "r") as f:
            if f.attrs.get("format") != "deadbeat-gait":
                raise DataFileError(f"{gait_path}: not a deadbeat gait file")
            # a gait solved for its speed, or for the push-off that makes a given speed periodic
            if f.attrs.get("tracking") == cfg.control.tracking and \
                    f.attrs.get("solved_for") in ("mid_stance_speed", "push_off"):
                return float(f["metrics"].attrs["mid_stance_speed"]), str(gait_path)
    except (OSError, KeyError):
        if explicit:
            raise DataFileError(f"{gait_path}: unreadable gait file") from None
    return cfg.scenarios.reference_speed, "config"


#: the stepping-stone spread that ``scenarios.stone_foot_placement: auto`` looks for (rad): the
#: paper's 0.2, and at least 0.1
STONE_SPREAD = (0.2, 0.1)


def auto_stones(controller, ref: float, low: float, high: float, n: int = 41) -> tuple[float, float]:
    """Foot placements for the stepping stones inside the fitted valid region.

    At the reference speed, a foot placement is usable when the controller, told to place the foot
    there, reaches the reference (converged, not saturated, admitted by the valid-region classifier).
    The stones spread over the paper's 0.2 rad at the middle of the longest usable run, or over the
    whole run if it is shorter; a run under 0.1 rad is refused with the reason.
    """
    def usable(a: float) -> bool:
        d = controller(ref, ref, float(a))
        return d.converged and not d.saturated and d.viable

    grid = np.linspace(low, high, n)
    ok = np.array([usable(a) for a in grid])
    edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(np.int8), [0]])))
    runs = [(float(grid[i]), float(grid[j - 1])) for i, j in zip(edges[::2], edges[1::2], strict=True)]
    best = max(runs, key=lambda r: r[1] - r[0], default=None)
    if best is None or best[1] - best[0] < STONE_SPREAD[1] - 1e-12:
        width = 0.0 if best is None else best[1] - best[0]
        raise UserError(f"scenarios.stone_foot_placement: auto: at the reference speed {ref:.4g} rad/s "
                        f"the fitted valid region allows foot placements over {width:.3f} rad only; "
                        f"the stepping stones need at least {STONE_SPREAD[1]:g} rad: give "
                        "scenarios.stone_foot_placement explicitly or sample a larger box")
    mid, half = 0.5 * (best[0] + best[1]), 0.5 * min(STONE_SPREAD[0], best[1] - best[0])
    return mid - half, mid + half


def resolve_stones(cfg: Config, out: str | Path) -> Config:
    """``cfg`` (resolved) with ``scenarios.stone_foot_placement: auto`` chosen as the stepping-stone
    scenario would choose it from ``OUT/model.joblib`` and ``OUT/gait.h5`` (:func:`auto_stones`);
    unchanged when it is not auto, or ``out`` holds no fit of this robot."""
    cfg, out = resolve(cfg), Path(out)
    if cfg.scenarios.stone_foot_placement != AUTO or not (out / "model.joblib").is_file():
        return cfg
    model, payload = load_model_for(cfg, out / "model.joblib")
    if fitted_config(payload).get("model") != config_to_dict(cfg)["model"]:
        return cfg  # a fit of another robot says nothing about this one's valid region
    ref, _ = reference_speed(cfg, out / "gait.h5", explicit=False)
    span = auto_stones(make_controller(model, cfg, payload.get("valid_classifier"), gait_speed=ref), ref,
                       model.box.low[1], model.box.high[1])
    return replace(cfg, **{"scenarios.stone_foot_placement": [float(x) for x in span]})


@dataclass(frozen=True, eq=False)
class ScenarioSetup:
    """What a scenario's closed loops start from: the resolved config, the plant, the fitted map's
    controller factory (an adaptive controller starts each run from the fit alone), the reference
    speed, the training box and the controller's model of the robot (the landing geometry of
    footholds given as positions)."""

    cfg: Config
    plant: Plant
    new_controller: Callable[[], Controller]
    reference: float
    box: Box
    model_biped: Biped
    riser: float  # simulation.riser (m ahead of each stance foot)
    stones_file: str | Path | None
    plots: bool
    progress: Progress
    #: the controls the figures mark as nominal (default: the config's)
    nominal: tuple[float, float] | None = None

    @property
    def nominal_controls(self) -> tuple[float, float]:
        n = self.cfg.nominal
        return self.nominal if self.nominal is not None else (n.foot_placement, n.push_off)

    @property
    def step_length(self) -> float:
        """The flat-ground step (m) at the nominal foot placement: the courses' tread spacing."""
        return step_length_for(self.model_biped, self.cfg.control, float(self.cfg.nominal.foot_placement))


def _perturbation(s: ScenarioSetup) -> list[ScenarioResult]:
    """Paper 4.3: from each perturbed start speed back to the reference."""
    sc, runs = s.cfg.scenarios, []
    for s0 in sc.perturbation_speeds:
        s.progress(f"perturbation from {s0:g} rad/s")
        runs.append(run_closed_loop(s.plant, s.new_controller(), s0, [s.reference] * sc.perturbation_steps,
                                    name=f"start {s0:g}", dense=s.plots and not runs))  # first animated
    return runs


def _tracking(s: ScenarioSetup) -> list[ScenarioResult]:
    """Paper 4.4: a sinusoidal reference speed."""
    sc = s.cfg.scenarios
    refs = sinusoid_references(s.reference, sc.tracking_amplitude, sc.tracking_period, sc.tracking_steps)
    return [run_closed_loop(s.plant, s.new_controller(), s.reference, refs, name="tracking",
                            dense=s.plots)]


def _stepping_stones(s: ScenarioSetup) -> list[ScenarioResult]:
    """Paper 4.5: a foot placement given each step (stones from ``--stones`` or seeded at random),
    the speed held at the reference."""
    sc = s.cfg.scenarios
    controller = s.new_controller()
    lo, hi = s.box.low[1], s.box.high[1]
    if s.stones_file is not None:
        try:
            cols = read_columns_csv(s.stones_file, ["x"], optional=["h"])
            x = cols["x"]
            course = Course(np.array(x), np.array(cols.get("h", [0.0] * len(x))))
            if np.any(course.dh != 0.0):
                return [_walk_course(s, course, "stepping-stones", "--stones")]
            alphas = foot_placements(s.model_biped, s.cfg.control, course)
        except (OSError, ValueError) as exc:
            raise UserError(f"--stones: {exc}") from None
    else:
        span = sc.stone_foot_placement
        if span == AUTO:
            span = auto_stones(controller, s.reference, lo, hi)
            s.progress(f"stepping stones: foot placements in [{span[0]:.3f}, {span[1]:.3f}] rad "
                       "(auto: inside the fitted valid region)")
        alphas = random_stones(*span, sc.stones, sc.seed)
    _check_foot_placements(alphas, s.box, "--stones", "stone")
    return [run_closed_loop(s.plant, controller, s.reference, [s.reference] * len(alphas),
                            name="stepping-stones", foot_placements=alphas, dense=s.plots)]


def _check_foot_placements(alphas: list[float], box: Box, source: str, noun: str) -> None:
    """Every foot placement inside the training box, else one line naming the first that is not."""
    lo, hi = box.low[1], box.high[1]
    for i, a in enumerate(alphas):
        if not lo <= a <= hi:
            raise UserError(f"{source}: {noun} {i + 1} asks for foot placement {a:.4f} rad; "
                            f"allowed: {lo:g}..{hi:g} rad (the training box)")


def _walk_course(s: ScenarioSetup, course: Course, name: str, source: str) -> ScenarioResult:
    """Walk a course of footholds with heights: each step's foot placement lands on the next
    foothold (geometry), the push-off holds the reference on the map at that height."""
    box = s.box
    check_heights(s.cfg, len(box.low), source)
    hlo, hhi = float(box.low[3]), float(box.high[3])
    for i, dh in enumerate(course.dh):
        if not hlo - 1e-12 <= dh <= hhi + 1e-12:
            raise UserError(f"{source}: step {i + 1} is {dh * 100:+.3g} cm up; allowed: "
                            f"{hlo * 100:+.3g}..{hhi * 100:+.3g} cm (sample.height_range of the fit)")
    try:
        alphas = foot_placements(s.model_biped, s.cfg.control, course)
    except ValueError as exc:
        raise UserError(f"{source}: {exc}") from None
    _check_foot_placements(alphas, box, source, "step")
    return run_closed_loop(s.plant, s.new_controller(), s.reference, [s.reference] * len(alphas),
                           name=name, foot_placements=alphas, heights=list(course.dh),
                           footholds=course.footholds, dense=s.plots)


def _stairs(s: ScenarioSetup) -> list[ScenarioResult]:
    """``scenarios.stair_count`` steps up by ``stair_rise``, then as many down (issue 24)."""
    sc = s.cfg.scenarios
    course = stairs(s.step_length, sc.stair_rise, sc.stair_count)
    return [_walk_course(s, course, "stairs", "scenarios.stair_rise")]


def _rough(s: ScenarioSetup) -> list[ScenarioResult]:
    """A seeded rough course: ``scenarios.stones`` footholds, each ``N(0, roughness)`` above the last."""
    sc = s.cfg.scenarios
    course = rough(s.step_length, sc.roughness, sc.stones, sc.seed)
    return [_walk_course(s, course, "rough", "scenarios.roughness")]


def _figure(name: str, runs: list[ScenarioResult], s: ScenarioSetup, path: Path) -> Path:
    """The scenario's figure in the style of the paper's Figures 4-6."""
    from ..plots.scenarios import plot_perturbation, plot_stepping_stones, plot_tracking

    (a0, p0), lim = s.nominal_controls, s.cfg.control.torque_limit
    if name == "perturbation":
        return plot_perturbation([r for r in runs if r.records], s.reference, a0, p0, path, lim)
    if name == "tracking":
        return plot_tracking(runs[0], a0, p0, path, lim)
    if runs[0].footholds is not None:
        from ..plots.scenarios import plot_terrain

        return plot_terrain(runs[0], s.reference, runs[0].footholds, s.riser, path, lim,
                            title=f"deadbeat scenario: {name}")
    return plot_stepping_stones(runs[0], s.reference, path, lim)


#: scenario name -> its closed loops
SCENARIOS: dict[str, Callable[[ScenarioSetup], list[ScenarioResult]]] = {
    "perturbation": _perturbation, "tracking": _tracking, "stepping-stones": _stepping_stones,
    "stairs": _stairs, "rough": _rough,
}
#: the scenarios on uneven ground: they need a fit with ``sample.height_range``
TERRAIN_SCENARIOS = ("stairs", "rough")


#: the scenarios ``controller.kind: hzd`` walks (it has no foothold law)
HZD_SCENARIOS = ("perturbation", "tracking")


def _hzd_setup(s: ScenarioSetup, name: str, plant_bp: Biped) -> tuple[ScenarioSetup, str]:
    """``controller.kind: hzd``: the HZD gait with its event-based update on its own plant (the
    ideal plant held on its constraints, ``robustness.controllers.hzd_walker``), about its own
    orbit; the config's perturbation speeds and tracking amplitude scaled from the gait's speed to
    the orbit's (the same relative errors). Returns the setup and the plant's name."""
    from ..robustness.controllers import hzd_walker

    if name not in HZD_SCENARIOS:
        raise UserError(f"scenario {name}: controller.kind: hzd has no foothold law; allowed with hzd: "
                        f"{', '.join(HZD_SCENARIOS)}")
    walker = hzd_walker(s.cfg, s.model_biped)
    k = walker.reference / s.reference
    sc = s.cfg.scenarios
    cfg = replace(s.cfg, **{"scenarios.perturbation_speeds": [k * x for x in sc.perturbation_speeds],
                            "scenarios.tracking_amplitude": abs(k) * sc.tracking_amplitude})
    return dataclasses.replace(s, cfg=cfg, plant=walker.plant_of(plant_bp),
                               new_controller=lambda: hzd_walker(cfg, s.model_biped),
                               reference=walker.reference,
                               nominal=(float(walker.inner.final_swing_thigh), 0.0)), walker.plant_name


def pipeline_scenarios(cfg: Config) -> list[str]:
    """The scenarios ``deadbeat run`` walks: the paper's three, and on a fit with foothold heights
    (``sample.height_range``) the uneven-ground ones."""
    return [n for n in SCENARIOS if n not in TERRAIN_SCENARIOS or cfg.sample.height_range is not None]


def scenario_stage(cfg: Config, out: str | Path, name: str, *, model_path: str | Path | None = None,
                   gait_path: str | Path | None = None, stones_file: str | Path | None = None,
                   plots: bool = True, progress: Progress = quiet) -> dict[str, Any]:
    """``deadbeat scenario NAME``: closed loop on the plant; CSV, plots, GIF."""
    if name not in SCENARIOS:
        raise UserError(f"scenario: {name!r} is not one of {', '.join(SCENARIOS)}")
    cfg = resolve(cfg)
    out = Path(out)
    folder = out / f"scenario-{name}"
    model, payload = load_model_for(cfg, model_path or out / "model.joblib")
    note = carried_over(cfg, payload)
    if note:
        progress(note)
    ref, ref_source = reference_speed(cfg, Path(gait_path) if gait_path else out / "gait.h5",
                                       explicit=gait_path is not None)
    bp = build_plant(cfg)
    model_bp, settings = build(cfg)
    setup = ScenarioSetup(
        cfg=cfg, plant=simulated_plant(cfg),  # what is simulated; the controller knows only the fit
        new_controller=lambda: make_controller(model, cfg, payload.get("valid_classifier"), gait_speed=ref),
        reference=ref, box=model.box, model_biped=model_bp, riser=settings.riser,
        stones_file=stones_file, plots=plots, progress=progress)
    walked_on = plant_name(cfg.simulation.simulator, cfg.control.tracking)
    if cfg.controller.kind == "hzd":
        setup, walked_on = _hzd_setup(setup, name, bp)
        ref, ref_source = setup.reference, "the HZD gait's orbit"
    runs = SCENARIOS[name](setup)
    records = [r for run in runs for r in run.records]
    cols = ["run", *(f.name for f in dataclasses.fields(StepRecord))]
    rows = [[run.name, *dataclasses.astuple(r)] for run in runs for r in run.records]
    files = [str(write_csv(folder / "steps.csv", cols, rows))]
    if plots:
        from ..plots.gait import animate_steps

        files.append(str(_figure(name, runs, setup, folder / "figure.png")))
        trajs = [t for run in runs[:1] for t in run.trajectories]
        if trajs:
            progress("animating")
            terrain = {} if runs[0].footholds is None else dict(
                footholds=runs[0].footholds[:len(trajs) + 1], riser=setup.riser)
            files += [str(p) for p in animate_steps(bp, trajs, folder / "walk.gif", fps=20,
                                                    title=f"deadbeat scenario: {name}", **terrain)]
    # max relative error from the first controlled step on (each record's simulated result)
    errs = [abs(r.error) / abs(r.reference) for r in records if np.isfinite(r.error)]
    failed = [run for run in runs if run.failed]
    return {
        "scenario": name, "plant": walked_on, "reference": ref, "reference_source": ref_source,
        "steps": len(records), "runs": [run.name for run in runs],
        "max_rel_error": max(errs) if errs else float("nan"),
        "mean_iterations": float(np.mean([r.iterations for r in records])) if records else 0.0,
        "max_iterations": int(max((r.iterations for r in records), default=0)),
        "saturated_steps": int(sum(r.saturated for r in records)),
        "fell_back_steps": int(sum(r.fell_back for r in records)),
        "iteration_cap_steps": int(sum(r.hit_iteration_cap for r in records)),
        "failed": bool(failed), "failure": failed[0].failure if failed else "",
        "failed_at_step": failed[0].records[-1].step if failed else None,
        "files": files,
    }
