"""``deadbeat robustness`` walks the plant the config names: on MuJoCo every walk is MuJoCo's own
steps (a mismatched robot a MuJoCo model of the scaled links), the summary and the reports say so,
and a disturbance a plant cannot take is refused in one line before any walk."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from deadbeat_cli.config import load_config, replace
from deadbeat_cli.errors import ConfigError
from deadbeat_cli.robustness import study as S
from deadbeat_cli.robustness import walks as W
from deadbeat_cli.sim.build import build

mujoco = pytest.importorskip("mujoco")

from deadbeat_cli.sim.mujoco.plant import MujocoPlant  # noqa: E402


@pytest.fixture(scope="module")
def ct_model(tmp_path_factory, fit_yaml):
    """A model file fitted on the compiled computed-torque plant (its tracking is MuJoCo's)."""
    from deadbeat_cli.learn.sampling import sample_stage
    from deadbeat_cli.stages import fit_stage

    out = tmp_path_factory.mktemp("ct-model")
    cfg = replace(load_config(fit_yaml), **{"control.tracking": "computed-torque", "sample.design": "sobol",
                                            "sample.n": 300})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sample_stage(cfg, out, plots=False)
        fit_stage(cfg, out, plots=False)
    return cfg, out


def _mujoco_study(cfg):
    return replace(cfg, **{"simulation.simulator": "mujoco", "robustness.controllers": ["nominal"],
                           "robustness.push": [8.0], "robustness.sensor": None,
                           "robustness.mismatch": [0.3], "robustness.walks": 2,
                           "robustness.max_steps": 3, "robustness.basin_points": 2,
                           "robustness.basin_steps": 1})


def _by_hand(plant, cfg, disturbance: str, w: int, reference: float, step_time: float) -> list[float]:
    """The next speeds of walk ``w`` of the study's first magnitude, stepped here on ``plant``."""
    rc, n = cfg.robustness, cfg.nominal
    d = W.DISTURBANCES[disturbance](rc, W.magnitudes(cfg, disturbance)[0],
                                    W.walk_rng(rc.seed, disturbance, 0, w), rc.max_steps, step_time)
    th, thd = plant.mid_stance(reference)
    out = []
    for i in range(rc.max_steps):
        r = plant.step(th, thd, n.foot_placement, n.push_off, push=d.pushes[i])
        if not r.ok:
            break
        out.append(r.next_speed)
        th, thd = r.th, r.thd
    return out


def test_a_mujoco_study_walks_mujoco(ct_model, tmp_path) -> None:
    cfg, folder = ct_model
    mj = _mujoco_study(cfg)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = S.robustness_stage(mj, tmp_path, model_path=folder / "model.joblib", plots=False)
    assert s["plant"] == {"simulator": "mujoco", "tracking": "computed-torque",
                          "name": "MuJoCo, computed-torque", "robot": "model:",
                          "hardware": "ideal sensing and actuation",
                          "floor": "MuJoCo's floor, friction 10",
                          "push": "as a force pulse of 1 ms on the torso",
                          "fitted_on": "fast"}  # (this map was fitted on the compiled plant: carried over)
    report = (tmp_path / "robustness" / "report.md").read_text()
    assert "MuJoCo, computed-torque" in report
    assert "push N s (standard deviation), as a force pulse of 1 ms on the torso" in report
    ref, step_time = s["reference_speed"], s["step_time"]
    bp, st = build(mj)
    # every walk of the study is MuJoCo's steps on the same draws (pushes as force pulses; the
    # mismatched walks on a MuJoCo model of the scaled links, torques computed on the model)
    study = S.Study(mj, str(folder / "model.joblib"), ref, step_time, s["gait"]["step_length"], 0.0)
    for d in ("push", "mismatch"):
        task = S.Task("walks", "nominal", d, 0)
        _, r = S.run_task(study, 0, task)
        for w, got in enumerate(r["walks"]):
            rng = W.walk_rng(mj.robustness.seed, d, 0, w)
            draws = W.DISTURBANCES[d](mj.robustness, W.magnitudes(mj, d)[0], rng, mj.robustness.max_steps,
                                      step_time)
            plant = MujocoPlant(W.mismatched(bp, draws.scales), st, controller=bp)
            expected = _by_hand(plant, mj, d, w, ref, step_time)
            assert len(expected) >= 1
            np.testing.assert_allclose(ref + np.asarray(got["errors"]), expected, rtol=0, atol=1e-9)
    # ... and not the compiled computed-torque plant's, whose steps differ by the soft contact
    compiled = S.simulated_plant(replace(mj, **{"simulation.simulator": "fast"}))
    far = _by_hand(compiled, mj, "push", 0, ref, step_time)
    near = _by_hand(MujocoPlant(bp, st), mj, "push", 0, ref, step_time)
    assert abs(far[0] - near[0]) > 1e-4


@pytest.mark.parametrize("changes, field", [
    ({"simulation.simulator": "reference", "control.tracking": "computed-torque"}, "robustness.push"),
    ({"simulation.simulator": "reference", "robustness.push": None}, "robustness.mismatch_push"),
    ({"simulation.simulator": "mujoco", "control.tracking": "computed-torque", "robustness.push": None,
      "robustness.terrain": [0.01]}, "robustness.terrain"),
])
def test_a_disturbance_the_plant_cannot_take_is_refused_before_any_walk(fit_yaml, changes, field) -> None:
    cfg = replace(load_config(fit_yaml), **changes)
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")) as e:
        W.check_plant(cfg)
    assert "\n" not in str(e.value)


def test_decisions_within_the_step_on_another_plant_are_refused_when_the_config_is_read() -> None:
    cfg = load_config("configs/robust.yaml")
    # the compiled plant stops at sections under either tracking, MuJoCo runs the step again from
    # a re-plan; the compiled plant's eq.-2 loop under a robot's hardware does neither
    assert replace(cfg, **{"control.tracking": "computed-torque"}).controller.sections
    assert replace(cfg, **{"control.tracking": "computed-torque", "simulation.simulator": "mujoco",
                           "controller.rescue.sections": None}).controller.sections
    with pytest.raises(ConfigError, match=r"controller\.sections"):
        replace(cfg, **{"control.tracking": "computed-torque", "hardware.latency": 0.001,
                        "controller.rescue.sections": None})


@pytest.mark.parametrize(("simulator", "pulse", "said"), [
    ("fast", 0.001, "as an impulse on the torso, the stance foot pinned"),
    ("mujoco", 0.01, "as a force pulse of 10 ms on the torso"),
    ("reference", 0.001, None),  # (its step takes no push: a push study there is refused)
])
def test_the_summary_says_how_the_plant_takes_a_push(fit_yaml, simulator, pulse, said) -> None:
    """MuJoCo's steps per fall under a push depend on the pulse's length (docs/robust-walking.md),
    so a summary names it; the rigid plants' push is an impulse on the pinned foot."""
    cfg = replace(load_config(fit_yaml), **{"simulation.simulator": simulator, "mujoco.push_pulse": pulse,
                                            "control.tracking": "computed-torque"})
    assert S.walked_on(cfg)["push"] == said
