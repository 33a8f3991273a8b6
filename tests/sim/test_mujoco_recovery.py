"""The recovery after the foot-strike inside MuJoCo's compiled loop (issue 30): the sections read the
controller's state without touching the step, a forced recovery saves a step a backward push fells,
the loop's decision is the compiled plant's rule (``sim.recovery``) on the state it read, and the
rule is the logistic maps' (``learn.rescue.Logistic``)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

from deadbeat_cli.config import load_config, replace  # noqa: E402
from deadbeat_cli.control.reference import phase_b_target  # noqa: E402
from deadbeat_cli.learn.rescue import (  # noqa: E402
    Logistic,
    RescueMap,
    SeeSection,
    TakeRecovery,
    fit_logistic,
)
from deadbeat_cli.scenarios.rescue import RescuePolicy, rescue_legs  # noqa: E402
from deadbeat_cli.sim.build import simulated_plant  # noqa: E402
from deadbeat_cli.sim.recovery import probability, recovery_choice  # noqa: E402
from deadbeat_cli.sim.step import Failure  # noqa: E402
from tests.conftest import ROOT  # noqa: E402

CFG = load_config(ROOT / "configs" / "robust-mujoco.yaml")
GAIT = (-1.0866, 0.375, 0.276114)


@pytest.fixture(scope="module")
def plant():
    return simulated_plant(CFG)


@pytest.fixture(scope="module")
def legs():
    return rescue_legs(CFG.controller.rescue, phase_b_target(CFG.control))


def test_sections_that_only_look_leave_the_step_bit_for_bit_and_see_the_state_there(plant) -> None:
    th, thd = plant.mid_stance(GAIT[0])
    plain = plant.step(th, thd, *GAIT[1:], dense=True, samples_per_phase=100_000)
    look = SeeSection()
    seen = plant.step(th, thd, *GAIT[1:], b_sections=(0.02, 0.05), b_policy=look)
    assert np.array_equal(plain.thd, seen.thd) and len(look.seen) == 2
    tr = plain.trajectory
    for t, x in zip((0.02, 0.05), look.seen, strict=True):
        # the first control tick at or after the section: the recorded row of that timestep
        after = np.flatnonzero((tr.phase == 1) & (tr.t >= plain.swing_time + t - 1e-12))[0]
        np.testing.assert_allclose(x, np.r_[tr.th[after], tr.thd[after]], atol=1e-12)


def test_a_forced_recovery_saves_a_step_a_backward_push_fells(plant, legs) -> None:
    th, thd = plant.mid_stance(GAIT[0])
    push = np.array([-40.0, 0.5, 0.42])
    assert plant.step(th, thd, *GAIT[1:], push=push).failure == Failure.FELL_BACKWARD
    saved = plant.step(th, thd, *GAIT[1:], push=push, b_sections=(0.02,), b_policy=TakeRecovery(legs))
    assert saved.ok and saved.next_speed < -0.5
    # the recovery moves the legs to its posture: the next mid-stance holds it
    np.testing.assert_allclose(saved.th[[0, 2, 3, 4]], CFG.controller.rescue.posture, atol=0.02)


def _maps(seed: int) -> RescueMap:
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(400, 10)) * 0.3
    keep = x[:, 1] + 0.2 * x[:, 6] ** 2 > 0.1
    rescue = x[:, 6] < 0.2
    return RescueMap(0.02, fit_logistic(x, keep), fit_logistic(x, rescue), (1.0, 1.0))


def test_the_compiled_rule_is_the_logistic_maps() -> None:
    m = _maps(1)
    rng = np.random.default_rng(2)
    for _ in range(200):
        x = rng.normal(size=10) * 0.4
        for lg in (m.keep, m.rescue, Logistic(np.zeros(10), np.ones(10), np.zeros(0), 1.0)):
            assert probability(lg.row(), x) == pytest.approx(lg.probability(x), rel=1e-12, abs=1e-300)
        out = np.empty(3)
        table = np.array([[m.keep.row(), m.rescue.row()]])
        recovery_choice(table, 0, x, out)
        pk, pr = m.keep.probability(x), m.rescue.probability(x)
        assert bool(out[0]) == (pk < 0.5 and pr > pk)


def test_the_loop_decides_with_the_policys_rule_on_the_state_it_read(plant, legs) -> None:
    """A kept map that says "falls" where the stance leg turns slower than halfway between the
    pushed and the undisturbed step's rate there, a recovery map that says "saved": MuJoCo's loop
    takes the recovery on the pushed step only, at the kept map's P(ok) of the state it read."""
    th, thd = plant.mid_stance(GAIT[0])
    push = np.array([-25.0, 0.5, 0.36])  # just after the strike (0.335 s), before the section
    states = []
    for p in (push, None):
        look = SeeSection()
        plant.step(th, thd, *GAIT[1:], push=p, b_sections=(0.12,), b_policy=look)
        states.append(look.seen[0])
    c = 0.5 * (states[0][6] + states[1][6])  # th1dot at the section: the pushed one is slower
    w = np.zeros(66)
    w[0], w[7] = 50.0 * c, -50.0
    keep = Logistic(np.zeros(10), np.ones(10), w)
    saved = Logistic(np.zeros(10), np.ones(10), np.zeros(0), 1.0)
    policy = RescuePolicy({0.12: RescueMap(0.12, keep, saved, (1.0, 1.0))}, legs, keep_log=True)
    for p, x, taken in ((push, states[0], True), (None, states[1], False)):
        policy.log.clear()
        plant.step(th, thd, *GAIT[1:], push=p, b_sections=policy.sections, b_policy=policy)
        (d,) = policy.log
        assert d.rescued == taken
        assert d.keep == pytest.approx(keep.probability(x), rel=1e-9)
    with pytest.raises(TypeError, match="b_policy"):
        plant.step(th, thd, *GAIT[1:], b_sections=(0.02,), b_policy=lambda s: legs)


