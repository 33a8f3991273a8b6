"""CSV tables (scenario steps), written atomically."""

from __future__ import annotations

import csv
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


def read_column_csv(path: str | Path, column: str) -> list[float]:
    """One numeric column of a CSV file; ValueError names the row on a bad value."""
    p = Path(path)
    with open(p, newline="") as f:
        reader = csv.DictReader(f)
        if reader.fieldnames is None or column not in reader.fieldnames:
            raise ValueError(f"{p}: needs a column named {column!r}")
        out = []
        for i, row in enumerate(reader, start=2):
            try:
                out.append(float(row[column]))
            except (TypeError, ValueError):
                raise ValueError(f"{p}, line {i}: {column}={row[column]!r} is not a number") from None
    return out
