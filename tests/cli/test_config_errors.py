"""Bad configs and flags: one clear line naming the field, exit code 2, no traceback."""

from __future__ import annotations

import pytest
import yaml

from deadbeat_cli.config import Config, config_from_dict, config_to_dict, load_config
from deadbeat_cli.errors import ConfigError
from tests.conftest import PAPER_YAML, run_cli


def _paper() -> dict:
    return yaml.safe_load(PAPER_YAML.read_text())


def test_paper_yaml_is_the_paper():
    cfg = load_config(PAPER_YAML)
    m = cfg.model
    assert (m.torso.mass, m.torso.com, m.torso.inertia, m.torso.length) == (50, 0.5, 10, 1)
    assert (m.thigh.mass, m.thigh.com, m.thigh.inertia, m.thigh.length) == (7, 0.25, 5, 0.5)
    assert (m.calf.mass, m.calf.com, m.calf.inertia, m.calf.length) == (5, 0.25, 2, 0.5)
    assert cfg.control.kp == 100 and cfg.control.kd_value == pytest.approx(20.0)
    assert cfg.nominal.foot_placement == 0.375 and cfg.nominal.push_off == 0.18
    assert cfg.control.phase_b.swing_knee == -0.5
    # the YAML and the built-in defaults are the same numbers
    assert config_to_dict(cfg) == config_to_dict(Config())


@pytest.mark.parametrize("mutate, field, allowed", [
    (lambda d: d["model"]["thigh"].__setitem__("mass", -7.0), "model.thigh.mass", "> 0"),
    (lambda d: d["model"]["calf"].__setitem__("length", 0), "model.calf.length", "> 0"),
    (lambda d: d["control"].__setitem__("kp", 0), "control.kp", "> 0"),
    (lambda d: d["control"].__setitem__("kp", "fast"), "control.kp", "number"),
    (lambda d: d["model"].__setitem__("wings", 2), "model.wings", "unknown key"),
    (lambda d: d["control"].__setitem__("tracking", "perfect"), "control.tracking", "one of"),
    (lambda d: d["model"]["torso"].__setitem__("com", 1.5), "model.torso.com", "length"),
    (lambda d: d["sample"].__setitem__("speed", [-0.7, -1.5]), "sample.speed", "ordered"),
    (lambda d: d["sample"].__setitem__("grid_step", [0.3, 0.05, 0.1]), "sample.grid_step[0]",
     "divide"),
    (lambda d: d["control"].__setitem__("torque_limit", -5), "control.torque_limit", "> 0"),
    # valid one by one, not together
    (lambda d: d["control"].__setitem__("torque_limit", 500), "control.torque_limit",
     "tracking: computed-torque"),
    (lambda d: d["control"].update(torque_limit=500, tracking="computed-torque"),
     "control.torque_limit", "simulator: reference"),
    (lambda d: d["simulation"].__setitem__("method", "RK45"), "simulation.method",
     "simulator: reference"),
])
def test_bad_value_names_field(mutate, field, allowed):
    d = _paper()
    mutate(d)
    with pytest.raises(ConfigError) as exc:
        config_from_dict(d)
    msg = str(exc.value)
    assert field in msg and allowed in msg and "\n" not in msg


def test_partial_config_is_completed_from_defaults():
    cfg = config_from_dict({"model": {"thigh": {"mass": 8.0}}})
    assert cfg.model.thigh.mass == 8.0 and cfg.model.thigh.length == 0.5
    assert cfg.model.torso.mass == 50.0


def test_cli_bad_config_one_line_exit_2(tmp_path):
    d = _paper()
    d["model"]["thigh"]["mass"] = -1
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(d))
    r = run_cli("gait", "--config", str(bad), "--out", str(tmp_path), timeout=120)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and "model.thigh.mass" in lines[0]
    assert r.stdout == ""
    assert not (tmp_path / "gait.h5").exists()


def test_cli_missing_config_exit_2(tmp_path):
    r = run_cli("gait", "--config", str(tmp_path / "nope.yaml"), "--out", str(tmp_path), timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "config file not found" in r.stderr


def test_cli_not_yaml_exit_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("model: [unclosed\n")
    r = run_cli("gait", "--config", str(bad), "--out", str(tmp_path), timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "not valid YAML" in r.stderr


def test_cli_bad_speed_flag(tmp_path):
    r = run_cli("gait", "--speed", "0.5", "--out", str(tmp_path), timeout=120)
    assert r.returncode == 2 and "--speed" in r.stderr and "Traceback" not in r.stderr


def test_cli_version_and_help():
    r = run_cli("--version", timeout=120)
    assert r.returncode == 0 and r.stdout.startswith("deadbeat ")
    r = run_cli("--help", timeout=120)
    assert r.returncode == 0 and "gait" in r.stdout
