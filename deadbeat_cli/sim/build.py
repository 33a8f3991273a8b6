"""From a config to what is simulated: the model's biped and step settings, and the plant.

The one place a :class:`~deadbeat_cli.config.Config` becomes a
:class:`~deadbeat_cli.model.kinematics.Biped`, :class:`~deadbeat_cli.sim.step.StepSettings` and a
:class:`~deadbeat_cli.sim.plant.Plant`; every layer above ``sim`` builds them here.
"""

from __future__ import annotations

from ..config import Config
from ..model.kinematics import Biped
from ..model.params import BipedParams
from .plant import Plant, make_plant
from .step import StepSettings


def build(cfg: Config) -> tuple[Biped, StepSettings]:
    """The biped and the step settings of a config."""
    return Biped.from_params(BipedParams.from_config(cfg.model)), StepSettings.from_config(cfg)


def build_plant(cfg: Config) -> Biped:
    """The robot that is simulated: ``plant:`` if the config has one, else the model. The step
    settings stay the model's (a push-off command is a fraction of the model's M sqrt(g L))."""
    return Biped.from_params(BipedParams.from_config(cfg.plant or cfg.model))


def simulated_plant(cfg: Config, *, metrics: bool = True) -> Plant:
    """The plant that closed loops walk: :func:`build_plant`'s robot under the model's step settings,
    on ``simulation.simulator``'s backend (with each step's peak torques and work); a backend that
    computes torques (MuJoCo) computes them on the model."""
    model = Biped.from_params(BipedParams.from_config(cfg.model))
    return make_plant(build_plant(cfg), StepSettings.from_config(cfg), metrics=metrics, model=model)


__all__ = ["build", "build_plant", "simulated_plant"]
