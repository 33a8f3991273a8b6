"""Sampling designs of the step-to-step map's input box (paper 4.2).

An input row is ``(mid-stance speed rad/s, foot placement rad, push-off fraction of M sqrt(g L))``,
and with ``sample.height_range`` a fourth column, the next foothold's height over the stance foot (m):
the random, Latin-hypercube and Sobol designs then fill the 4-D box.
The paper samples a regular grid (speed -1.5..-0.7 step 0.1, foot placement 0.2..0.6 step 0.05,
push-off 0..1 step 0.1: 9 x 9 x 11 = 891 points); ``random``, ``lhs`` and ``sobol`` fill the same box
with ``n`` points from ``seed``; ``points`` reads exact rows from a CSV file.
"""

from __future__ import annotations

import csv
import inspect
import math
import warnings
from pathlib import Path

import numpy as np

from ..config import SampleConfig
from ..errors import UserError
from ..sim.points import HEIGHT_COLUMN, INPUT_COLUMNS

DESIGNS = ("grid", "random", "lhs", "sobol", "points")

Box = tuple[tuple[float, float], ...]


def sample_box(sc: SampleConfig) -> Box:
    """The (low, high) bounds of speed, foot placement and push-off, and of the foothold height if
    ``sample.height_range`` is set."""
    box = (tuple(sc.speed), tuple(sc.foot_placement), tuple(sc.push_off))
    if sc.height_range is not None:
        box = (*box, tuple(sc.height_range))
    return box  # type: ignore[return-value]


def _scale(unit: np.ndarray, box: Box) -> np.ndarray:
    lo = np.array([b[0] for b in box], dtype=float)
    hi = np.array([b[1] for b in box], dtype=float)
    return lo + unit * (hi - lo)


def grid_design(box: Box, steps: tuple[float, float, float]) -> np.ndarray:
    """The full grid over ``box`` with spacing ``steps`` (speed slowest, push-off fastest).

    Axes come from ``np.linspace`` and are rounded to 12 decimals so that 0.1-steps read as 0.1.
    """
    axes = []
    for (lo, hi), h in zip(box, steps, strict=True):
        k = int(round((hi - lo) / h))
        axes.append(np.round(np.linspace(lo, hi, k + 1), 12))
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.column_stack([m.ravel() for m in mesh])


def random_design(box: Box, n: int, seed: int) -> np.ndarray:
    """``n`` points uniform in ``box``."""
    return _scale(np.random.default_rng(seed).random((n, len(box))), box)


def _qmc(cls: type, seed: int, d: int = 3, **kw: object) -> object:
    gen = np.random.default_rng(seed)
    key = "rng" if "rng" in inspect.signature(cls).parameters else "seed"
    return cls(d=d, **{key: gen}, **kw)


def lhs_design(box: Box, n: int, seed: int) -> np.ndarray:
    """``n`` points of a Latin hypercube (scipy.stats.qmc) scaled to ``box``."""
    from scipy.stats import qmc

    return _scale(_qmc(qmc.LatinHypercube, seed, len(box)).random(n), box)


def sobol_design(box: Box, n: int, seed: int) -> np.ndarray:
    """The first ``n`` points of a scrambled Sobol sequence scaled to ``box``.

    A power of two keeps the sequence's balance; other ``n`` are allowed (scipy's warning silenced).
    """
    from scipy.stats import qmc

    eng = _qmc(qmc.Sobol, seed, len(box), scramble=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return _scale(eng.random(n), box)


def read_points(path: str | Path) -> np.ndarray:
    """Rows of a CSV file with header columns ``mid_stance_speed,foot_placement,push_off`` and
    optionally ``foothold_height`` (m; the rows then have four columns).

    Other columns are ignored; the rows are kept in file order. Raises UserError naming the line and
    column of the first bad value (not a number, not finite, speed >= 0, push-off < 0).
    """
    p = Path(path)
    if not p.is_file():
        raise UserError(f"--points: file not found: {p}")
    try:
        with p.open(newline="") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise UserError(f"{p}: not a readable CSV file ({exc.__class__.__name__})") from None
    if not rows or not any(c.strip() for c in rows[0]):
        raise UserError(f"{p}: empty file; expected a header line {','.join(INPUT_COLUMNS)}")
    header = [c.strip() for c in rows[0]]
    missing = [c for c in INPUT_COLUMNS if c not in header]
    if missing:
        raise UserError(f"{p}: missing column(s) {', '.join(missing)} in the header line; "
                        f"expected {','.join(INPUT_COLUMNS)}")
    columns = INPUT_COLUMNS + ((HEIGHT_COLUMN,) if HEIGHT_COLUMN in header else ())
    idx = [header.index(c) for c in columns]
    out = []
    for line, row in enumerate(rows[1:], start=2):
        if not row or not any(c.strip() for c in row):
            continue  # blank line
        vals = []
        for col, j in zip(columns, idx, strict=True):
            text = row[j].strip() if j < len(row) else ""
            try:
                v = float(text)
            except ValueError:
                raise UserError(f"{p}: line {line}, column {col}: {text!r} is not a number") from None
            if not math.isfinite(v):
                raise UserError(f"{p}: line {line}, column {col}: {text!r} is not a finite number")
            vals.append(v)
        if vals[0] >= 0:
            raise UserError(f"{p}: line {line}, column mid_stance_speed: {vals[0]:g} is out of range; "
                            "allowed: < 0 (walking forward is th1dot < 0)")
        if vals[2] < 0:
            raise UserError(f"{p}: line {line}, column push_off: {vals[2]:g} is out of range; "
                            "allowed: >= 0 (a fraction of M sqrt(g L))")
        out.append(vals)
    if not out:
        raise UserError(f"{p}: no data rows after the header line")
    return np.array(out, dtype=float)


def make_design(sc: SampleConfig, points_file: str | Path | None = None) -> np.ndarray:
    """The (N, 3) input rows of the config's design (``points`` needs ``points_file``)."""
    box = sample_box(sc)
    if sc.design == "grid":
        if sc.height_range is not None:
            raise UserError("sample.height_range: needs a random, lhs, sobol or adaptive design "
                            "(the grid has no step for the foothold height)")
        return grid_design(box, sc.grid_step)
    if sc.design == "random":
        return random_design(box, sc.n, sc.seed)
    if sc.design == "lhs":
        return lhs_design(box, sc.n, sc.seed)
    if sc.design == "sobol":
        return sobol_design(box, sc.n, sc.seed)
    if sc.design == "points":
        if points_file is None:
            raise UserError("design 'points' needs --points FILE.csv (header: "
                            f"{','.join(INPUT_COLUMNS)})")
        return read_points(points_file)
    raise UserError(f"unknown design {sc.design!r}; choose one of {', '.join(DESIGNS)}")
