"""Bring your own biped: a config that is only `model:` (numbers or a URDF), auto defaults, the
packaged paper config outside the checkout, and a family subset that must walk."""

from __future__ import annotations

import json
import math
import shutil

import pytest
import yaml

from deadbeat_cli.config import AUTO, PAPER_CONFIG, config_from_dict, load_config
from deadbeat_cli.errors import ConfigError
from deadbeat_cli.pipeline import run_pipeline
from deadbeat_cli.robot import family_robot, resolve, speed_scale
from tests.conftest import PAPER_YAML, ROOT, run_cli

RABBIT_YAML = ROOT / "configs" / "robots" / "rabbit.yaml"
RABBIT = {"torso": (12.0, 0.24, 1.33, 0.625), "thigh": (6.8, 0.11, 0.47, 0.4),
          "calf": (3.2, 0.24, 0.20, 0.4)}


def test_checkout_config_is_the_packaged_one():
    assert PAPER_YAML.read_bytes() == PAPER_CONFIG.read_bytes()


def test_rabbit_from_its_urdf_with_every_robot_number_auto():
    pytest.importorskip("pinocchio")
    cfg = load_config(RABBIT_YAML)
    for name, (m, c, j, ln) in RABBIT.items():
        link = getattr(cfg.model, name)
        assert (link.mass, link.com, link.inertia, link.length) == pytest.approx((m, c, j, ln), abs=1e-12)
    assert cfg.nominal.push_off == AUTO and cfg.sample.speed == AUTO
    r = resolve(cfg)
    k = math.sqrt((9.81 / 0.8) / 9.81)  # pendulum-rate scaling, leg 0.8 m against the paper's 1 m
    assert speed_scale(cfg) == pytest.approx(k)
    assert r.nominal.mid_stance_speed == pytest.approx(-1.0928 * k)
    assert r.sample.speed == pytest.approx((-1.5 * k, -0.7 * k))
    assert r.scenarios.tracking_amplitude / abs(r.nominal.mid_stance_speed) > 0.05
    # the auto push-off makes the auto speed periodic: one step from it returns to it
    from deadbeat_cli.sim.build import build
    from deadbeat_cli.sim.fast import fast_step_from_speed

    bp, st = build(r)
    nxt = fast_step_from_speed(bp, st, r.nominal.mid_stance_speed, r.nominal.foot_placement,
                               r.nominal.push_off).next_speed
    assert nxt == pytest.approx(r.nominal.mid_stance_speed, abs=1e-8)
    assert resolve(r) is r  # idempotent


