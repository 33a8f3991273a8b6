"""The ``deadbeat`` command line: one small function per subcommand over the library's stages.

Summaries go to stdout as one JSON object with ``--json`` (and nothing else goes to stdout);
progress, tables and errors go to stderr. A user mistake is one line on stderr and exit code 2.
"""

from __future__ import annotations

import contextlib
import json
import math
import shlex
import signal
import sys
import threading
from collections.abc import Callable
from contextvars import ContextVar
from pathlib import Path
from typing import Any

import typer
from rich.console import Console
from rich.table import Table
from rich.text import Text

from . import __version__
from .config import MAX_SPEED, PAPER_CONFIG, Config, load_config, replace
from .errors import UserError
from .io.jsonsafe import json_safe
from .io.lock import folder_lock

app = typer.Typer(add_completion=False, no_args_is_help=True, rich_markup_mode=None,
                  pretty_exceptions_show_locals=False,
                  help="One-step deadbeat control of a 5-link planar biped (paper pipeline: "
                       "gait -> sample -> fit -> control / scenario).")
# user text (paths, keys, names) goes through this console: never read as rich markup or emoji codes
err = Console(stderr=True, markup=False, emoji=False, highlight=False)

ConfigOpt = typer.Option(None, "--config", "-c", show_default="the paper's config (packaged; "
                         "configs/paper.yaml in a checkout)",
                         help="YAML config; a robot of your own needs only its model: section.")
OutOpt = typer.Option(Path("artifacts"), "--out", "-o",
                      help="Output folder; also where a stage finds the previous stage's files.")
JsonOpt = typer.Option(False, "--json", help="Print the summary as one JSON object on stdout.")


def _version(value: bool) -> None:
    if value:
        typer.echo(f"deadbeat {__version__}")
        raise typer.Exit()


@app.callback()
def _root(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="Show the version and exit.")) -> None:
    """deadbeat command line."""


def _check_out(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise UserError(f"--out: {out} is a file; allowed: a folder (it is created if missing)")


#: what the running ``_run`` body holds until it ends (the --out folder's writer lock, the compile helper)
_body_stack: ContextVar[contextlib.ExitStack | None] = ContextVar("_body_stack", default=None)


def _start(out: Path, cfg: Config) -> None:
    """What a body holds until it ends (``_run``'s stack): ``--out`` checked, created and locked
    for one writer (io/lock.py; another live deadbeat process writing there is a UserError,
    --force never bypasses it), and on a first run the compile helper on a second core
    (``sim/fast/warmup.py``: the compiled simulator's kernels not in numba's cache)."""
    from .sim.fast.warmup import compiling_helper

    _check_out(out)
    stack = _body_stack.get()
    if stack is None:
        raise RuntimeError("_start belongs in a body run by _run")
    # a stale lock (its process killed) is taken over silently: a user error after it stays one line
    stack.enter_context(folder_lock(out, shlex.join(["deadbeat", *sys.argv[1:]])))
    stack.enter_context(compiling_helper(cfg.simulation.simulator))


def _load(config: Path | None, overrides: dict[str, Any] | None = None) -> Config:
    """The config (default: the paper's, packaged) with the flags' overrides and its ``auto``
    fields derived from the robot."""
    from .robot import resolve

    cfg = load_config(PAPER_CONFIG if config is None else config)
    overrides = {k: v for k, v in (overrides or {}).items() if v is not None}
    return resolve(replace(cfg, **overrides) if overrides else cfg)


def _with_kind(cfg: Config, kind: str | None) -> Config:
    """``--controller KIND``: ``controller.kind``; a peer law (hlip, capture-point) with the paper
    controller's parts switched off (``config.PEER_OFF``), which it does not have."""
    from .config import PEER_KINDS, PEER_OFF

    if kind is None:
        return cfg
    return replace(cfg, **{"controller.kind": kind, **(PEER_OFF if kind in PEER_KINDS else {})})


@contextlib.contextmanager
def _sigint_seen():
    """Ctrl-C during the body, recorded as well as raised: Python drops a KeyboardInterrupt raised
    inside a finalizer or weakref callback ("Exception ignored in ..."; matplotlib's transforms
    during an animation), and the command would then finish as if never interrupted. Yields a list
    that holds the signal once one arrived (main thread only: elsewhere signals stay as they are)."""
    seen: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield seen
        return

    def on_sigint(signum, frame):
        seen.append(signum)
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, on_sigint)
    try:
        yield seen
    finally:
        signal.signal(signal.SIGINT, previous)