def test_the_recovery_is_sampled_and_taken_on_mujoco() -> None:
    on = replace(CFG, **{"controller.rescue.sections": [0.02, 0.04]})
    assert on.controller.rescue.sections == (0.02, 0.04)


def test_the_recovery_maps_are_sampled_on_mujoco(plant, legs) -> None:
    """``learn.rescue.sample_rescue`` on MuJoCo: the states MuJoCo's loop recorded at the section, and
    both labels, as one MuJoCo step each looking and one taking the recovery give them."""
    from deadbeat_cli.learn.rescue import PUSH_RANGE, STALL, sample_rescue

    low, high = np.array([-1.3, 0.3, 0.2]), np.array([-0.9, 0.45, 0.35])
    X, keep, rescue = sample_rescue(plant, 0.05, 12, low, high, legs, seed=4)
    assert len(X) >= 6 and X.shape[1] == 10
    rng = np.random.default_rng(4)
    rows = rng.uniform(low, high, (12, 3))
    pushes = np.column_stack([rng.uniform(*PUSH_RANGE, 12), np.full(12, 0.5), rng.uniform(0.0, 0.35, 12)])
    k = 0
    for (s, a, p), push in zip(rows, pushes, strict=True):
        look = SeeSection()
        kept = plant.step(*plant.mid_stance(s), a, p, push=push, b_sections=(0.05,), b_policy=look)
        if not look.seen:
            continue
        taken = plant.step(*plant.mid_stance(s), a, p, push=push, b_sections=(0.05,),
                           b_policy=TakeRecovery(legs))
        np.testing.assert_array_equal(X[k], look.seen[0])
        assert keep[k] == (kept.ok and kept.next_speed < -STALL)
        assert rescue[k] == (taken.ok and taken.next_speed < -STALL)
        k += 1
    assert k == len(X)
