"""Model files: a plain-text header (format, version, payload checksum), then a joblib payload.

Unpickling runs code, so the loader reads and checks the header and the SHA-256 of the payload
before it unpickles anything: a foreign, truncated or altered file is refused without executing it.
Only load model files you (or someone you trust) made: the checksum proves integrity, not origin.
"""

from __future__ import annotations

import hashlib
import io
import json
from pathlib import Path
from typing import Any

import joblib
import sklearn

from .. import __version__
from ..errors import DataFileError
from .atomic import atomic_path

MAGIC = b"DEADBEAT-MODEL\n"
FORMAT = "deadbeat-model"
FORMAT_VERSION = 1
REQUIRED_KEYS = ("affine", "gp", "box_low", "box_high")


def _sklearn_series() -> str:
    return ".".join(sklearn.__version__.split(".")[:2])


def write_model_file(path: str | Path, payload: dict[str, Any]) -> Path:
    """Write ``payload`` (plain dict) behind a checked header, atomically."""
    buf = io.BytesIO()
    joblib.dump(payload, buf, compress=3)
    body = buf.getvalue()
    header = {"format": FORMAT, "format_version": FORMAT_VERSION, "package_version": __version__,
              "sklearn": _sklearn_series(), "payload_bytes": len(body),
              "payload_sha256": hashlib.sha256(body).hexdigest()}
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(MAGIC)
            f.write(json.dumps(header).encode() + b"\n")
            f.write(body)
    return Path(path)


def read_model_header(path: str | Path) -> tuple[dict[str, Any], bytes]:
    """Header and raw payload, checked; raises DataFileError with a clear reason."""
    p = Path(path)
    if not p.is_file():
        raise DataFileError(f"model file not found: {p} (run `deadbeat fit` first)")
    raw = p.read_bytes()
    if not raw.startswith(MAGIC):
        raise DataFileError(f"{p}: not a deadbeat model file (no deadbeat header); refusing to "
                            "unpickle it")
    rest = raw[len(MAGIC):]
    nl = rest.find(b"\n")
    try:
        header = json.loads(rest[:nl].decode())
    except (ValueError, UnicodeDecodeError):
        raise DataFileError(f"{p}: corrupted deadbeat model header") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise DataFileError(f"{p}: not a deadbeat model file")
    if header.get("format_version") != FORMAT_VERSION:
        raise DataFileError(f"{p}: model format version {header.get('format_version')} is not "
                            f"supported by deadbeat {__version__} (needs {FORMAT_VERSION}); refit "
                            "with `deadbeat fit`")
    if header.get("sklearn") != _sklearn_series():
        raise DataFileError(f"{p}: made with scikit-learn {header.get('sklearn')}, this is "
                            f"{_sklearn_series()}; refit with `deadbeat fit`")
    body = rest[nl + 1:]
    if len(body) != header.get("payload_bytes") or \
            hashlib.sha256(body).hexdigest() != header.get("payload_sha256"):
        raise DataFileError(f"{p}: model file is truncated or altered (checksum mismatch)")
    return header, body


def read_model_file(path: str | Path) -> dict[str, Any]:
    """The checked payload dict of a model file."""
    _, body = read_model_header(path)
    try:
        payload = joblib.load(io.BytesIO(body))
    except Exception as exc:  # noqa: BLE001 - anything from unpickling is a bad file
        raise DataFileError(f"{path}: model payload unreadable ({exc.__class__.__name__})") from None
    missing = [k for k in REQUIRED_KEYS if not isinstance(payload, dict) or k not in payload]
    if missing:
        raise DataFileError(f"{path}: model payload has an unexpected layout (missing "
                            f"{', '.join(missing)})")
    return payload


def load_step_map(path: str | Path):
    """The fitted :class:`~deadbeat_cli.learn.gp.StepMapModel` and the payload it came with."""
    from ..learn.gp import Box, StepMapModel

    payload = read_model_file(path)
    box = Box(low=payload["box_low"], high=payload["box_high"])
    return StepMapModel(payload["affine"], payload["gp"], box,
                        payload.get("gp_target", "speed")), payload
