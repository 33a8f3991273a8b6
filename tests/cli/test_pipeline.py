"""The whole pipeline on the paper's defaults, closed loop on the plant (paper 4.3-4.5).

One `deadbeat run` (gait, the 891-point grid, the fit, the three scenarios), then the acceptance
figures of each stage read from its outputs, then a second run that must skip every stage.
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from tests.conftest import run_cli


@pytest.fixture(scope="module")
def pipeline(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    r = run_cli("run", "--json", "--out", str(out), timeout=1800)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout), out


def test_all_artifacts_and_report(pipeline):
    s, out = pipeline
    for name in ("gait.h5", "samples.h5", "model.joblib", "report.md", "gait.gif",
                 "fit-parity.png", "samples-valid.png"):
        assert (out / name).is_file(), name
    for sc in ("perturbation", "tracking", "stepping-stones"):
        for name in ("steps.csv", "figure.png", "walk.gif"):
            assert (out / f"scenario-{sc}" / name).is_file(), (sc, name)
    report = (out / "report.md").read_text()
    assert "| mid-stance speed (rad/s) | -1.0928 |" in report and "![fit-parity.png]" in report
    assert "Peak joint torques over the gait's step (N m)" in report
    assert "simulated on the **compiled, ideal** plant, ideal sensing and actuation." in report
    with open(out / "scenario-perturbation" / "steps.csv") as f:  # what the actuators gave
        rows = list(csv.DictReader(f))
    peaks = [float(r["peak_torque"]) for r in rows]
    work = [float(r["joint_work"]) for r in rows]
    assert np.all(np.isfinite(peaks)) and min(peaks) > 100 and np.all(np.isfinite(work))


def test_grid_and_fit(pipeline):
    s, _ = pipeline
    sample, fit = s["stages"]["sample"], s["stages"]["fit"]
    assert sample["n"] == 891 and sample["valid"] + sum(sample["failed_by_reason"].values()) == 891
    assert sample["valid"] == 313  # the README's grid table (phase-start guards included)
    ag = fit["affine_gp"]
    assert ag["n"] == 78 and ag["within_10pct"] >= 77 / 78 and ag["within_2pct"] >= 77 / 78
    assert ag["rmse"] < 0.01
    assert fit["affine"]["rmse"] > ag["rmse"]  # the GP earns its place
    vc = fit["valid_classifier"]  # held-out quarter of all 891 samples, at the strict margin 0.9
    assert vc["n"] == 223 and vc["accuracy"] > 0.9 and vc["false_valid_rate"] < 0.02


def test_perturbation_is_one_step_deadbeat(pipeline):
    s, out = pipeline
    p = s["stages"]["scenarios"]["scenarios"]["perturbation"]
    assert not p["failed"] and p["saturated_steps"] == 0
    with open(out / "scenario-perturbation" / "steps.csv") as f:
        rows = list(csv.DictReader(f))
    starts = {row["run"] for row in rows}
    assert len(starts) == 2
    for row in rows:  # after one controlled step and after: within 1 % of the reference
        rel = abs(float(row["simulated_next_speed"]) - float(row["reference"])) / abs(float(row["reference"]))
        assert rel < 0.01, row
        assert 1 <= int(row["iterations"]) <= 15
    first = [r for r in rows if r["step"] == "1"]
    assert {round(float(r["measured_speed"]), 6) for r in first} == {-0.9, -1.3}


def test_tracking_and_stepping_stones(pipeline, paper_cfg):
    s, out = pipeline
    sc = s["stages"]["scenarios"]["scenarios"]
    for name in ("tracking", "stepping-stones"):
        r = sc[name]
        assert not r["failed"] and r["saturated_steps"] == 0 and r["steps"] == 25, name
        assert r["max_rel_error"] < 0.01 and r["plant"] == "compiled, ideal", name
    with open(out / "scenario-stepping-stones" / "steps.csv") as f:
        alphas = [float(row["foot_placement"]) for row in csv.DictReader(f)]
    rng = np.random.default_rng(paper_cfg.scenarios.seed)
    lo, hi = paper_cfg.scenarios.stone_foot_placement
    np.testing.assert_array_equal(alphas, rng.uniform(lo, hi, 25))  # exactly the stones asked for


def test_second_run_skips_every_stage(pipeline):
    _, out = pipeline
    r = run_cli("run", "--json", "--out", str(out), timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    s = json.loads(r.stdout)
    assert all(v["skipped"] for v in s["stages"].values()), s["stages"].keys()


def test_control_verify(pipeline):
    _, out = pipeline
    r = run_cli("control", "--speed", "-1.3", "--ref", "-1.1", "--verify", "--json", "--out", str(out))
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert set(d) >= {"foot_placement", "push_off", "iterations", "predicted_next_speed", "saturated",
                      "microseconds", "simulated_next_speed"}
    assert abs(d["simulated_next_speed"] + 1.1) / 1.1 < 0.01
    assert d["push_off"] == pytest.approx(0.18)  # too fast: foot placement moves, push-off nominal


def test_run_without_a_gait_solves_for_the_push_off(paper_cfg, tmp_path, monkeypatch):
    """Under computed-torque there is no periodic gait at the nominal controls: `deadbeat run`
    finds the push-off that makes the nominal mid-stance speed periodic and the scenarios use it."""
    import h5py

    from deadbeat_cli import pipeline
    from deadbeat_cli.config import replace
    from deadbeat_cli.learn import sampling
    from deadbeat_cli.robot import resolve
    from deadbeat_cli.stages.scenario import reference_speed

    cfg = resolve(replace(paper_cfg, **{"control.tracking": "computed-torque",
                                        "control.reference_start": "rest"}))
    stub = lambda *a, **k: {}  # noqa: E731 (only the gait stage is under test)
    monkeypatch.setattr(sampling, "sample_stage", stub)
    monkeypatch.setattr(pipeline, "fit_stage", stub)
    monkeypatch.setattr(pipeline, "scenario_stage", lambda cfg, out, name, **k: {"error": "stub"})
    logs: list[str] = []
    s = pipeline.run_pipeline(cfg, tmp_path, log=logs.append, plots=False)
    assert "error" not in s["stages"]["gait"]
    assert any("solving instead for the push-off" in m for m in logs)
    with h5py.File(tmp_path / "gait.h5") as f:
        assert f.attrs["solved_for"] == "push_off"
        assert f["metrics"].attrs["push_off"] == pytest.approx(0.142, abs=0.001)  # README
    assert reference_speed(cfg, tmp_path / "gait.h5", explicit=True) == (cfg.nominal.mid_stance_speed,
                                                                         str(tmp_path / "gait.h5"))


def _sections(text: str) -> dict[str, str]:
    """Each markdown heading -> the text under it up to the next heading."""
    out, title = {}, None
    for line in text.splitlines():
        if line.startswith("#"):
            title = line
            out[title] = ""
        elif title is not None:
            out[title] += line.strip()
    return out


def test_report_without_plots_has_no_empty_section(pipeline, tmp_path):
    from deadbeat_cli.report import write_report

    s, out = pipeline
    with_plots = _sections((out / "report.md").read_text())
    assert with_plots["## Fit"] and with_plots["### perturbation"]  # the figures are under them
    text = write_report(tmp_path, s, plots=False).read_text()
    sections = _sections(text)
    assert [t for t, body in sections.items() if not body and not t.startswith("## Scenarios")] == [], text
    assert text.count("Plots were not drawn") == 1 and "![" not in text
    assert "## Fit" not in sections and "## Reproduction" in sections
    assert "| mid-stance speed (rad/s) | -1.0928 |" in text


def test_config_show_chooses_the_stones_from_the_fit(pipeline, tmp_path):
    """`config show --out DIR` resolves scenarios.stone_foot_placement: auto as the stepping-stone
    scenario would, from DIR's fit; without a fit of this robot there it stays auto and says so."""
    _, out = pipeline
    cfg = tmp_path / "auto-stones.yaml"
    cfg.write_text("scenarios: {stone_foot_placement: auto}\n")
    r = run_cli("config", "show", "--json", "-c", str(cfg), "--out", str(out))
    assert r.returncode == 0, r.stderr
    lo, hi = json.loads(r.stdout)["scenarios"]["stone_foot_placement"]
    assert 0.0 < lo < hi and hi - lo == pytest.approx(0.2)  # the paper's spread, inside the box
    r = run_cli("config", "show", "--json", "-c", str(cfg), "--out", str(tmp_path))
    assert r.returncode == 0 and json.loads(r.stdout)["scenarios"]["stone_foot_placement"] == "auto"
    assert "no fit of this robot" in r.stderr