def _run(body: Callable[[], dict[str, Any]], as_json: bool,
         table: Callable[[dict[str, Any]], None] | None = None) -> None:
    """Run a stage; map user errors to one line and their exit code, print the summary."""
    stack = contextlib.ExitStack()
    token = _body_stack.set(stack)
    try:
        with _sigint_seen() as seen, stack:  # the body's --out lock and compile helper (_start) end with it
            summary = body()
        if seen:  # a Ctrl-C that Python swallowed: still an interrupted command
            raise KeyboardInterrupt
    except UserError as exc:
        msg = " ".join(str(exc).split("\n"))  # always one line
        err.print(f"error: {msg}", style="bold red", soft_wrap=True)
        raise typer.Exit(exc.exit_code) from None
    except KeyboardInterrupt:
        err.print("interrupted; finished work is kept (resume with --resume where offered)")
        raise typer.Exit(130) from None
    finally:
        _body_stack.reset(token)
    if table is not None:
        table(summary)
    if as_json:
        sys.stdout.write(json.dumps(json_safe(summary)) + "\n")
        sys.stdout.flush()


def _kv_table(title: str, rows: list[tuple[str, str]]) -> None:
    t = Table(title=title, show_header=False)
    t.add_column("quantity")
    t.add_column("value", justify="right")
    for k, v in rows:
        t.add_row(k, v)
    err.print(t)


def _fmt_ev(ev: Any) -> str:
    return f"{ev:.6g}" if isinstance(ev, float) else f"{ev[0]:.4g}{ev[1]:+.4g}j"


# ------------------------------------------------------------------------------------------ gait
@app.command()
def gait(
    config: Path | None = ConfigOpt,
    out: Path = OutOpt,
    as_json: bool = JsonOpt,
    speed: float = typer.Option(None, "--speed", help="Find the push-off that makes this "
                                "mid-stance speed (rad/s, < 0) periodic at the nominal foot placement."),
    tracking: str = typer.Option(None, "--tracking", help="Override control.tracking: ideal | "
                                 "computed-torque."),
    no_plots: bool = typer.Option(False, "--no-plots", help="Skip plots and the animation."),
) -> None:
    """Periodic gait (equation 16), Poincare Jacobian, eigenvalues; writes gait.h5 and plots."""
    from .stages import gait_stage

    def body() -> dict[str, Any]:
        if speed is not None and not (math.isfinite(speed) and -MAX_SPEED <= speed < 0):
            raise UserError(f"--speed: {speed!r} is out of range; allowed: -{MAX_SPEED:g} <= speed < 0 rad/s "
                            "(walking forward is th1dot < 0)")
        cfg = _load(config, {"control.tracking": tracking})
        _start(out, cfg)
        with err.status(Text("gait: solving eq. 16 and the Jacobian")):
            return gait_stage(cfg, out, speed=speed, plots=not no_plots,
                              progress=lambda m: err.log(m))

    def table(s: dict[str, Any]) -> None:
        _kv_table(f"periodic gait ({s['tracking']})", [
            ("mid-stance speed (rad/s)", f"{s['mid_stance_speed']:.5f}"),
            ("push-off (fraction of M sqrt(gL))", f"{s['push_off']:.5f}"),
            ("foot placement (rad)", f"{s['foot_placement']:.4f}"),
            ("speed (m/s)", f"{s['speed']:.4f}"),
            ("step time (s)", f"{s['step_time']:.4f}"),
            ("step length (m)", f"{s['step_length']:.4f}"),
            ("eigenvalues (largest 3)", ", ".join(_fmt_ev(e) for e in s["eigenvalues"][:3])),
            ("peak torques (N m): stance hip, swing hip, stance knee, swing knee",
             " / ".join(f"{x:.1f}" for x in s["peak_torque"])),
            ("joints' net work per step (J)", f"{s['joint_work']:.2f}"),
        ])

    _run(body, as_json, table)


