"""Bad input files through the CLI: each refused with one clear line, exit 2, nothing written.

Samples files: truncated, corrupted (HDF5 Fletcher-32 checksums), plain text, a foreign HDF5, a model
file in its place, no valid rows. Model files: not ours (a joblib pickle that would run code when
unpickled: it must be refused before), altered, truncated, another format version or scikit-learn
series, a samples file in its place. A control request outside the model's training box is not an
error: it works and says so in the JSON.
"""

from __future__ import annotations

import builtins
import io
import json
import math
import shutil
import warnings
from pathlib import Path

import h5py
import joblib
import numpy as np
import pytest
from robustness_checks import assert_no_partial_files, assert_one_line_error

from deadbeat_cli.config import load_config, replace
from deadbeat_cli.errors import UserError
from deadbeat_cli.io.datasets import read_samples, write_samples
from deadbeat_cli.io.modelfile import MAGIC, read_model_file, write_model_file
from tests.conftest import run_cli


class _RunsCodeWhenUnpickled:
    """Unpickling this creates ``marker``: proof that a file was (wrongly) unpickled."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self):
        return (builtins.open, (self.marker, "w"))


def _split_model(path: Path) -> tuple[dict, bytes]:
    raw = path.read_bytes()
    assert raw.startswith(MAGIC)
    rest = raw[len(MAGIC):]
    nl = rest.index(b"\n")
    return json.loads(rest[:nl]), rest[nl + 1:]


def _join_model(path: Path, header: dict, body: bytes) -> Path:
    path.write_bytes(MAGIC + json.dumps(header).encode() + b"\n" + body)
    return path


def _fit(tmp: Path, *args: str, config: Path):
    out = tmp / "out"
    r = run_cli("fit", "--config", str(config), "--out", str(out), "--no-plots", *args, timeout=120)
    return r, out


# ------------------------------------------------------------------------------- samples files
def _bad_samples(tmp: Path, good: Path) -> dict[str, tuple[Path, str]]:
    raw = good.read_bytes()
    files: dict[str, tuple[Path, str]] = {}
    p = tmp / "truncated.h5"
    p.write_bytes(raw[: len(raw) * 2 // 3])
    files["truncated"] = (p, "truncated or corrupted")
    with h5py.File(good, "r") as f:
        off = f["next_speed"].id.get_chunk_info(0).byte_offset
    bad = bytearray(raw)
    bad[off + 16: off + 48] = bytes(b ^ 0xFF for b in bad[off + 16: off + 48])
    p = tmp / "bitflip.h5"
    p.write_bytes(bytes(bad))
    files["bitflip"] = (p, "truncated or corrupted")
    p = tmp / "text.h5"
    p.write_text("mid_stance_speed,foot_placement,push_off\n-1,0.3,0.2\n")
    files["text"] = (p, "truncated or corrupted")
    p = tmp / "foreign.h5"
    with h5py.File(p, "w") as f:
        f["inputs"] = np.zeros((20, 3))
        f.attrs["format"] = "someone-elses-data"
    files["foreign"] = (p, "not a deadbeat samples file")
    return files


@pytest.mark.parametrize("kind", ["truncated", "bitflip", "text", "foreign"])
def test_fit_refuses_bad_samples_file(tmp_path, small_model, fit_yaml, kind) -> None:
    path, message = _bad_samples(tmp_path, small_model / "samples.h5")[kind]
    r, out = _fit(tmp_path, "--data", str(path), config=fit_yaml)
    assert_one_line_error(r, 2, str(path), message)
    assert not (out / "model.joblib").exists()
    assert_no_partial_files(out)


def test_fit_refuses_a_model_file_as_samples(tmp_path, small_model, fit_yaml) -> None:
    r, out = _fit(tmp_path, "--data", str(small_model / "model.joblib"), config=fit_yaml)
    assert_one_line_error(r, 2, "model.joblib")
    assert not out.exists() or not any(out.iterdir())


def test_fit_refuses_a_dataset_without_valid_rows(tmp_path, small_model, fit_yaml) -> None:
    s = read_samples(small_model / "samples.h5")
    fail = np.where(s.valid, 2, s.failure)  # every row a failed step
    data = write_samples(tmp_path / "none-valid.h5", s.inputs, np.full(s.n, np.nan), fail,
                         s.step_time, s.step_length, dict(s.attrs))
    r, out = _fit(tmp_path, "--data", str(data), config=fit_yaml)
    assert_one_line_error(r, 2, "0 valid rows")
    assert not (out / "model.joblib").exists()
    assert_no_partial_files(out)


# ------------------------------------------------------------------------------- model files
def _control(model: Path, out: Path, *extra: str, speed: str = "-1.0", ref: str = "-1.1"):
    return run_cli("control", "--speed", speed, "--ref", ref, "--model", str(model), "--out", str(out),
                   *extra, timeout=120)


def test_foreign_joblib_is_refused_before_unpickling(tmp_path) -> None:
    marker = tmp_path / "UNPICKLED"
    evil = tmp_path / "model.joblib"
    joblib.dump({"affine": _RunsCodeWhenUnpickled(marker)}, evil)
    joblib.load(evil)  # the trap works ...
    assert marker.exists()
    marker.unlink()
    r = _control(evil, tmp_path / "out")
    assert_one_line_error(r, 2, "not a deadbeat model file")
    assert not marker.exists(), "the foreign file was unpickled"  # ... and deadbeat never sprang it


def test_altered_payload_is_refused_before_unpickling(tmp_path, small_model) -> None:
    marker = tmp_path / "UNPICKLED"
    header, _ = _split_model(small_model / "model.joblib")
    buf = io.BytesIO()
    joblib.dump({"affine": _RunsCodeWhenUnpickled(marker)}, buf)
    evil = _join_model(tmp_path / "model.joblib", header, buf.getvalue())  # old checksum, new body
    r = _control(evil, tmp_path / "out")
    assert_one_line_error(r, 2, "truncated or altered")
    assert not marker.exists()


@pytest.mark.parametrize("damage, message", [
    ("truncate", "truncated or altered"),
    ("bitflip", "truncated or altered"),
    ("format_version", "format version"),
    ("sklearn", "scikit-learn"),
    ("header", "corrupted deadbeat model header"),
    ("samples", "not a deadbeat model file"),
])
def test_control_refuses_bad_model_file(tmp_path, model_copy, damage, message) -> None:
    model = model_copy / "model.joblib"
    header, body = _split_model(model)
    if damage == "truncate":
        model.write_bytes(model.read_bytes()[:-100])
    elif damage == "bitflip":
        b = bytearray(body)
        b[len(b) // 2] ^= 0x01
        _join_model(model, header, bytes(b))
    elif damage == "format_version":
        _join_model(model, {**header, "format_version": header["format_version"] + 1}, body)
    elif damage == "sklearn":
        _join_model(model, {**header, "sklearn": "0.23"}, body)
    elif damage == "header":
        model.write_bytes(MAGIC + b"{not json\n" + body)
    else:
        model = model_copy / "samples.h5"
    before = {p.name: p.read_bytes() for p in model_copy.iterdir()}
    r = _control(model, model_copy)
    assert_one_line_error(r, 2, message)
    assert {p.name: p.read_bytes() for p in model_copy.iterdir()} == before  # nothing written


def test_scenario_refuses_bad_model_file(tmp_path, model_copy) -> None:
    model = model_copy / "model.joblib"
    model.write_bytes(model.read_bytes()[: len(model.read_bytes()) // 2])
    out = tmp_path / "out"
    r = run_cli("scenario", "perturbation", "--model", str(model), "--out", str(out), "--no-plots",
                timeout=120)
    assert_one_line_error(r, 2, "truncated or altered")
    assert not out.exists() or not any(out.iterdir())


def test_other_package_version_same_format_loads(tmp_path, small_model) -> None:
    header, body = _split_model(small_model / "model.joblib")
    p = _join_model(tmp_path / "model.joblib", {**header, "package_version": "0.0.1"}, body)
    assert "affine" in read_model_file(p)  # compatibility is the format version, not the release


# ------------------------------------------------------------------------------- outside the box
def test_control_outside_the_training_box_works_and_says_so(tmp_path, small_model) -> None:
    low = float(read_samples(small_model / "samples.h5").inputs[:, 0].min())
    outside = low - 0.3  # faster than anything sampled
    r = _control(small_model / "model.joblib", tmp_path / "out", "--json", speed=repr(outside))
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["speed_in_training_box"] is False
    for k in ("foot_placement", "push_off", "predicted_next_speed"):
        assert isinstance(s[k], float) and math.isfinite(s[k]), (k, s[k])
    inside = _control(small_model / "model.joblib", tmp_path / "out", "--json", speed="-1.0")
    assert inside.returncode == 0 and json.loads(inside.stdout)["speed_in_training_box"] is True
    assert not (tmp_path / "out").exists()  # control writes nothing


# ------------------------------------------------------------------------------- known bugs
@pytest.mark.parametrize("header", [b"null", b"[1]", b'"deadbeat-model"', b"1"])
def test_non_object_model_header_is_refused(tmp_path, header) -> None:
    p = tmp_path / "model.joblib"
    p.write_bytes(MAGIC + header + b"\n" + b"payload")
    with pytest.raises(UserError, match="model"):
        read_model_file(p)


def test_model_payload_with_missing_fields_is_refused(tmp_path, small_model) -> None:
    from deadbeat_cli.io.modelfile import load_step_map

    payload = read_model_file(small_model / "model.joblib")
    del payload["box_low"], payload["box_high"]
    p = write_model_file(tmp_path / "model.joblib", payload)
    with pytest.raises(UserError, match="layout|box"):
        load_step_map(p)


@pytest.mark.parametrize("sub", ["fit", "scenario"])
def test_out_is_a_file(tmp_path, small_model, sub) -> None:
    out = tmp_path / "not-a-folder"
    out.write_text("I am a file\n")
    cfg = tmp_path / "c.yaml"
    cfg.write_text("fit: {restarts: 0}\nscenarios: {perturbation_speeds: [-1.0], perturbation_steps: 1}\n")
    args = (["fit", "--data", str(small_model / "samples.h5"), "--no-plots"] if sub == "fit" else
            ["scenario", "perturbation", "--model", str(small_model / "model.joblib"), "--no-plots"])
    r = run_cli(*args, "--config", str(cfg), "--out", str(out), timeout=120)
    assert_one_line_error(r, 2, "--out")
    assert out.read_text() == "I am a file\n"


@pytest.mark.parametrize("kind", ["missing", "garbage"])
def test_scenario_explicit_bad_gait_file(tmp_path, small_model, kind) -> None:
    cfg = tmp_path / "c.yaml"
    cfg.write_text("scenarios:\n  perturbation_speeds: [-1.0]\n  perturbation_steps: 1\n")
    gait = tmp_path / "gait.h5"
    if kind == "garbage":
        gait.write_text("not hdf5\n")
    r = run_cli("scenario", "perturbation", "--gait", str(gait), "--model",
                str(small_model / "model.joblib"), "--config", str(cfg), "--out", str(tmp_path / "out"),
                "--no-plots", "--json", timeout=120)
    assert_one_line_error(r, 2, str(gait))


def _fit_in_process(cfg, out: Path, data: Path):
    from deadbeat_cli.stages import fit_stage

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fit_stage(cfg, out, data=data, plots=False)


def test_fit_on_a_degenerate_points_box(tmp_path, fit_yaml) -> None:
    from deadbeat_cli.learn.sampling import sample_stage

    pts = tmp_path / "pts.csv"
    rows = [(-1.0928, a, p) for a in np.linspace(0.33, 0.42, 5) for p in np.linspace(0.1, 0.3, 5)]
    pts.write_text("mid_stance_speed,foot_placement,push_off\n"
                   + "".join(f"{s!r},{a!r},{p!r}\n" for s, a, p in np.array(rows).tolist()))
    cfg = replace(load_config(fit_yaml), **{"sample.design": "points"})
    assert sample_stage(cfg, tmp_path, points_file=pts, plots=False)["valid"] >= 12
    try:
        _fit_in_process(cfg, tmp_path, tmp_path / "samples.h5")
    except UserError:
        return  # refused with one line: fine
    model = read_model_file(tmp_path / "model.joblib")  # or fitted to something finite
    assert np.all(np.isfinite(model["affine"].coef_))


@pytest.mark.parametrize("fraction", [0.001, 0.95])
def test_fit_test_fraction_extremes(tmp_path, small_model, fit_yaml, fraction) -> None:
    cfg = replace(load_config(fit_yaml), **{"fit.test_fraction": fraction})
    with pytest.raises(UserError):
        _fit_in_process(cfg, tmp_path, small_model / "samples.h5")


def test_fit_seed_beyond_32_bits(tmp_path, small_model, fit_yaml) -> None:
    # `deadbeat fit --seed 4294967296 --data samples.h5` is the same call through the CLI
    from deadbeat_cli.errors import ConfigError

    try:
        cfg = replace(load_config(fit_yaml), **{"fit.seed": 2**32})
    except ConfigError as exc:
        assert "fit.seed" in str(exc)
        return
    try:
        _fit_in_process(cfg, tmp_path, small_model / "samples.h5")
    except UserError as exc:
        assert "seed" in str(exc)


@pytest.mark.parametrize("where", ["next_speed", "inputs"])
def test_fit_refuses_non_finite_valid_rows(tmp_path, small_model, fit_yaml, where) -> None:
    s = read_samples(small_model / "samples.h5")
    x, y = s.inputs.copy(), s.next_speed.copy()
    row = int(np.flatnonzero(s.valid)[0])
    if where == "next_speed":
        y[row] = np.nan
    else:
        x[row, 1] = np.inf
    data = write_samples(tmp_path / "odd.h5", x, y, s.failure, s.step_time, s.step_length,
                         dict(s.attrs))
    cfg = load_config(fit_yaml)
    with pytest.raises(UserError, match="odd.h5"):
        _fit_in_process(cfg, tmp_path / "out", data)
    assert not (tmp_path / "out" / "model.joblib").exists()


def test_copy_of_good_model_still_loads(tmp_path, small_model) -> None:
    """Control for the tests above: an undamaged copy of the model loads."""
    p = shutil.copy(small_model / "model.joblib", tmp_path / "model.joblib")
    assert "affine" in read_model_file(p)
