"""Pipeline stages as library calls: config in, artifacts out, a summary dict back.

Each stage is what one CLI subcommand does, usable from Python::

    from deadbeat_cli.config import load_config
    from deadbeat_cli.stages import gait_stage
    summary = gait_stage(load_config("configs/paper.yaml"), "artifacts")

One module per stage (gait, fit, control, scenario); ``deadbeat sample`` and ``deadbeat robustness``
live beside their domains (``learn.sampling.sample_stage``, ``robustness.study.robustness_stage``).
"""

from .control import control_stage
from .fit import fit_stage
from .gait import gait_stage
from .scenario import SCENARIOS, pipeline_scenarios, scenario_stage

__all__ = ["SCENARIOS", "control_stage", "fit_stage", "gait_stage", "pipeline_scenarios",
           "scenario_stage"]
