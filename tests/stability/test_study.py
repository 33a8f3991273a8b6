"""``deadbeat robustness`` end to end on a tiny study: files, summary.json, resume, bad input."""

from __future__ import annotations

import csv
import json
import math
import warnings

import pytest

from deadbeat_cli.config import load_config
from deadbeat_cli.robustness import study as S
from tests.conftest import run_cli

TINY = """\
fit: {restarts: 1}
robustness:
  push: [8.0]
  sensor: [0.1, 0.2]
  mismatch: [0.1]
  walks: 3
  max_steps: 12
  markov_bins: 12
  markov_samples: 2
  markov_budget: 60
  basin_points: 7
  basin_steps: 2
"""
KEYS = {"magnitude", "walks", "mean_steps_to_failure", "ci95", "censored", "rms_error", "basin"}


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    p = tmp_path_factory.mktemp("tiny") / "tiny.yaml"
    p.write_text(TINY)
    return p


def _stage(tiny, out, model, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return S.robustness_stage(load_config(tiny), out, model_path=model, **kw)


def test_cli_writes_every_file_and_the_summary(tiny, small_model, tmp_path) -> None:
    (tmp_path / "report.md").write_text("# deadbeat: pipeline report\n\nbody\n")
    r = run_cli("robustness", "-c", str(tiny), "-o", str(tmp_path), "--model",
                str(small_model / "model.joblib"), "--jobs", "1", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    folder = tmp_path / "robustness"
    on_disk = json.loads((folder / "summary.json").read_text())
    assert on_disk["controllers"] == s["controllers"]
    assert list(s["controllers"]) == ["deadbeat", "partial", "exact", "linear", "nominal"]
    for c, entry in s["controllers"].items():
        assert set(entry) == {"basin", "push", "sensor", "mismatch"}
        for d, mags in (("push", [8.0]), ("sensor", [0.1, 0.2]), ("mismatch", [0.1])):
            assert [row["magnitude"] for row in entry[d]] == mags
            for row in entry[d]:
                assert KEYS <= set(row), c
                assert row["walks"] == 3 and 0 <= row["censored"] <= 3
                # a fresh draw every step is a Markov chain; a mismatched plant fixed per walk is not
                assert row["markov"] == (d != "mismatch")
                assert not row["markov"] or row["markov_sampled_steps"] >= 12 * 2
    for d, n in (("push", 1), ("sensor", 2), ("mismatch", 1)):
        with open(folder / f"{d}.csv") as f:
            rows = list(csv.DictReader(f))
        assert len(rows) == 5 * n * 3
        assert all(1 <= int(r["steps"]) <= 12 for r in rows)
    for f in ("basins.csv", "mfpt.png", "basins.png", "errors.png", "report.md"):
        assert (folder / f).stat().st_size > 0, f
    assert "| push | 8 |" in (folder / "report.md").read_text()
    assert not (folder / S.PARTIAL).exists()
    # the pipeline's report gets one robustness table, replaced (not repeated) by a second study
    from deadbeat_cli.report import update_robustness_section

    update_robustness_section(tmp_path)
    main = (tmp_path / "report.md").read_text()
    assert main.startswith("# deadbeat: pipeline report\n\nbody\n")
    assert main.count("## Robustness") == 1 and "| mismatch | 0.1 |" in main
    # the deadbeat controller recovers the gait's neighbourhood in one step, nominal does not
    b = s["controllers"]
    # (start grid -2.5, -2.13, ..., -0.3: -1.03 is the start nearest the gait's -1.115)
    assert b["deadbeat"]["basin"]["one_step"][0] <= -1.4 and b["deadbeat"]["basin"]["one_step"][1] >= -0.67
    assert b["nominal"]["basin"]["one_step"] == [None, None]  # 0.75 of the error is left after a step


def test_the_peers_walk_in_the_study(tiny, small_model, tmp_path) -> None:
    """hlip and capture-point (control/peers.py) beside nominal: every cell walked, a Markov chain
    for each (they remember nothing between steps), and both recover the gait's neighbourhood
    within the basin's steps where the open loop does not."""
    from deadbeat_cli.config import replace

    cfg = replace(load_config(tiny), **{"robustness.controllers": ["hlip", "capture-point", "nominal"],
                                       "robustness.sensor": [0.1], "robustness.basin_steps": 6})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = S.robustness_stage(cfg, tmp_path, model_path=small_model / "model.joblib", plots=False)
    assert list(s["controllers"]) == ["hlip", "capture-point", "nominal"]
    for c in ("hlip", "capture-point"):
        for d in ("push", "sensor", "mismatch"):
            (row,) = s["controllers"][c][d]
            assert row["walks"] == 3 and row["markov"] == (d != "mismatch")
            # the paper gait's peak is 778 N m (model notes); a pushed walk asks for more, not 10x
            assert 500 < row["peak_torque"] < 5000
        lo, hi = s["controllers"][c]["basin"]["n_step"]
        assert lo is not None and lo <= -1.4 and hi >= -1.04  # the grid: ..., -1.4, -1.03, -0.67
    assert not any(math.isfinite(x) for x in s["controllers"]["nominal"]["basin"]["n_step"])


def test_hzd_walks_its_own_plant_in_the_study(tiny, small_model, tmp_path) -> None:
    """hzd beside nominal: its walks on the ideal plant held on its constraints, about its own
    orbit (-2.135 rad/s at mid-stance, not the study's -1.115), no Markov chain (it carries its
    last update); its event-based update recovers starts the open loop does not."""
    from deadbeat_cli.config import replace

    cfg = replace(load_config(tiny), **{"robustness.controllers": ["hzd", "nominal"],
                                       "robustness.sensor": [0.1], "robustness.basin_steps": 4})
    assert not [t for t in S.plan(cfg) if t.kind == "markov" and t.controller == "hzd"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = S.robustness_stage(cfg, tmp_path, model_path=small_model / "model.joblib", plots=False)
    for d in ("push", "sensor", "mismatch"):
        (row,) = s["controllers"]["hzd"][d]
        assert row["walks"] == 3 and not row["markov"] and row["rms_error_pct"] < 30
    lo, hi = s["controllers"]["hzd"]["basin"]["n_step"]
    assert lo is not None and lo <= -2.5 + 1e-9 and hi >= -1.8
    assert s["controllers"]["hzd"]["walked_on"] == "ideal, on the HZD constraints"
    assert "walked_on" not in s["controllers"]["nominal"]
    from deadbeat_cli.report import robustness_footnotes

    assert any(n.startswith("hzd walked its own plant (ideal") for n in robustness_footnotes(s))


def test_hzd_is_refused_off_the_ideal_plant(tmp_path, small_model) -> None:
    body = ("fit: {restarts: 1}\nsimulation: {simulator: reference}\n"
            "robustness: {controllers: [hzd], push: null, sensor: [0.1], mismatch: null, walks: 1,"
            " max_steps: 2}\n")
    (tmp_path / "c.yaml").write_text(body)
    r = run_cli("robustness", "-c", str(tmp_path / "c.yaml"), "-o", str(tmp_path), "--model",
                str(small_model / "model.joblib"), "--jobs", "1")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "robustness.controllers: hzd walks the ideal plant" in r.stderr and "reference" in r.stderr


def test_an_interrupted_study_resumes_its_finished_tasks(tiny, small_model, tmp_path, monkeypatch) -> None:
    model = small_model / "model.joblib"
    whole = _stage(tiny, tmp_path / "whole", model, plots=False)
    real, calls = S.run_task, []

    def interrupted(study, i, task):
        if len(calls) == 7:
            raise KeyboardInterrupt
        calls.append(task.key)
        return real(study, i, task)

    monkeypatch.setattr(S, "run_task", interrupted)
    with pytest.raises(KeyboardInterrupt):
        _stage(tiny, tmp_path / "cut", model, plots=False)
    kept = list((tmp_path / "cut" / "robustness" / S.PARTIAL).glob("task-*.json"))
    assert len(kept) == 7
    monkeypatch.setattr(S, "run_task", real)
    resumed = _stage(tiny, tmp_path / "cut", model, plots=False)
    assert resumed["resumed"] == 7
    assert resumed["controllers"] == whole["controllers"]  # same seeds, same walks, same numbers


@pytest.mark.parametrize("body, field", [
    ("robustness: {walks: 0}", "robustness.walks"),
    ("robustness: {controllers: [deadbeat, pid]}", "robustness.controllers[1]"),
    ("robustness: {controllers: [deadbeat, deadbeat]}", "robustness.controllers"),
    ("robustness: {partial_gain: 1.5}", "robustness.partial_gain"),
    ("robustness: {mismatch: [0.1, 1.0]}", "robustness.mismatch[1]"),
    ("robustness: {markov_speed: [-0.3, -2.0]}", "robustness.markov_speed"),
    ("robustness: {sensor: []}", "robustness.sensor"),
    ("robustness: {speed: 3}", "robustness.speed"),
])
def test_bad_robustness_section_is_one_line_and_exit_2(body, field, tmp_path, small_model) -> None:
    p = tmp_path / "bad.yaml"
    p.write_text(body + "\n")
    r = run_cli("robustness", "-c", str(p), "-o", str(tmp_path), "--model",
                str(small_model / "model.joblib"))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0], r.stderr
    assert not (tmp_path / "robustness").exists()


def test_pushes_the_plant_cannot_take_and_missing_model_are_refused(tmp_path, small_model) -> None:
    """The study walks the config's plant: the reference simulator takes no push within a step, so
    a study with pushes there is refused in one line before any walk (nothing is substituted)."""
    p = tmp_path / "ref.yaml"
    p.write_text("control: {tracking: computed-torque, torque_limit: 700}\n"
                 "simulation: {simulator: reference}\n")
    r = run_cli("robustness", "-c", str(p), "-o", str(tmp_path), "--model", str(small_model / "model.joblib"))
    assert r.returncode == 2 and "robustness.push" in r.stderr and "reference" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "robustness").exists()
    p.write_text("simulation: {simulator: reference}\nrobustness: {push: null}\n")
    r = run_cli("robustness", "-c", str(p), "-o", str(tmp_path), "--model", str(small_model / "model.joblib"))
    assert r.returncode == 2 and "robustness.mismatch_push" in r.stderr
    r = run_cli("robustness", "-o", str(tmp_path / "empty"))
    assert r.returncode == 2 and "model" in r.stderr.lower()
    r = run_cli("robustness", "-o", str(tmp_path), "--jobs", "0", "--model",
                str(small_model / "model.joblib"))
    assert r.returncode == 2 and "--jobs" in r.stderr


def test_dask_cluster_gives_the_same_study(tiny, small_model, tmp_path) -> None:
    model = small_model / "model.joblib"
    here = _stage(tiny, tmp_path / "here", model, plots=False)
    there = _stage(tiny, tmp_path / "there", model, plots=False, jobs=2, backend="dask")
    assert (here["backend"], there["backend"]) == ("in-process", "dask")
    assert there["controllers"] == here["controllers"]  # every task depends only on its seeds


def test_study_on_the_computed_torque_plant(tmp_path, fit_yaml) -> None:
    """Under computed torque the walks step the full state (a push leaves tracking errors), every
    cell gets its walks and no Markov chain is planned (its state would be the speed alone)."""
    from deadbeat_cli.config import replace
    from deadbeat_cli.learn.sampling import sample_stage
    from deadbeat_cli.stages import fit_stage

    cfg = replace(load_config(fit_yaml), **{"control.tracking": "computed-torque",
                                            "sample.design": "sobol", "sample.n": 300})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sample_stage(cfg, tmp_path, plots=False)
        fit_stage(cfg, tmp_path, plots=False)
    cfg = replace(cfg, **{"robustness.controllers": ["deadbeat", "nominal"], "robustness.push": [8.0],
                          "robustness.sensor": [0.1], "robustness.mismatch": [0.1],
                          "robustness.walks": 4, "robustness.max_steps": 12,
                          "robustness.basin_points": 7, "robustness.basin_steps": 2})
    assert [t for t in S.plan(cfg) if t.kind == "markov"] == []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = S.robustness_stage(cfg, tmp_path, model_path=tmp_path / "model.joblib", plots=False)
    for c in ("deadbeat", "nominal"):
        for d in ("push", "sensor", "mismatch"):
            (row,) = s["controllers"][c][d]
            assert row["walks"] == 4 and row.get("markov_mfpt") is None
    # feedback beats the open loop under the pushes here too (steps walked, all four walks)
    walked = {c: s["controllers"][c]["push"][0]["mean_steps_to_failure"]
              for c in ("deadbeat", "nominal")}
    assert walked["nominal"] is not None
    assert walked["deadbeat"] is None or walked["deadbeat"] > walked["nominal"]


def test_a_fall_in_push_csv_steps_again_to_the_same_failure(small_model, tmp_path) -> None:
    """Each fall's row holds what the step it fell on needs (start speed, controls, its push): on the
    ideal plant (a push moves only th1dot, so the state is the speed's) stepping it again from those
    columns fails the same way, and without its push the same step walks where the fall was the push's."""
    from deadbeat_cli.sim.build import simulated_plant
    from deadbeat_cli.sim.step import FAILURE_NAMES

    p = tmp_path / "hard.yaml"
    p.write_text(TINY.replace("push: [8.0]", "push: [30.0]").replace("sensor: [0.1, 0.2]", "sensor: null")
                 .replace("mismatch: [0.1]", "mismatch: null").replace("walks: 3", "walks: 6")
                 + "  controllers: [deadbeat]\n")
    cfg = load_config(p)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        S.robustness_stage(cfg, tmp_path, model_path=small_model / "model.joblib", plots=False)
    with open(tmp_path / "robustness" / "push.csv") as f:
        rows = list(csv.DictReader(f))
    falls = [r for r in rows if r["failed"] == "1"]
    assert falls, "30 N s pushes on the paper's robot fell no walk in 6 x 12 steps"
    assert all(r["fall_speed"] == "" for r in rows if r["failed"] == "0")
    assert all(r["fall_height"] == "" for r in falls)  # flat ground
    plant = simulated_plant(cfg)
    pushed_only = 0
    for r in falls:
        speed, a, po = (float(r[f"fall_{k}"]) for k in ("speed", "foot_placement", "push_off"))
        push = (float(r["fall_push"]), cfg.robustness.push_height, float(r["fall_push_time"]))
        again = plant.step(*plant.mid_stance(speed), a, po, push=push)
        assert FAILURE_NAMES[int(again.failure)] == r["failure"], r
        if int(r["steps"]) >= 2:
            assert r["fall_previous_push"] != "" and r["fall_previous_push_time"] != ""
        else:  # no step, so no push, before the first
            assert r["fall_previous_push"] == "" and r["fall_previous_push_time"] == ""
        pushed_only += plant.step(*plant.mid_stance(speed), a, po).ok
    assert pushed_only >= 1  # some fall was the push within the step, not the decision