def test_urdf_beside_link_numbers_is_one_line_exit_2(tmp_path):
    pytest.importorskip("pinocchio")
    shutil.copy(ROOT / "configs" / "robots" / "rabbit.urdf", tmp_path / "rabbit.urdf")
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"model": {"urdf": "rabbit.urdf", "torso": {"mass": 3.0}}}))
    with pytest.raises(ConfigError, match=r"^model\.torso: not allowed beside model\.urdf"):
        load_config(bad)
    r = run_cli("gait", "--config", str(bad), "--no-plots", "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "model.torso" in r.stderr
    missing = tmp_path / "missing.yaml"
    missing.write_text("model: {urdf: nowhere.urdf}\n")
    r = run_cli("gait", "--config", str(missing), "--no-plots", "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and r.stderr.startswith("error: model.urdf:") and "Traceback" not in r.stderr


def test_default_config_works_outside_the_checkout(tmp_path):
    r = run_cli("gait", "--no-plots", "--json", "--out", str(tmp_path / "a"), cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    d = json.loads(r.stdout)
    assert d["mid_stance_speed"] == pytest.approx(-1.11479, abs=1e-4)


def test_a_robot_that_cannot_walk_anywhere_in_its_box_is_refused(tmp_path):
    """Explicit nominal numbers but a box of huge push-offs only (5-6 M sqrt(g L)): every step
    leaves the ground; exit 2, no file."""
    data = yaml.safe_load(PAPER_YAML.read_text())
    data["sample"]["push_off"] = [5.0, 6.0]
    cfg_file = tmp_path / "slow.yaml"
    cfg_file.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    r = run_cli("sample", "--config", str(cfg_file), "--out", str(out), "--no-plots")
    assert r.returncode == 2, r.stderr
    errors = [ln for ln in r.stderr.splitlines() if ln.startswith("error:")]  # after the progress bar
    assert len(errors) == 1 and errors[0].startswith("error: model: no valid step anywhere")
    assert r.stderr.splitlines()[-1] == errors[0] and "Traceback" not in r.stderr
    assert not (out / "samples.h5").exists() and not list(out.glob("*.partial*"))


def test_auto_push_off_without_a_gait_is_one_line():
    """A robot whose auto speed cannot be made periodic by any push-off in the bracket."""
    model = family_robot(0, 0)
    with pytest.raises(ConfigError, match=r"^nominal\.push_off: auto: no push-off"):
        resolve(config_from_dict({"model": model, "gait": {"push_off_bracket": [0.0, 0.01]}}))


#: robots of bench/family.py's family (seed 0) that walk: the CI subset of the family benchmark
#: (robots 1 and 3, which took 110 s more, are measured by bench/family.py with the rest)
FAMILY_SUBSET = (0,)


@pytest.mark.slow
@pytest.mark.parametrize("index", FAMILY_SUBSET)
def test_family_robot_walks_every_scenario(tmp_path, index):
    cfg = config_from_dict({"model": family_robot(0, index)})
    s = run_pipeline(cfg, tmp_path, jobs=1, log=lambda m: None, plots=False)
    assert "error" not in s["stages"]["gait"]
    for name, sc in s["stages"]["scenarios"]["scenarios"].items():
        assert not sc["failed"], (name, sc["failure"])
        assert sc["max_rel_error"] < 0.01, name
        assert sc["iteration_cap_steps"] == 0 and sc["mean_iterations"] < 10, name
    report = (tmp_path / "report.md").read_text()  # a run without plots: no heading left empty
    assert report.count("Plots were not drawn") == 1 and "![" not in report
    assert "## Fit" not in report and "### perturbation" not in report


def test_an_impossible_scenario_is_reported_and_the_run_completes(tmp_path, monkeypatch):
    """`deadbeat run` on a robot with no room for the stepping stones still runs the other
    scenarios and writes the report, which says why that one was not run (stages stubbed)."""
    import deadbeat_cli.learn.sampling as sampling
    import deadbeat_cli.pipeline as pipeline
    from deadbeat_cli.config import Config
    from deadbeat_cli.errors import UserError

    def scenario(cfg, out, name, **kw):
        if name == "stepping-stones":
            raise UserError("scenarios.stone_foot_placement: auto: 0.080 rad only")
        return {"scenario": name, "max_rel_error": 0.001, "failed": False, "mean_iterations": 3.0,
                "max_iterations": 4, "steps": 10}

    monkeypatch.setattr(pipeline, "gait_stage", lambda cfg, out, **kw: {"mid_stance_speed": -1.1,
                        "speed": 1.2, "step_time": 0.6, "step_length": 0.7, "eigenvalues": [0.7]})
    monkeypatch.setattr(sampling, "sample_stage", lambda cfg, out, **kw: {"n": 891, "valid": 300})
    monkeypatch.setattr(pipeline, "fit_stage", lambda cfg, out, **kw: {})
    monkeypatch.setattr(pipeline, "scenario_stage", scenario)
    s = run_pipeline(Config(), tmp_path, jobs=1, log=lambda m: None, plots=False)
    sc = s["stages"]["scenarios"]["scenarios"]
    assert sc["perturbation"]["max_rel_error"] == 0.001 and sc["tracking"]["max_rel_error"] == 0.001
    assert "0.080 rad only" in sc["stepping-stones"]["error"]
    report = (tmp_path / "report.md").read_text()
    assert "| stepping-stones: deadbeat error | zero | not run: scenarios.stone_foot_placement" in report