# ------------------------------------------------------------------------------------------- fit
@app.command()
def fit(
    config: Path | None = ConfigOpt,
    out: Path = OutOpt,
    as_json: bool = JsonOpt,
    data: Path = typer.Option(None, "--data", help="Samples file (default: OUT/samples.h5)."),
    test_data: Path = typer.Option(None, "--test-data", help="A separate samples file (any design, "
                                   "same robot and control) to score the fit and classifier on."),
    kernel: str = typer.Option(None, "--kernel", help="Override fit.kernel: rbf | matern52."),
    seed: int = typer.Option(None, "--seed", help="Override fit.seed (train/test split, GP)."),
    no_plots: bool = typer.Option(False, "--no-plots", help="Skip the parity and residual plots."),
    jobs: int = typer.Option(2, "--jobs", "-j", help="Worker processes for the section and recovery "
                             "maps (>= 1); 1 runs in-process."),
) -> None:
    """Fit the control-affine and GP error models (equation 11); writes model.joblib."""
    from .stages import fit_stage

    def body() -> dict[str, Any]:
        if jobs < 1:
            raise UserError(f"--jobs: {jobs} is out of range; allowed: an integer >= 1")
        cfg = _load(config, {"fit.kernel": kernel, "fit.seed": seed})
        _start(out, cfg)
        with err.status(Text("fit: affine least squares, then the Gaussian process")):
            return fit_stage(cfg, out, data=data, test_data=test_data, plots=not no_plots,
                             progress=lambda m: err.log(m), jobs=jobs)

    def table(s: dict[str, Any]) -> None:
        if s["affine"]:
            t = Table(title=f"fit accuracy on {s['n_test']} test points ({s['n_train']} trained)")
            for col in ("measure", "affine", "affine + GP"):
                t.add_column(col, justify="right")
            for key, name in (("within_2pct", "within 2 %"), ("within_10pct", "within 10 %"),
                              ("within_20pct", "within 20 %")):
                t.add_row(name, f"{100 * s['affine'][key]:.1f} %", f"{100 * s['affine_gp'][key]:.1f} %")
            for key, name in (("rmse", "RMSE (rad/s)"), ("max_abs_error", "max error (rad/s)")):
                t.add_row(name, f"{s['affine'][key]:.2e}", f"{s['affine_gp'][key]:.2e}")
            err.print(t)
        td = s.get("test_data")
        if td and "rmse" in td:
            _kv_table(f"affine + GP on {td['n']} valid steps of {td['file']}",
                      [("within 2 %", f"{100 * td['within_2pct']:.1f} %"),
                       ("within 10 %", f"{100 * td['within_10pct']:.1f} %"),
                       ("RMSE (rad/s)", f"{td['rmse']:.2e}"),
                       ("max error (rad/s)", f"{td['max_abs_error']:.2e}")])

    _run(body, as_json, table)


# ---------------------------------------------------------------------------------------- sample
@app.command()
def sample(
    config: Path | None = ConfigOpt,
    out: Path = OutOpt,
    as_json: bool = JsonOpt,
    design: str = typer.Option(None, "--design", help="Override sample.design: grid | random | lhs | "
                               "sobol | points | adaptive."),
    n: int = typer.Option(None, "--n", help="Override sample.n (random, lhs, sobol)."),
    budget: int = typer.Option(None, "--budget", help="Override sample.budget: total simulations "
                               "of --design adaptive (its Sobol seed included)."),
    seed: int = typer.Option(None, "--seed", help="Override sample.seed (random, lhs, sobol)."),
    points: Path = typer.Option(None, "--points", help="CSV with header mid_stance_speed,"
                                "foot_placement,push_off; evaluated exactly, in order (--design points)."),
    jobs: int = typer.Option(1, "--jobs", "-j", help="Worker processes (>= 1); 1 runs in-process."),
    backend: str = typer.Option("loky", "--backend", help="loky (local processes) | dask."),
    scheduler: str = typer.Option(None, "--scheduler", help="Dask scheduler address tcp://HOST:PORT "
                                  "(with --backend dask; default: a local cluster of --jobs workers)."),
    resume: bool = typer.Option(False, "--resume", help="Continue an interrupted run from its "
                                "checkpoint (same config and design)."),
    force: bool = typer.Option(False, "--force", help="Overwrite an existing dataset; discard a "
                               "checkpoint (unless --resume)."),
    data: Path = typer.Option(None, "--data", help="Dataset file (default OUT/samples.h5)."),
    no_plots: bool = typer.Option(False, "--no-plots", help="Skip the plots."),
) -> None:
    """Monte Carlo samples of the step-to-step map (section 4.2) into samples.h5; parallel, resumable."""
    from .learn.sampling import sample_stage

    def body() -> dict[str, Any]:
        if points is not None and design not in (None, "points"):
            raise UserError(f"--points needs --design points (got --design {design})")
        if jobs < 1:
            raise UserError(f"--jobs: {jobs} is out of range; allowed: an integer >= 1")
        cfg = _load(config, {"sample.design": "points" if points is not None and design is None
                             else design, "sample.n": n, "sample.seed": seed, "sample.budget": budget})
        _start(out, cfg)
        if budget is not None and cfg.sample.design != "adaptive":
            raise UserError(f"--budget needs --design adaptive (the design is {cfg.sample.design!r})")
        if cfg.sample.design == "points" and points is None:
            raise UserError("--design points needs --points FILE.csv (header: "
                            "mid_stance_speed,foot_placement,push_off)")
        return sample_stage(cfg, out, data=data, points_file=points, jobs=jobs, backend=backend,
                            scheduler=scheduler, resume=resume, force=force, plots=not no_plots,
                            console=err)

    def table(s: dict[str, Any]) -> None:
        rows = [("design", s["design"] + (f" ({s['batches']} batches)" if "batches" in s else "")),
                ("steps", str(s["n"])),
                ("valid", f"{s['valid']} ({100.0 * s['valid'] / max(1, s['n']):.1f} %)")]
        rows += [(f"failed: {k}", str(v)) for k, v in s["failed_by_reason"].items() if v]
        rate = s["steps_per_second"]
        rows += [("computed / resumed", f"{s['computed']} / {s['resumed']}"),
                 ("backend", f"{s['backend']} ({s['jobs']} jobs)"),
                 ("seconds", f"{s['seconds']:.1f}"),
                 ("steps per second", "-" if rate is None else f"{rate:.2f}"),
                 ("file", s["file"])]
        _kv_table("samples of the step-to-step map", rows)

    _run(body, as_json, table)


