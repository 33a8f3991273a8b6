"""Learning from the robot's own steps (learn/online.py, ``controller.adapt``) and the ``plant:``
section: a plant that differs from the model the controller was fitted on."""

from __future__ import annotations

import csv
import json
import warnings

import numpy as np
import pytest

from deadbeat_cli.config import config_from_dict, load_config, replace
from deadbeat_cli.learn.online import AdaptiveStepMap
from deadbeat_cli.robot import resolve
from deadbeat_cli.scenarios.controllers import fit_controller, load_model_for
from deadbeat_cli.sim.build import build, build_plant
from tests.conftest import run_cli


@pytest.fixture(scope="module")
def fitted(small_model, fit_yaml):
    cfg = resolve(load_config(fit_yaml))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model, _ = load_model_for(cfg, small_model / "model.joblib")
    return cfg, model


def _walk(cfg, model, plant_map, adapt: bool, steps: int, start: float, ref: float) -> np.ndarray:
    """Deadbeat on the fit (optionally adapting) against a synthetic plant map; the errors."""
    from deadbeat_cli.control.deadbeat import bounds_from_box

    m = AdaptiveStepMap(model, window=30, sigma=0.05, noise=1e-4) if adapt else model
    decide = fit_controller(m, cfg, bounds_from_box(model.box.low, model.box.high))
    s, errors = start, []
    for _ in range(steps):
        d = decide(s, ref)
        nxt = plant_map(s, d.foot_placement, d.push_off)
        if adapt:
            m.observe(np.array([s, d.foot_placement, d.push_off]), nxt)
        errors.append(nxt - ref)
        s = nxt
    return np.array(errors)


def test_adaptation_drives_a_biased_map_to_zero_error(fitted) -> None:
    cfg, model = fitted
    ref = -1.1148

    def biased(s, a, p):  # the plant answers 0.02 rad/s slower, and its slope differs
        return model.mean(s, a, p) + 0.02 + 0.05 * (s - ref)

    cfg = replace(cfg, **{"controller.tolerance": 1e-7})  # the refinement's stop, not the learning
    plain = _walk(cfg, model, biased, False, 20, -0.9, ref)
    learnt = _walk(cfg, model, biased, True, 20, -0.9, ref)
    assert np.all(np.abs(plain[-5:]) > 0.015)  # one-step deadbeat keeps the map's bias
    assert np.max(np.abs(learnt[-5:])) < 1e-4 * abs(ref)
    assert abs(learnt[0]) == pytest.approx(abs(plain[0]), rel=1e-9)  # nothing learnt before step 1


def test_adaptive_map_with_nothing_observed_is_the_fit(fitted) -> None:
    _, model = fitted
    m = AdaptiveStepMap(model)
    for x in ([-1.1, 0.375, 0.18], [-0.9, 0.3, 0.5]):
        assert m.mean(*x) == model.mean(*x)
        assert (m.f(x[0]), m.g1(x[0]), m.g2(x[0])) == (model.f(x[0]), model.g1(x[0]), model.g2(x[0]))
    m.observe(np.array([-1.1, 0.375, 0.18]), float("nan"))  # a fall teaches nothing
    assert m.observed == 0
    for k in range(40):
        m.observe(np.array([-1.1, 0.375, 0.18 + 0.001 * k]), model.mean(-1.1, 0.375, 0.18) + 0.01)
    assert m.observed == 30  # the window bounds the memory


def test_plant_section_takes_model_values_for_missing_keys() -> None:
    cfg = config_from_dict({"model": {"thigh": {"mass": 8.0}}, "plant": {"torso": {"com": 0.6}}})
    assert cfg.plant.torso.com == 0.6
    assert cfg.plant.torso.mass == cfg.model.torso.mass
    assert cfg.plant.thigh.mass == 8.0  # the user's model, not the paper's
    assert config_from_dict({}).plant is None
    assert build_plant(cfg).params.c0 == 0.6 and build(cfg)[0].params.c0 == 0.5
    via_replace = replace(config_from_dict({"model": {"thigh": {"mass": 8.0}}}), **{"plant.torso.com": 0.6})
    assert via_replace.plant == cfg.plant  # a plant made by replace also starts as the model


@pytest.mark.parametrize("body, field", [
    ("plant: {foot: {mass: 1.0}}", "plant.foot"),
    ("plant: {torso: {colour: 1}}", "plant.torso.colour"),
    ("plant: {torso: {com: 2.0}}", "plant.torso.com"),
    ("plant: 3", "plant"),
    ("controller: {adapt_window: 0}", "controller.adapt_window"),
])
def test_bad_plant_or_adapt_is_one_line_and_exit_2(body, field, tmp_path) -> None:
    p = tmp_path / "bad.yaml"
    p.write_text(body + "\n")
    r = run_cli("gait", "-c", str(p), "-o", str(tmp_path), "--no-plots")
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0], r.stderr


@pytest.mark.parametrize("adapt", [False, True])
def test_scenario_on_a_plant_with_a_higher_torso_com(adapt, small_model, fit_yaml, tmp_path) -> None:
    """The issue's measurement: torso COM 20 % up; 20 steps of perturbation recovery in the full
    simulator; without adaptation a steady error, with it the last 5 steps under 0.05 % (on this
    small fit with a refinement tolerance of 1e-4 rad/s, so the stop does not hide the learning)."""
    yaml = fit_yaml.read_text() + ("plant: {torso: {com: 0.6}}\n"
                                   "scenarios: {perturbation_steps: 20, perturbation_speeds: [-0.9]}\n"
                                   f"controller: {{adapt: {str(adapt).lower()}, tolerance: 1.0e-4}}\n")
    p = tmp_path / "plant.yaml"
    p.write_text(yaml)
    r = run_cli("scenario", "perturbation", "-c", str(p), "-o", str(tmp_path), "--model",
                str(small_model / "model.joblib"), "--no-plots", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert not s["failed"]
    with open(tmp_path / "scenario-perturbation" / "steps.csv") as f:
        rows = list(csv.DictReader(f))
    last = [abs(float(x["error"])) / abs(float(x["reference"])) for x in rows[-5:]]
    if adapt:
        assert max(last) < 5e-4
        before = [abs(float(x["model_error_before"])) for x in rows]
        after = [abs(float(x["model_error_after"])) for x in rows]
        assert all(a <= b + 1e-12 for a, b in zip(after, before, strict=True))
    else:
        assert min(last) > 1e-3  # the fit's steady error on this plant
        assert all(x["model_error_before"] == "nan" for x in rows)
