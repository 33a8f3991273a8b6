"""``controller.swing_guard`` (scenarios/controllers.py): a decision whose step would scuff from the
state the robot reads is moved to a foot placement at which the model's step walks, and nothing else
is touched."""

from __future__ import annotations

import dataclasses

import numpy as np

from deadbeat_cli.config import load_config
from deadbeat_cli.control.deadbeat import Decision
from deadbeat_cli.scenarios.controllers import GUARD_MARGIN, GUARD_STEP, SwingGuard, _FromState
from deadbeat_cli.sim.step import Failure

CFG = load_config("configs/hardware.yaml")
BOUNDS = ((-1.5, -0.7), (0.25, 0.5), (0.05, 0.65))


def _decision(a: float, p: float = 0.17) -> Decision:
    return Decision(foot_placement=a, push_off=p, mode="foot_placement", iterations=1,
                    predicted_next_speed=-1.1, analytic_foot_placement=a, analytic_push_off=p,
                    converged=True, saturated=False, hit_iteration_cap=False, microseconds=0.0)


def _guard(a: float):
    model = _FromState(CFG, BOUNDS)
    return SwingGuard(lambda s, r, f=None: _decision(a if f is None else f), model, 0.5), model


def test_a_scuffing_step_is_moved_to_where_the_model_walks() -> None:
    guard, model = _guard(0.30)
    th, thd = model.plant.mid_stance(-1.55)
    thd = thd + np.array([0.0, 0.0, 0.0, 0.0, -2.0])  # the swing calf swung back by a push
    assert model.plant.step(th, thd, 0.30, 0.17).failure == Failure.SWING_TOO_SHORT
    guard.sees_state(th, thd)
    d = guard(-1.55, -1.1)
    assert d.push_off == 0.17 and d.foot_placement > 0.30
    assert model.plant.step(th, thd, d.foot_placement, 0.17).failure == Failure.OK
    first = d.foot_placement - GUARD_MARGIN  # the first that walks, then the margin past it
    assert model.plant.step(th, thd, first - GUARD_STEP, 0.17).failure == Failure.SWING_TOO_SHORT
    assert dataclasses.replace(d, foot_placement=0.30) == _decision(0.30)  # only the placement moved


def test_it_leaves_the_section_fixed_footholds_and_walking_steps_alone() -> None:
    guard, model = _guard(0.30)
    th, thd = model.plant.mid_stance(-1.55)
    assert model.plant.step(th, thd, 0.30, 0.17).failure == Failure.SWING_TOO_SHORT
    guard.sees_state(th, thd)  # on the 1-D map's section: the fit's own ground
    assert guard(-1.55, -1.1).foot_placement == 0.30
    off = thd + np.array([0.0, 0.0, 0.0, 0.0, -2.0])
    guard.sees_state(th, off)
    assert guard(-1.55, -1.1, 0.30).foot_placement == 0.30  # a stepping stone is where it is
    walking, _ = _guard(0.40)
    walking.sees_state(th, off)
    assert walking(-1.55, -1.1).foot_placement == 0.40
    assert guard(-1.55, -1.1).foot_placement == 0.30  # the state held for one decision only
