"""Bad terrain input is one line and exit code 2 (issue 24): a height that is not a number, a height
outside the fit's sampled box, footholds with heights for a map fitted on flat ground; and the
uneven-ground scenarios walk a small 4-D fit end to end."""

from __future__ import annotations

import json
import warnings

import pytest

from deadbeat_cli.config import load_config, replace
from deadbeat_cli.errors import UserError
from deadbeat_cli.learn.sampling import sample_stage
from deadbeat_cli.robustness.study import robustness_stage
from deadbeat_cli.stages import fit_stage, scenario_stage
from tests.conftest import ROOT, run_cli

TERRAIN = ROOT / "configs" / "terrain.yaml"
SMALL = {"sample.n": 512, "fit.restarts": 0, "fit.classifier": "none", "scenarios.stones": 4,
         "scenarios.stair_count": 2, "scenarios.stair_rise": 0.02, "scenarios.roughness": 0.01}


@pytest.fixture(scope="module")
def small_4d(tmp_path_factory):
    """A 512-point Sobol sample of configs/terrain.yaml's 4-D box and its fit (no restarts)."""
    out = tmp_path_factory.mktemp("terrain")
    cfg = replace(load_config(TERRAIN), **SMALL)
    sample_stage(cfg, out, plots=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit_stage(cfg, out, plots=False)
    return cfg, out


def _stones(tmp_path, text):
    p = tmp_path / "stones.csv"
    p.write_text(text)
    return p


def test_a_height_that_is_not_a_number_is_one_line_exit_2(small_model, fit_yaml, tmp_path):
    p = _stones(tmp_path, "x,h\n0,0\n0.73,up\n1.46,0\n")
    r = run_cli("scenario", "stepping-stones", "--config", str(fit_yaml), "--out", str(tmp_path),
                "--model", str(small_model / "model.joblib"), "--stones", str(p), "--no-plots")
    assert r.returncode == 2, r.stderr
    assert "line 3: h='up' is not a number" in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_heights_on_a_flat_fit_are_refused(small_model, fit_yaml, tmp_path):
    p = _stones(tmp_path, "x,h\n0,0\n0.73,0.02\n1.46,0\n")
    with pytest.raises(UserError, match="need a fit with sample.height_range"):
        scenario_stage(load_config(fit_yaml), tmp_path, "stepping-stones",
                       model_path=small_model / "model.joblib", stones_file=p, plots=False)
    with pytest.raises(UserError, match="need a fit with sample.height_range"):
        scenario_stage(load_config(fit_yaml), tmp_path, "stairs",
                       model_path=small_model / "model.joblib", plots=False)


def test_a_height_outside_the_box_is_refused(small_4d, tmp_path):
    cfg, out = small_4d
    p = _stones(tmp_path, "x,h\n0,0\n0.95,0.09\n1.9,0.0\n")
    with pytest.raises(UserError, match=r"step 1 is \+9 cm up; allowed: -8\.\.\+8 cm"):
        scenario_stage(cfg, out, "stepping-stones", stones_file=p, plots=False)


def test_stairs_and_rough_walk_a_4d_fit(small_4d):
    """A small fit walks two 2 cm steps up and down and a 1 cm rough course; the records carry each
    step's height and the footholds' course."""
    cfg, out = small_4d
    s = scenario_stage(cfg, out, "stairs", plots=False)
    assert not s["failed"] and s["steps"] == 4
    rows = (out / "scenario-stairs" / "steps.csv").read_text().splitlines()
    col = rows[0].split(",").index("foothold_height")
    assert [float(r.split(",")[col]) for r in rows[1:]] == pytest.approx([0.02, 0.02, -0.02, -0.02])
    r = scenario_stage(cfg, out, "rough", plots=False)
    assert r["steps"] == 4 and not r["failed"]
    assert json.loads(json.dumps(r))["scenario"] == "rough"


def test_terrain_robustness_refuses_what_cannot_see_heights(small_model, fit_yaml, small_4d, tmp_path):
    """Look-ahead walks need a map with heights, and controllers that neither learn nor choose by
    margins on flat-ground rows: one line before any walk, not a traceback mid-study."""
    flat = replace(load_config(fit_yaml), **{"robustness.terrain": [0.02]})
    with pytest.raises(UserError, match=r"robustness.terrain \(deadbeat\): .*need a fit with "
                                        "sample.height_range"):
        robustness_stage(flat, tmp_path, model_path=small_model / "model.joblib", plots=False)
    cfg, out = small_4d
    margin = replace(cfg, **{"robustness.controllers": ["nominal", "robust"],
                             "robustness.robust_choose": "max-margin"})
    with pytest.raises(UserError, match=r"robustness.terrain \(robust\): .*choose: one-sided"):
        robustness_stage(margin, tmp_path, model_path=out / "model.joblib", plots=False)


def test_a_fall_on_rough_ground_lists_its_foothold_and_steps_again(small_4d, tmp_path):
    """On uneven ground a fall's row holds the next foothold's height it met (``fall_height``):
    stepping its start speed and controls again onto that foothold fails the same way (the ideal
    plant: the state is the speed's)."""
    import csv

    from deadbeat_cli.sim.build import simulated_plant
    from deadbeat_cli.sim.step import FAILURE_NAMES

    cfg, out = small_4d
    cfg = replace(cfg, **{"robustness.controllers": ["deadbeat"], "robustness.push": None,
                          "robustness.sensor": None, "robustness.mismatch": None,
                          "robustness.terrain": [0.05], "robustness.walks": 6, "robustness.max_steps": 12,
                          "robustness.basin_points": 3, "robustness.basin_steps": 1})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robustness_stage(cfg, tmp_path, model_path=out / "model.joblib", plots=False)
    with open(tmp_path / "robustness" / "terrain.csv") as f:
        falls = [r for r in csv.DictReader(f) if r["failed"] == "1"]
    assert falls, "5 cm footholds fell no walk in 6 x 12 steps"
    plant = simulated_plant(cfg)
    for r in falls:
        speed, a, po, h = (float(r[f"fall_{k}"]) for k in ("speed", "foot_placement", "push_off", "height"))
        assert h != 0.0 and abs(h) < 0.05 * 5  # a draw of N(0, 5 cm), not another column
        again = plant.step(*plant.mid_stance(speed), a, po, dh=h)
        assert FAILURE_NAMES[int(again.failure)] == r["failure"], r