# --------------------------------------------------------------------------------------- control
@app.command()
def control(
    config: Path | None = ConfigOpt,
    out: Path = OutOpt,
    as_json: bool = JsonOpt,
    speed: float = typer.Option(..., "--speed", help="Measured mid-stance speed (rad/s, < 0)."),
    ref: float = typer.Option(..., "--ref", help="Reference for the next mid-stance (rad/s, < 0)."),
    foot_placement: float = typer.Option(None, "--foot-placement", help="Fix the foot placement "
                                         "(stepping stone) and solve for push-off alone."),
    model: Path = typer.Option(None, "--model", help="Model file (default: OUT/model.joblib)."),
    verify: bool = typer.Option(False, "--verify", help="Also take the step on the plant."),
) -> None:
    """One deadbeat decision (equations 12-15): foot placement and push-off for the next step."""
    from .stages import control_stage

    def body() -> dict[str, Any]:
        _check_out(out)  # reads the model file; writes nothing, so it takes no writer lock
        cfg = _load(config)
        return control_stage(cfg, out, speed=speed, ref=ref, foot_placement=foot_placement,
                             model_path=model, verify=verify)

    def table(s: dict[str, Any]) -> None:
        rows = [("mode", s["mode"]), ("foot placement (rad)", f"{s['foot_placement']:.5f}"),
                ("push-off (fraction)", f"{s['push_off']:.5f}"),
                ("iterations", str(s["iterations"])),
                ("predicted next speed (rad/s)", f"{s['predicted_next_speed']:.5f}"),
                ("saturated", str(s["saturated"])), ("decision time (us)", f"{s['microseconds']:.1f}")]
        if "simulated_next_speed" in s:
            rows.append(("simulated next speed (rad/s)", f"{s['simulated_next_speed']:.5f}"))
        _kv_table("deadbeat decision", rows)

    _run(body, as_json, table)


