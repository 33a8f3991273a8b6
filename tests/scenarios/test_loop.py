"""The one closed loop (scenarios/loop.py) that the scenarios and the robustness walks share."""

from __future__ import annotations

import math

import numpy as np
import pytest

from deadbeat_cli.control.deadbeat import Decision
from deadbeat_cli.scenarios.loop import CONTROLLER_STATUS, closed_loop
from deadbeat_cli.scenarios.runner import run_closed_loop
from deadbeat_cli.sim.build import simulated_plant


def _decision(a: float, p: float) -> Decision:
    return Decision(foot_placement=a, push_off=p, mode="push_off", iterations=0,
                    predicted_next_speed=math.nan, analytic_foot_placement=a, analytic_push_off=p,
                    converged=True, saturated=False, hit_iteration_cap=False, microseconds=0.0)


@pytest.fixture(scope="module")
def plant(paper_cfg):
    return simulated_plant(paper_cfg)


def test_the_loop_walks_the_step_to_step_map(plant, paper_cfg) -> None:
    """Open loop at the nominal controls from -1.0 rad/s: the speeds the loop visits are the 1-D
    map iterated (eq. 10; ideal tracking keeps the state on the map's section), and it converges
    toward the periodic gait (-1.1148, README)."""
    a, p = paper_cfg.nominal.foot_placement, paper_cfg.nominal.push_off
    steps = list(closed_loop(plant, lambda s, r, f: _decision(a, p), -1.0, [0.0] * 12))
    assert len(steps) == 12 and all(st.ok for st in steps)
    s = -1.0
    for st in steps:
        assert st.speed == pytest.approx(s, abs=1e-9)
        s = float(plant.evaluate(np.array([[s, a, p]])).next_speed[0])
    assert abs(s + 1.1148) < 0.01  # 0.115 away at the start; eigenvalue 0.754 per step


def test_noise_reaches_the_controller_and_not_the_map_row(plant, paper_cfg) -> None:
    a, p = paper_cfg.nominal.foot_placement, paper_cfg.nominal.push_off
    seen = []

    def ctrl(s, r, f):
        seen.append(s)
        return _decision(a, p)

    noise = [0.1, -0.2, 0.05]
    steps = list(closed_loop(plant, ctrl, -1.1, [0.0] * 3, noise=noise))
    for st, n, m in zip(steps, noise, seen, strict=True):
        assert st.measured_speed == m == pytest.approx(st.speed + n, abs=1e-15)
        assert st.inputs[0] == st.speed


def test_non_finite_controls_stop_the_scenario_with_a_status(plant, paper_cfg) -> None:
    """A controller that returns NaN ends the walk as a recorded failure, not an exception."""
    a, p = paper_cfg.nominal.foot_placement, paper_cfg.nominal.push_off
    calls = []

    def ctrl(s, r, f):
        calls.append(s)
        return _decision(a, math.nan if len(calls) == 3 else p)

    res = run_closed_loop(plant, ctrl, -1.1, [-1.1] * 6, dense=False)
    assert res.failed and res.failure == CONTROLLER_STATUS
    assert [r.status for r in res.records] == ["ok", "ok", CONTROLLER_STATUS]
    assert math.isnan(res.records[-1].simulated_next_speed)


def test_an_adaptive_controller_observes_each_successful_step(plant, paper_cfg) -> None:
    a, p = paper_cfg.nominal.foot_placement, paper_cfg.nominal.push_off
    seen = []

    class Learner:
        def __call__(self, s, r, f):
            return _decision(a, p)

        def observe(self, x, nxt):
            seen.append((x.copy(), nxt))
            return 0.1, 0.0

    steps = list(closed_loop(plant, Learner(), -1.1, [0.0] * 4))
    assert len(seen) == 4
    for st, (x, nxt) in zip(steps, seen, strict=True):
        np.testing.assert_array_equal(x, st.inputs)
        assert nxt == st.result.next_speed
        assert (st.model_error_before, st.model_error_after) == (0.1, 0.0)
