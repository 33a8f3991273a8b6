"""The section policy (scenarios/sections.py) on a section map fitted from a small sample
(learn/sections.py): undisturbed it keeps the plan; after an early forward push that makes the
mid-stance plan's swing too short it re-plans a larger foot placement that lands the step, near the
reference speed."""

from __future__ import annotations

import numpy as np
import pytest

from deadbeat_cli.scenarios.loop import closed_loop
from deadbeat_cli.scenarios.sections import WithSections, fit_section_policy
from deadbeat_cli.sim.build import build
from deadbeat_cli.sim.fast import CompiledPlant
from deadbeat_cli.sim.step import Failure

GAIT = -1.1148
LOW, HIGH = np.array([-1.5, 0.2, 0.0]), np.array([-0.7, 0.6, 1.0])


@pytest.fixture(scope="module")
def setup(paper_cfg):
    plant = CompiledPlant.of(*build(paper_cfg))
    policy = fit_section_policy(plant, (0.075,), LOW, HIGH, samples=1500, seed=2)
    return plant, policy


def test_section_map_fits_its_held_out_steps(setup) -> None:
    _, policy = setup
    sc = policy.maps[0.075].scores
    assert sc["within_2pct"] >= 0.95, sc


def test_undisturbed_step_keeps_the_plan(setup) -> None:
    plant, policy = setup
    th, thd = plant.mid_stance(GAIT)
    asked = []

    def pol(s):
        out = policy(s, GAIT)
        asked.append(out)
        return out

    plain = plant.step(th, thd, 0.375, 0.18)
    r = plant.step(th, thd, 0.375, 0.18, sections=policy.sections, policy=pol)
    assert asked == [None] and r.next_speed == plain.next_speed


def test_early_forward_push_saved_by_a_re_planned_foot_placement(setup) -> None:
    plant, policy = setup
    th, thd = plant.mid_stance(GAIT)
    push = np.array([16.0, 0.5, 0.05])
    assert plant.step(th, thd, 0.375, 0.18, push=push).failure == Failure.SWING_TOO_SHORT
    chosen = []

    def pol(s):
        out = policy(s, GAIT)
        chosen.append(out)
        return out

    r = plant.step(th, thd, 0.375, 0.18, push=push, sections=policy.sections, policy=pol)
    assert chosen[0] is not None and chosen[0][0] > 0.375
    assert r.ok and abs(r.next_speed - GAIT) < 0.02 * abs(GAIT)


def test_closed_loop_passes_the_section_policy(setup) -> None:
    """A controller with a section policy walks through a push that fells the same controller
    without it (the loop hands the policy to the plant's step)."""
    plant, policy = setup

    def nominal(speed, ref, fixed=None):
        from types import SimpleNamespace
        return SimpleNamespace(foot_placement=0.375, push_off=0.18)

    pushes = np.array([[16.0, 0.5, 0.05], [0.0, 0.5, 0.0]])
    plain = list(closed_loop(plant, nominal, GAIT, [GAIT, GAIT], pushes=pushes))
    with_sec = list(closed_loop(plant, WithSections(nominal, policy), GAIT, [GAIT, GAIT], pushes=pushes))
    assert not plain[-1].ok and len(plain) == 1
    assert len(with_sec) == 2 and all(s.ok for s in with_sec)


def test_lazy_choice_equals_the_whole_grid(setup) -> None:
    """Evaluating the candidates nearest the plan first and stopping at the first that passes
    chooses what the whole grid chooses, at states pushed forward and backward at the section."""
    import dataclasses

    from deadbeat_cli.sim.sections import SectionState

    plant, policy = setup
    whole = dataclasses.replace(policy, lazy=False)
    rng = np.random.default_rng(7)
    n = 60
    speeds = rng.uniform(-1.3, -0.9, n)
    alphas = rng.uniform(0.3, 0.45, n)
    pushes = np.c_[rng.uniform(-30.0, 30.0, n), np.full(n, 0.5), rng.uniform(0.0, 0.07, n)]
    sec = plant.section_states(np.c_[speeds, alphas], 0.075, pushes)
    replanned = 0
    for k in range(n):
        if not np.all(np.isfinite(sec[k, :10])):
            continue
        th, thd = plant.mid_stance(float(speeds[k]))
        s = SectionState(0, 0.075, sec[k, :5], sec[k, 5:10], float(alphas[k]), 0.18, False, th, thd)
        for ref in (GAIT, -1.0):
            got, want = policy(s, ref), whole(s, ref)
            assert (got is None) == (want is None)
            if got is not None:  # the same candidate; its push-off to rounding (fewer rows summed)
                assert got[0] == want[0] and got[1] == pytest.approx(want[1], abs=1e-9)
            replanned += got is not None
    assert replanned >= 20  # the comparison saw re-plans, not only kept plans


