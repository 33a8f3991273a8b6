"""The friction cone on the rigid plants (``simulation.friction``): a stance ground force or a
foot-strike impulse outside ``|F_x| <= mu F_y`` is ``slip``, in both backends alike; without the
field the pinned foot of the paper (its guard constant, every verdict as before)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from deadbeat_cli.config import load_config, replace
from deadbeat_cli.errors import ConfigError
from deadbeat_cli.sim.build import build
from deadbeat_cli.sim.plant import make_plant
from deadbeat_cli.sim.step import Failure

ROBUST = load_config("configs/robust.yaml")
ROWS = np.array([[-1.1148, 0.375, 0.276114], [-1.3, 0.45, 0.4], [-0.9, 0.3, 0.15], [-1.1148, 0.5, 0.6],
                 [-0.8, 0.25, 0.1], [-1.0, 0.35, 0.2]])


def _plants(friction):
    bp, st = build(replace(ROBUST, **{"simulation.friction": friction}))
    return [make_plant(bp, dataclasses.replace(st, simulator=s)) for s in ("fast", "reference")]


@pytest.mark.parametrize("friction", [1.0, 1.5])
def test_both_backends_give_the_same_slips(friction) -> None:
    fast, ref = (p.evaluate(ROWS) for p in _plants(friction))
    assert fast.failure.tolist() == ref.failure.tolist()
    assert np.allclose(fast.next_speed, ref.next_speed, rtol=0, atol=1e-8, equal_nan=True)
    if friction == 1.0:
        assert Failure.SLIP in fast.failure and Failure.OK in fast.failure


def test_the_gait_step_needs_a_friction_between_one_and_one_and_a_fifth() -> None:
    fast = lambda mu: _plants(mu)[0]  # noqa: E731
    th, thd = fast(None).mid_stance(-1.1148)
    pinned = fast(None).step(th, thd, 0.375, 0.276114)
    lo, hi = 1.0, 1.2
    assert fast(lo).step(th, thd, 0.375, 0.276114).failure == Failure.SLIP
    ok = fast(hi).step(th, thd, 0.375, 0.276114)
    assert ok.ok and ok.next_speed == pinned.next_speed  # inside the cone the cone changes nothing
    for _ in range(20):  # the smallest friction it needs, by bisection: a sharp edge
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fast(mid).step(th, thd, 0.375, 0.276114).failure == Failure.SLIP else (lo, mid)
    assert hi - lo < 1e-6
    assert all(fast(hi * k).step(th, thd, 0.375, 0.276114).ok for k in (1.0, 1.5, 3.0))


def test_a_friction_out_of_range_is_one_line() -> None:
    with pytest.raises(ConfigError, match=r"simulation\.friction") as e:
        replace(ROBUST, **{"simulation.friction": 0.0})
    assert "\n" not in str(e.value)


def test_the_rigid_cone_on_mujoco_is_refused_naming_mujocos_own() -> None:
    mj = load_config("configs/robust-mujoco.yaml")
    with pytest.raises(ConfigError, match=r"simulation\.friction: 1; allowed: null .*mujoco\.friction"):
        replace(mj, **{"simulation.friction": 1.0})


def test_design_under_a_cone_takes_its_baselines_on_the_pinned_foot(tmp_path) -> None:
    # robust.yaml's own reference slips at friction 1.0; the search still runs (and says what it found)
    from deadbeat_cli.errors import UserError
    from deadbeat_cli.stages.design import design_stage

    cfg = replace(ROBUST, **{"simulation.friction": 1.0})
    with pytest.raises(UserError, match=r"design: no candidate of \d+ walks"):
        design_stage(cfg, tmp_path, speed=-1.1148, budget=933.0, points=4, refine=0)