# -------------------------------------------------------------------------------------- scenario
@app.command()
def scenario(
    name: str = typer.Argument(..., help="perturbation | tracking | stepping-stones | stairs | "
                               "rough (the last two need a fit with sample.height_range)"),
    config: Path | None = ConfigOpt,
    out: Path = OutOpt,
    as_json: bool = JsonOpt,
    model: Path = typer.Option(None, "--model", help="Model file (default: OUT/model.joblib)."),
    gait_file: Path = typer.Option(None, "--gait", help="Gait file for the reference speed "
                                   "(default: OUT/gait.h5; the config's speed if absent)."),
    stones: Path = typer.Option(None, "--stones", help="CSV with a column x: foothold positions "
                                "(m), the first being the current stance foot; and optionally h: "
                                "their heights (m, needs a fit with sample.height_range)."),
    refinement: str = typer.Option(None, "--refinement", help="Override controller.refinement: "
                                   "fixed-gain | secant | none."),
    controller_kind: str = typer.Option(None, "--controller", help="Override controller.kind: fit "
                                        "(the data-driven controller) | exact (root finding on the "
                                        "simulator, slow) | hlip | capture-point | raibert (the "
                                        "field's foot-placement laws; the fit's other parts off) | hzd (an "
                                        "HZD gait on its own plant: perturbation, tracking)."),
    no_plots: bool = typer.Option(False, "--no-plots", help="Skip plots and the animation."),
) -> None:
    """Closed-loop scenario on the plant (Figures 4-6): steps.csv, plots, GIF."""
    from .stages import scenario_stage

    def body() -> dict[str, Any]:
        cfg = _with_kind(_load(config, {"controller.refinement": refinement}), controller_kind)
        _start(out, cfg)
        with err.status(Text(f"scenario {name}: closed loop on the plant")):
            return scenario_stage(cfg, out, name, model_path=model, gait_path=gait_file,
                                  stones_file=stones, plots=not no_plots,
                                  progress=lambda m: err.log(m))

    def table(s: dict[str, Any]) -> None:
        rows = [("plant", s["plant"]),
                ("reference (rad/s)", f"{s['reference']:.5f} ({s['reference_source']})"),
                ("steps", str(s["steps"])),
                ("max relative error", f"{100 * s['max_rel_error']:.3f} %"),
                ("mean / max iterations", f"{s['mean_iterations']:.2f} / {s['max_iterations']}"),
                ("saturated steps", str(s["saturated_steps"]))]
        if s["failed"]:
            rows.append(("FAILED", f"step {s['failed_at_step']}: {s['failure']}"))
        _kv_table(f"scenario {s['scenario']}", rows)
        if s["failed"]:
            err.print(f"the biped failed at step {s['failed_at_step']} ({s['failure']}); "
                      "the scenario stopped there and the steps so far are saved", style="yellow")

    _run(body, as_json, table)


# ------------------------------------------------------------------------------------ robustness
@app.command()
def robustness(
    config: Path | None = ConfigOpt,
    out: Path = OutOpt,
    as_json: bool = JsonOpt,
    model: Path = typer.Option(None, "--model", help="Model file (default: OUT/model.joblib)."),
    jobs: int = typer.Option(2, "--jobs", "-j", help="Worker processes (>= 1); 1 runs in-process."),
    backend: str = typer.Option("loky", "--backend", help="loky (local processes) | dask."),
    scheduler: str = typer.Option(None, "--scheduler", help="Dask scheduler address tcp://HOST:PORT "
                                  "(with --backend dask; default: a local cluster of --jobs workers)."),
    force: bool = typer.Option(False, "--force", help="Discard the finished tasks of an interrupted "
                               "run instead of continuing it."),
    walks: int = typer.Option(None, "--walks",
                              show_default="robustness.walks (20; 4 on MuJoCo or under hardware:)",
                              help="Walks per controller, disturbance and magnitude (>= 1)."),
    max_steps: int = typer.Option(None, "--max-steps",
                                  show_default="robustness.max_steps (100; 20 on MuJoCo or under hardware:)",
                                  help="Steps after which a walk is censored (>= 1); a long study "
                                  "counts MFPTs in the thousands with e.g. --walks 20 --max-steps 500."),
    no_plots: bool = typer.Option(False, "--no-plots", help="Skip the figures."),
) -> None:
    """Walks under pushes, sensor noise and model error for each controller, side by side:
    mean steps to failure, errors, recovery basins (robustness/)."""
    from .robustness.study import robustness_stage

    def body() -> dict[str, Any]:
        if walks is not None and not 1 <= walks <= 100_000:
            raise UserError(f"--walks: {walks} is out of range; allowed: an integer, 1 <= walks <= 100000")
        if max_steps is not None and not 1 <= max_steps <= 1_000_000:
            raise UserError(f"--max-steps: {max_steps} is out of range; allowed: an integer, "
                            "1 <= max-steps <= 1000000")
        cfg = _load(config, {"robustness.walks": walks, "robustness.max_steps": max_steps})
        _start(out, cfg)
        return robustness_stage(cfg, out, model_path=model, jobs=jobs, backend=backend,
                                scheduler=scheduler, force=force, plots=not no_plots, console=err)

    def table(s: dict[str, Any]) -> None:
        from .report import robustness_footnotes, robustness_rows

        ctrls = list(s["controllers"])
        t = Table(title=f"mean steps to failure [95 % interval], {s['walks']} walks of at most "
                        f"{s['max_steps']} steps")
        for col in ["disturbance", "magnitude", *ctrls]:
            t.add_column(col, justify="right")
        for row in robustness_rows(s):
            t.add_row(*row)
        err.print(t)
        for note in robustness_footnotes(s)[1:]:
            err.print(note, markup=False)
        err.print(f"{s['tasks']} tasks ({s['resumed']} resumed), {s['backend']}, {s['seconds']:.0f} s; "
                  f"files in {s['folder']}")

    _run(body, as_json, table)


