"""``gait.h5``: the periodic gait, its Jacobian and eigenvalues, with provenance."""

from __future__ import annotations

import datetime as _dt
from pathlib import Path

import h5py
import numpy as np

from .. import __version__
from ..errors import DataFileError
from ..sim.gait import GaitResult
from .atomic import atomic_path

GAIT_FORMAT = "deadbeat-gait"


def write_gait(path: str | Path, gait: GaitResult, config_yaml: str, tracking: str) -> Path:
    """Write ``gait`` to ``path`` (HDF5) atomically."""
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = GAIT_FORMAT
            f.attrs["version"] = __version__
            f.attrs["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat()
            f.attrs["config"] = config_yaml
            f.attrs["tracking"] = tracking
            f.attrs["solved_for"] = gait.solved_for
            f["fixed_point"] = np.concatenate([gait.th, gait.thd])
            f["fixed_point"].attrs["layout"] = "th0..th4, th0dot..th4dot (rad, rad/s)"
            f["jacobian"] = gait.jacobian
            f["eigenvalues"] = gait.eigenvalues.astype(complex)
            m = f.create_group("metrics")
            for key in ("mid_stance_speed", "foot_placement", "push_off", "next_speed",
                        "step_time", "step_length", "swing_time", "speed"):
                m.attrs[key] = float(getattr(gait, key))
            if gait.step.trajectory is not None:
                tr = gait.step.trajectory
                g = f.create_group("trajectory")
                for key in ("t", "th", "thd", "torque", "phase", "stance_x"):
                    g[key] = getattr(tr, key)
    return Path(path)


def read_gait_metrics(path: str | Path) -> dict[str, float]:
    """The metrics group of a ``gait.h5`` (raises DataFileError if it is not one)."""
    p = Path(path)
    if not p.is_file():
        raise DataFileError(f"gait file not found: {p}")
    try:
        with h5py.File(p, "r") as f:
            if f.attrs.get("format") != GAIT_FORMAT:
                raise DataFileError(f"{p}: not a deadbeat gait file")
            return {k: float(v) for k, v in f["metrics"].attrs.items()}
    except (OSError, KeyError) as exc:
        raise DataFileError(f"{p}: unreadable gait file ({exc.__class__.__name__})") from None
