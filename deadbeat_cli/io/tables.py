"""CSV tables (scenario steps), written atomically."""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Sequence
from pathlib import Path

from .atomic import atomic_path


def write_csv(path: str | Path, columns: Sequence[str], rows: Iterable[Sequence[object]]) -> Path:
    """Write a header and rows to ``path`` atomically."""
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(columns)
            for row in rows:
                w.writerow(row)
    return Path(path)


def read_columns_csv(path: str | Path, columns: Sequence[str],
                     optional: Sequence[str] = ()) -> dict[str, list[float]]:
    """Numeric columns of a CSV file: every one of ``columns`` (ValueError if absent) and those of
    ``optional`` that are present; ValueError names the line and column of a value that is not a
    finite number."""
    p = Path(path)
    with open(p, newline="") as f:
        reader = csv.DictReader(f)
        names = reader.fieldnames or []
        for c in columns:
            if c not in names:
                raise ValueError(f"{p}: needs a column named {c!r}")
        wanted = [*columns, *(c for c in optional if c in names)]
        out: dict[str, list[float]] = {c: [] for c in wanted}
        for i, row in enumerate(reader, start=2):
            for c in wanted:
                try:
                    v = float(row[c])
                except (TypeError, ValueError):
                    v = math.nan
                if not math.isfinite(v):
                    raise ValueError(f"{p}, line {i}: {c}={row[c]!r} is not a number") from None
                out[c].append(v)
    return out


def read_column_csv(path: str | Path, column: str) -> list[float]:
    """One numeric column of a CSV file; ValueError names the row on a bad value."""
    return read_columns_csv(path, [column])[column]