# ------------------------------------------------------------------------------------------- run
@app.command()
def run(
    config: Path | None = ConfigOpt,
    out: Path = OutOpt,
    as_json: bool = JsonOpt,
    jobs: int = typer.Option(2, "--jobs", help="Worker processes for sampling and the section maps (>= 1)."),
    force: bool = typer.Option(False, "--force", help="Re-run every stage, even if up to date."),
    no_plots: bool = typer.Option(False, "--no-plots", help="Skip every figure and animation."),
) -> None:
    """The whole pipeline (gait, sample, fit, all scenarios) and report.md; skips what is up to date."""
    from .pipeline import run_pipeline
    from .report import reproduction_rows

    def body() -> dict[str, Any]:
        if jobs < 1:
            raise UserError(f"--jobs: {jobs} is out of range; allowed: an integer >= 1")
        cfg = _load(config)
        _start(out, cfg)
        return run_pipeline(cfg, out, jobs=jobs, force=force, log=lambda m: err.log(m), console=err,
                            plots=not no_plots)

    def table(s: dict[str, Any]) -> None:
        t = Table(title=f"deadbeat run: {s['seconds']:.0f} s, report {s['report']}")
        for col in ("quantity", "paper", "ours", "difference"):
            t.add_column(col)
        for row in reproduction_rows(s):
            t.add_row(*row)
        err.print(t)

    _run(body, as_json, table)


