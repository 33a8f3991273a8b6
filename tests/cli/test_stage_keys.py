"""A stage of ``deadbeat run`` is skipped only when nothing it reads has changed: the plant's
sections (MuJoCo's contact, the hardware layer, the simulated robot) included."""

from __future__ import annotations

import dataclasses

import pytest

from deadbeat_cli.config import load_config
from deadbeat_cli.pipeline import STAGE_SECTIONS, stage_key

STAGES = tuple(STAGE_SECTIONS)


@pytest.fixture(scope="module")
def cfg():
    return load_config("configs/robust-mujoco.yaml")


def _keys(c) -> dict[str, str]:
    return {s: stage_key(c, s, []) for s in STAGES}


def _moved(a, b) -> set[str]:
    ka, kb = _keys(a), _keys(b)
    return {s for s in STAGES if ka[s] != kb[s]}


def _with(c, section: str, **fields):
    return dataclasses.replace(c, **{section: dataclasses.replace(getattr(c, section), **fields)})


@pytest.mark.parametrize(("section", "fields"), [
    ("mujoco", {"friction": 1.0}),
    ("mujoco", {"timestep": 0.0005}),
    ("hardware", {"latency": 0.001}),
    ("simulation", {"simulator": "fast"}),
    ("control", {"kp": 50.0}),
])
def test_a_plant_setting_reruns_every_stage(cfg, section, fields):
    assert _moved(cfg, _with(cfg, section, **fields)) == set(STAGES)


def test_a_simulated_robot_of_its_own_reruns_every_stage(cfg):
    torso = dataclasses.replace(cfg.model.torso, mass=cfg.model.torso.mass * 1.1)
    plant = dataclasses.replace(cfg.model, torso=torso)
    assert _moved(cfg, dataclasses.replace(cfg, plant=plant)) == set(STAGES)


def test_the_push_pulse_reruns_only_the_fit_whose_recovery_maps_are_pushed(cfg):
    assert _moved(cfg, _with(cfg, "mujoco", push_pulse=0.02)) == {"fit"}


def test_a_robustness_setting_reruns_nothing(cfg):
    assert _moved(cfg, _with(cfg, "robustness", seed=cfg.robustness.seed + 1)) == set()
