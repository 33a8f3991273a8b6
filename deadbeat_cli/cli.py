"""The ``deadbeat`` command line: one small function per subcommand over the library's stages.

Summaries go to stdout as one JSON object with ``--json`` (and nothing else goes to stdout);
progress, tables and errors go to stderr. A user mistake is one line on stderr and exit code 2.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import typer
from rich.console import Console
from rich.table import Table

from . import __version__
from .config import Config, load_config, replace
from .errors import UserError

app = typer.Typer(add_completion=False, no_args_is_help=True, rich_markup_mode=None,
                  help="One-step deadbeat control of a 5-link planar biped (paper pipeline: "
                       "gait -> sample -> fit -> control / scenario).")
err = Console(stderr=True)

ConfigOpt = typer.Option(Path("configs/paper.yaml"), "--config", "-c",
                         help="YAML config (defaults: the paper's numbers).")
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


def _clean(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    return x


def _load(config: Path, overrides: dict[str, Any] | None = None) -> Config:
    cfg = load_config(config)
    overrides = {k: v for k, v in (overrides or {}).items() if v is not None}
    return replace(cfg, **overrides) if overrides else cfg


def _run(body: Callable[[], dict[str, Any]], as_json: bool,
         table: Callable[[dict[str, Any]], None] | None = None) -> None:
    """Run a stage; map user errors to one line and their exit code, print the summary."""
    try:
        summary = body()
    except UserError as exc:
        err.print(f"[bold red]error:[/] {exc}", highlight=False, soft_wrap=True)
        raise typer.Exit(exc.exit_code) from None
    except KeyboardInterrupt:
        err.print("interrupted; finished work is kept (resume with --resume where offered)")
        raise typer.Exit(130) from None
    if table is not None:
        table(summary)
    if as_json:
        sys.stdout.write(json.dumps(_clean(summary)) + "\n")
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
    config: Path = ConfigOpt,
    out: Path = OutOpt,
    as_json: bool = JsonOpt,
    speed: float = typer.Option(None, "--speed", help="Find the push-off that makes this "
                                "mid-stance speed (rad/s, < 0) periodic at the nominal foot placement."),
    tracking: str = typer.Option(None, "--tracking", help="Override control.tracking: ideal | "
                                 "computed-torque."),
    no_plots: bool = typer.Option(False, "--no-plots", help="Skip plots and the animation."),
) -> None:
    """Periodic gait (eq. 16), Poincare Jacobian and eigenvalues; writes gait.h5 and plots."""
    from .stages import gait_stage

    def body() -> dict[str, Any]:
        if speed is not None and not (math.isfinite(speed) and speed < 0):
            raise UserError(f"--speed: {speed!r} is out of range; allowed: a finite number < 0 "
                            "(walking forward is th1dot < 0)")
        cfg = _load(config, {"control.tracking": tracking})
        with err.status("gait: solving eq. 16 and the Jacobian"):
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
        ])

    _run(body, as_json, table)


def main() -> None:
    """Console-script entry point."""
    app()


if __name__ == "__main__":
    main()
