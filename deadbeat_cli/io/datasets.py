"""``samples.h5``: Monte Carlo samples of the step-to-step map (paper 4.2), failed points included.

Datasets (N rows): ``inputs`` (N, 3: mid-stance speed rad/s, foot placement rad, push-off fraction
of M sqrt(g L); N, 4 with a fourth column, the next foothold's height m, from
``sample.height_range``), ``next_speed`` (NaN where failed), ``valid``, ``failure`` (codes of
``sim.step.Failure``; attr ``failure_names``), ``step_time`` (s), ``step_length`` (m); an adaptive
design adds ``batch`` (0: the space-filling seed), ``criterion`` (the value that chose the row; NaN
for the seed) and ``chosen_by`` (code; attr ``names``). File attrs carry
the provenance (format, config YAML, design, seed, version, created, impulse_scale, tracking,
simulator). Datasets are chunked, gzip-compressed and Fletcher-32 checksummed, so corruption is
detected on read.
"""

from __future__ import annotations

import datetime as _dt
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from .. import __version__
from ..errors import DataFileError
from ..sim.points import HEIGHT_COLUMN, INPUT_COLUMNS
from ..sim.step import FAILURE_NAMES
from .atomic import atomic_path

SAMPLES_FORMAT = "deadbeat-samples"

_VECTORS = ("next_speed", "valid", "failure", "step_time", "step_length")
#: optional per-row datasets (an adaptive design's provenance of each row)
EXTRA = ("batch", "criterion", "chosen_by")
_UNITS = {"inputs": "rad/s, rad, fraction of M sqrt(g L)", "next_speed": "rad/s", "valid": "",
          "failure": "code", "step_time": "s", "step_length": "m", "batch": "",
          "criterion": "(rad/s)^2 (variance) or 1 (boundary)", "chosen_by": "code"}


@dataclass(frozen=True)
class SampleSet:
    """The contents of a samples file."""

    inputs: np.ndarray  # (N, 3), or (N, 4) with the foothold height
    next_speed: np.ndarray  # (N,) NaN where failed
    valid: np.ndarray  # (N,) bool
    failure: np.ndarray  # (N,) int
    step_time: np.ndarray  # (N,)
    step_length: np.ndarray  # (N,)
    attrs: dict[str, Any] = field(default_factory=dict)
    extra: dict[str, np.ndarray] = field(default_factory=dict)  # optional per-row columns (EXTRA)

    @property
    def n(self) -> int:
        return len(self.inputs)

    @property
    def failure_names(self) -> dict[int, str]:
        raw = self.attrs.get("failure_names")
        if raw:
            return {int(k): v for k, v in json.loads(raw).items()}
        return dict(FAILURE_NAMES)


def write_samples(path: str | Path, inputs: np.ndarray, next_speed: np.ndarray, failure: np.ndarray,
                  step_time: np.ndarray, step_length: np.ndarray, attrs: dict[str, Any],
                  extra: dict[str, np.ndarray] | None = None,
                  extra_attrs: dict[str, dict[str, str]] | None = None) -> Path:
    """Write a samples file atomically; ``attrs`` adds to format/version/created; ``extra`` holds
    optional per-row columns named in EXTRA (``extra_attrs``: attributes of those datasets)."""
    inputs = np.asarray(inputs, dtype=float)
    inputs = inputs.reshape(-1, 4 if inputs.ndim == 2 and inputs.shape[1] == 4 else 3)
    failure = np.asarray(failure, dtype=np.int64)
    data = {"inputs": inputs, "next_speed": np.asarray(next_speed, dtype=float),
            "valid": failure == 0, "failure": failure,
            "step_time": np.asarray(step_time, dtype=float),
            "step_length": np.asarray(step_length, dtype=float)}
    for name, arr in (extra or {}).items():
        if name not in EXTRA or np.shape(arr) != (len(inputs),):
            raise ValueError(f"extra column {name!r}: allowed names {EXTRA}, shape ({len(inputs)},)")
        data[name] = np.asarray(arr)
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = SAMPLES_FORMAT
            f.attrs["version"] = __version__
            f.attrs["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat()
            for k, v in attrs.items():
                f.attrs[k] = v
            for name, arr in data.items():
                d = f.create_dataset(name, data=arr, chunks=True, compression="gzip",
                                     compression_opts=4, shuffle=True, fletcher32=True)
                d.attrs["units"] = _UNITS[name] + (", m" if name == "inputs" and arr.shape[1] == 4 else "")
                for k, v in (extra_attrs or {}).get(name, {}).items():
                    d.attrs[k] = v
            f["inputs"].attrs["columns"] = ",".join(INPUT_COLUMNS + (HEIGHT_COLUMN,) * (inputs.shape[1] == 4))
            f["failure"].attrs["failure_names"] = json.dumps({str(k): v for k, v in FAILURE_NAMES.items()})
    return Path(path)


def _attr(v: Any) -> Any:
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.generic):
        return v.item()
    return v


def read_samples(path: str | Path) -> SampleSet:
    """Read a samples file; DataFileError if it is missing, truncated, corrupted or not one."""
    p = Path(path)
    if not p.is_file():
        raise DataFileError(f"samples file not found: {p} (run `deadbeat sample` first)")
    try:
        with h5py.File(p, "r") as f:
            if _attr(f.attrs.get("format")) != SAMPLES_FORMAT:
                raise DataFileError(f"{p}: not a deadbeat samples file (format attribute is "
                                    f"{_attr(f.attrs.get('format'))!r})")
            missing = [k for k in ("inputs", *_VECTORS) if k not in f]
            if missing:
                raise DataFileError(f"{p}: incomplete samples file; missing dataset(s) {', '.join(missing)}")
            attrs = {k: _attr(v) for k, v in f.attrs.items()}
            arrays = {k: f[k][()] for k in ("inputs", *_VECTORS)}
            extra = {k: f[k][()] for k in EXTRA if k in f}
            names = _attr(f["failure"].attrs.get("failure_names", ""))
    except DataFileError:
        raise
    except (OSError, KeyError, ValueError, TypeError, RuntimeError) as exc:
        raise DataFileError(f"{p}: unreadable samples file, truncated or corrupted "
                            f"({exc.__class__.__name__}: {str(exc).splitlines()[0] if str(exc) else ''})"
                            ) from None
    x = arrays["inputs"]
    if x.ndim != 2 or x.shape[1] not in (3, 4) or not np.issubdtype(x.dtype, np.floating):
        raise DataFileError(f"{p}: dataset inputs has shape {x.shape}; expected (N, 3) or (N, 4) floats")
    n = x.shape[0]
    for k in _VECTORS:
        if arrays[k].shape != (n,):
            raise DataFileError(f"{p}: dataset {k} has shape {arrays[k].shape}; expected ({n},)")
    for k, v in extra.items():
        if v.shape != (n,):
            raise DataFileError(f"{p}: dataset {k} has shape {v.shape}; expected ({n},)")
    if names:
        attrs["failure_names"] = names
    return SampleSet(inputs=x, next_speed=arrays["next_speed"].astype(float),
                     valid=arrays["valid"].astype(bool), failure=arrays["failure"].astype(np.int64),
                     step_time=arrays["step_time"].astype(float),
                     step_length=arrays["step_length"].astype(float), attrs=attrs, extra=extra)