def test_compiled_map_equals_the_section_map(setup) -> None:
    """The kernel's map (``section_kernel.map_speed``) is ``SectionMap.predict``, and a re-planned
    choice passes the classifier's first margin and reaches the reference on ``predict``."""
    from deadbeat_cli.scenarios.section_kernel import map_speed
    from deadbeat_cli.sim.sections import SectionState

    plant, policy = setup
    m = policy.maps[0.075]
    rng = np.random.default_rng(3)
    X = m.box.low + rng.random((200, 5)) * (m.box.high - m.box.low)
    got = map_speed(*policy._fast[0.075].params[:8], X)
    np.testing.assert_allclose(got, m.predict(X), rtol=0, atol=1e-9)  # d2 expanded there
    th, thd = plant.mid_stance(GAIT)
    sec = plant.section_states(np.array([[GAIT, 0.375]]), 0.075, np.array([[16.0, 0.5, 0.05]]))[0]
    s = SectionState(0, 0.075, sec[:5], sec[5:10], 0.375, 0.18, False, th, thd)
    a, p = policy(s, GAIT)
    x = np.array([[0.375, sec[1], sec[6], a, p]])
    assert m.classifier.probability(x)[0] >= policy.valid_probability[0]
    assert abs(m.predict(x)[0] - GAIT) < 2 * policy.speed_tolerance


def test_under_computed_torque_an_undisturbed_step_after_a_pushed_one_keeps_the_plan(paper_cfg) -> None:
    # a push late in a step leaves tracking errors at the next mid-stance (off the 1-D map's
    # section, which UndisturbedSection is fitted on); the undisturbed state at the section is then
    # the model's own integration from the actual start, and an unpushed step keeps its plan
    from deadbeat_cli.config import replace

    plant = CompiledPlant.of(*build(replace(paper_cfg, **{"control.tracking": "computed-torque"})))
    policy = fit_section_policy(plant, (0.05,), LOW, HIGH, samples=400, seed=2)
    th, thd = plant.mid_stance(GAIT)
    pushed = plant.step(th, thd, 0.375, 0.18, push=np.array([-8.0, 0.5, 0.55]))
    assert pushed.ok and np.abs(pushed.thd[[0, 2, 3, 4]]).max() > 1e-3  # off the 1-D section
    s0 = float(pushed.thd[1])
    _, rate_1d = policy.undisturbed[0.05](s0, 0.375)
    asked = []

    def pol(s):
        asked.append((s.thd[1], policy(s, GAIT)))
        return asked[-1][1]

    plain = plant.step(pushed.th, pushed.thd, 0.375, 0.18)
    r = plant.step(pushed.th, pushed.thd, 0.375, 0.18, sections=policy.sections, policy=pol)
    assert plain.ok and [a for _, a in asked] == [None] and r.next_speed == plain.next_speed
    # the 1-D fit alone would have called this step disturbed
    assert abs(asked[0][0] - rate_1d) > policy.tolerance


def test_a_step_that_starts_with_a_controlled_joint_moving_keeps_its_plan(setup) -> None:
    """The maps are sampled from the 1-D map's mid-stance states (the controlled joints at rest);
    a step that starts with one moving faster than ``start_tolerance`` (computed torque after a
    push) keeps its plan even where the same push from rest is re-planned."""
    from deadbeat_cli.model.chain import FIVE_LINK

    plant, policy = setup
    th, thd = plant.mid_stance(GAIT)
    push = np.array([16.0, 0.5, 0.05])
    j = FIVE_LINK.controlled[1]
    for rate, replanned in ((0.5 * policy.start_tolerance, True), (5 * policy.start_tolerance, False)):
        moving = thd.copy()
        moving[j] = rate
        chosen = []

        def pol(s, chosen=chosen):
            out = policy(s, GAIT)
            chosen.append(out)
            return out

        plant.step(th, moving, 0.375, 0.18, push=push, sections=policy.sections, policy=pol)
        assert (chosen[0] is not None) == replanned
