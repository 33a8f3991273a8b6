"""Without the mujoco extra, simulation.simulator: mujoco is one line naming the extra (exit 2)."""

from __future__ import annotations

import sys

import pytest

from deadbeat_cli.config import Config, replace
from deadbeat_cli.errors import ConfigError, UserError
from deadbeat_cli.robot import resolve
from deadbeat_cli.sim.build import build
from deadbeat_cli.sim.plant import make_plant
from tests.conftest import run_cli

MJ = {"control.tracking": "computed-torque", "simulation.simulator": "mujoco"}


def test_missing_extra_is_one_line(monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco raises ImportError
    for name in [m for m in sys.modules if m.startswith("deadbeat_cli.sim.mujoco")]:
        monkeypatch.delitem(sys.modules, name)
    with pytest.raises(UserError, match=r"^simulation\.simulator: mujoco needs the mujoco extra: "
                                        r"pip install -e '\.\[mujoco\]'$"):
        make_plant(*build(replace(Config(), **MJ)))


def test_ideal_tracking_on_mujoco_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="needs control.tracking: computed-torque"):
        replace(Config(), **{"simulation.simulator": "mujoco"})
    bad = tmp_path / "mj.yaml"
    bad.write_text("simulation: {simulator: mujoco}\n")
    r = run_cli("gait", "--config", str(bad), "--no-plots", "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and r.stderr.startswith("error: simulation.simulator: mujoco needs")
    assert "Traceback" not in r.stderr


def test_robustness_study_is_smaller_on_mujoco_by_default():
    """``robustness.walks`` / ``max_steps`` ``auto``: 20 x 100 on the project's plant, 4 x 20 on
    MuJoCo (a MuJoCo step costs about 40 compiled ones); a value the user set stays."""
    ours = resolve(Config()).robustness
    mj = replace(Config(), **{"simulation.simulator": "mujoco", "control.tracking": "computed-torque"})
    theirs = resolve(mj).robustness
    assert (ours.walks, ours.max_steps) == (20, 100) and (theirs.walks, theirs.max_steps) == (4, 20)
    asked = resolve(replace(mj, **{"robustness.walks": 7})).robustness
    assert (asked.walks, asked.max_steps) == (7, 20)
