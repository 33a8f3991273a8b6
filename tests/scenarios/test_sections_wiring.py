"""controller.sections in the controllers built from a model file: the section maps ride on the map
(load_model_for), wrap the controller, and the paper's controllers of the robustness study stay
once-per-step."""

from __future__ import annotations

import types

import numpy as np
import pytest

from deadbeat_cli.config import Config, replace
from deadbeat_cli.errors import ConfigError
from deadbeat_cli.learn.gp import Box
from deadbeat_cli.robustness.controllers import carries_state, once_per_step
from deadbeat_cli.scenarios.controllers import make_controller
from deadbeat_cli.scenarios.sections import WithSections


class _Map:
    """The least a map needs for make_controller's wiring (never asked to decide here)."""

    box = Box(low=np.array([-1.5, 0.2, 0.0]), high=np.array([-0.7, 0.6, 1.0]))
    margin_model = None
    section_policy = None


def test_sections_without_maps_in_the_model_file_are_one_line():
    cfg = replace(Config(), **{"controller.sections": [0.05]})
    with pytest.raises(ConfigError, match=r"^controller\.sections: \[0\.05\]: the model file has no") as e:
        make_controller(_Map(), cfg)
    assert "\n" not in str(e.value)


def test_sections_wrap_the_controller_with_the_model_files_policy():
    m = _Map()
    m.section_policy = types.SimpleNamespace(maps={0.05: None, 0.1: None})
    c = make_controller(m, replace(Config(), **{"controller.sections": [0.1, 0.05]}))
    assert isinstance(c, WithSections) and c.section_policy is m.section_policy
    with pytest.raises(ConfigError):  # maps at other times than the config's
        make_controller(m, replace(Config(), **{"controller.sections": [0.075]}))
    assert not isinstance(make_controller(m, Config()), WithSections)


def test_the_papers_controllers_decide_once_per_step():
    cfg = replace(Config(), **{"controller.sections": [0.05]})
    assert once_per_step(cfg, "fit").controller.sections is None
    assert carries_state("robust", cfg) and not carries_state("deadbeat", cfg)