# ---------------------------------------------------------------------------------------- design
@app.command()
def design(
    config: Path | None = ConfigOpt,
    out: Path = OutOpt,
    as_json: bool = JsonOpt,
    budget_torque: float = typer.Option(None, "--budget-torque", show_default="1.2x the config's own "
                                        "gait's peak (933 for the paper's)",
                                        help="Largest peak joint torque of the gait (N m, > 0)."),
    speed: float = typer.Option(None, "--speed", show_default="the config's periodic gait speed",
                                help="Mid-stance speed (rad/s, < 0) the push-off is solved for."),
    points: int = typer.Option(256, "--points", help="Sobol points of the coarse search (>= 1)."),
    refine: int = typer.Option(3, "--refine", help="Nelder-Mead refinements from the best points (>= 0)."),
    seed: int = typer.Option(0, "--seed", help="Seed of the scrambled Sobol design."),
    clearance: float = typer.Option(0.0, "--clearance", help="Least swing-foot height (m, >= 0) in "
                                    "phase A before its final descent; a candidate under it is infeasible."),
    objective: str = typer.Option("margins", "--objective", help="What the search maximises: margins "
                                  "(the smallest normalised failure margin) or push-rate (the gait "
                                  "step's steps per fall under 16 N s torso pushes)."),
) -> None:
    """A swing reference (control.phase_a, phase_b) searched for the largest margins to the failure
    edges (--objective push-rate: the fewest falls of its gait step under 16 N s pushes) at a gait
    speed within a torque budget; writes design.yaml (control: and nominal.push_off) and
    design.json."""
    from .stages.design import check_objective, design_stage

    def body() -> dict[str, Any]:
        if speed is not None and not (math.isfinite(speed) and -MAX_SPEED <= speed < 0):
            raise UserError(f"--speed: {speed!r} is out of range; allowed: -{MAX_SPEED:g} <= speed < 0 rad/s "
                            "(walking forward is th1dot < 0)")
        if budget_torque is not None and not (math.isfinite(budget_torque) and budget_torque > 0):
            raise UserError(f"--budget-torque: {budget_torque!r} is out of range; allowed: > 0 N m")
        if points < 1:
            raise UserError(f"--points: {points} is out of range; allowed: an integer >= 1")
        if refine < 0:
            raise UserError(f"--refine: {refine} is out of range; allowed: an integer >= 0")
        if not (math.isfinite(clearance) and 0.0 <= clearance < 0.5):
            raise UserError(f"--clearance: {clearance!r} is out of range; allowed: 0 <= clearance < 0.5 m")
        check_objective(objective)
        cfg = _load(config)
        _start(out, cfg)
        return design_stage(cfg, out, speed=speed, budget=budget_torque, points=points,
                            refine=refine, seed=seed, clearance=clearance, objective=objective,
                            progress=lambda m: err.log(m))

    def table(s: dict[str, Any]) -> None:
        t = Table(title=f"swing references at {s['speed']:.5g} rad/s within {s['budget_torque']:g} N m: "
                        f"{s['evaluations']} evaluated ({s['feasible']} feasible), {s['seconds']:.0f} s")
        cols = ("", "score", "fast edge", "push +/-", "16 N s", "clear.", "mu", "torque", "m/s",
                "push-off", "basin")
        for col in cols:
            t.add_column(col, justify="right")
        rows = [("ref", s["reference"])] + [(f"#{i + 1}", c) for i, c in enumerate(s["best"])]
        for name, c in rows:
            basin = c["basin"]
            t.add_row(name, f"{c['score']:.2f}", f"{c['fast_edge']:.3f}",
                      f"{c['push_forward']:.0f}/{c['push_backward']:.0f}",
                      f"{c['push_steps_per_fall_16']:.0f}", f"{1e3 * c['clearance']:.1f}",
                      f"{c['friction_needed']:.2f}", f"{c['max_torque']:.0f}",
                      f"{c['walking_speed']:.3f}", f"{c['push_off']:.3f}",
                      "-" if basin is None else f"{basin[1] - basin[0]:.2f}")
        err.print(t)
        chosen = ", ".join(f"{k} {v:.4g}" for k, v in s["chosen"]["params"].items())
        err.print("ref: the config's own reference; fast edge: rad/s from the gait to the first failing "
                  "faster start; push +/-: the smallest failing push (N s, forward/backward) over the "
                  "step; 16 N s: the gait step's own steps per fall under N(0, 16) N s pushes; "
                  "clear.: swing-foot clearance (mm); mu: the smallest friction coefficient the "
                  "gait step needs; torque: the gait's peak (N m); basin: "
                  "the one-step basin's width on the map (rad/s)", soft_wrap=True)
        err.print(f"chosen (#1): {chosen}", soft_wrap=True)
        err.print(f"files: {', '.join(s['files'])}")

    _run(body, as_json, table)


# ---------------------------------------------------------------------------------------- config
config_app = typer.Typer(no_args_is_help=True, rich_markup_mode=None,
                         help="The config tree: its JSON Schema, and a config file resolved.")
app.add_typer(config_app, name="config")


@config_app.command("schema")
def config_schema_cmd() -> None:
    """Print the JSON Schema (draft 2020-12) of a config file on stdout (types, ranges, enums,
    descriptions): save it and put "# yaml-language-server: $schema=FILE" atop a config."""
    from .config.schema import config_schema

    sys.stdout.write(json.dumps(config_schema(), indent=2) + "\n")


@config_app.command("show")
def config_show(config: Path | None = ConfigOpt, out: Path = OutOpt, as_json: bool = JsonOpt) -> None:
    """Print the config as the stages see it (YAML on stdout), every auto field derived from the
    robot; the stepping stones' foot placements from the fit in --out (model.joblib), if there is one."""
    from .config import AUTO, config_to_dict, config_to_yaml
    from .robot import LATE_AUTO
    from .stages.scenario import resolve_stones

    resolved: list[Config] = []

    def body() -> dict[str, Any]:
        resolved.append(resolve_stones(_load(config), out))
        return config_to_dict(resolved[0])

    def show(d: dict[str, Any]) -> None:
        if not as_json:
            sys.stdout.write(config_to_yaml(resolved[0]))
        for dotted in LATE_AUTO:
            section, name = dotted.split(".")
            if d[section][name] == AUTO:
                err.print(f"{dotted}: auto: chosen inside the fitted valid region; no fit of this "
                          f"robot in {out} yet (deadbeat fit, then config show --out DIR)", soft_wrap=True)

    _run(body, as_json, show)


def main() -> None:
    """Console-script entry point."""
    app()


if __name__ == "__main__":
    main()
