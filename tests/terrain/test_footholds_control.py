"""Controls for a known next foothold (issue 24, item 3): the landing geometry, the map sliced at the
foothold's height, and the closed loop that passes the height to the controller and the plant."""

from __future__ import annotations

import math

import numpy as np
import pytest

from deadbeat_cli.config import Config, load_config, replace
from deadbeat_cli.control.deadbeat import ControlBounds, decide
from deadbeat_cli.control.footholds import (
    AtHeight,
    ViabilityAtHeight,
    ask,
    at_height,
    foot_placement_for,
    step_length_for,
)
from deadbeat_cli.io.tables import read_columns_csv
from deadbeat_cli.scenarios.loop import closed_loop
from deadbeat_cli.scenarios.terrain import Course, foot_placements, rough, stairs
from deadbeat_cli.sim.build import build, simulated_plant
from tests.conftest import ROOT

ROBUST = ROOT / "configs" / "robust.yaml"


@pytest.mark.parametrize("dx, dh", [(0.733, 0.0), (0.6, 0.0), (0.75, 0.04), (0.7, -0.04), (0.8, 0.1)])
def test_straight_legs_land_on_the_chord(paper_cfg, dx, dh):
    """Paper's targets (upright torso, straight legs): the legs span the chord symmetrically about its
    normal, so alpha = asin(|chord| / 2L) + atan(dh / dx), derived by hand, not by the solver."""
    bp, _ = build(paper_cfg)
    L = bp.params.leg_length
    expected = math.asin(math.hypot(dx, dh) / (2 * L)) + math.atan2(dh, dx)
    assert foot_placement_for(bp, paper_cfg.control, dx, dh) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("dh", [0.0, -0.04, 0.02])
def test_the_simulated_step_lands_on_the_foothold(dh):
    """With robust.yaml's bent knees and leaning torso the chord formula no longer holds; the solved
    foot placement makes the simulator's own step land at the asked distance."""
    cfg = load_config(ROBUST)
    bp, _ = build(cfg)
    plant = simulated_plant(replace(cfg, **{"simulation.riser": 0.6}))
    th, thd = plant.mid_stance(-1.1148)
    dx = 0.84
    a = foot_placement_for(bp, cfg.control, dx, dh)
    assert abs(a - math.asin(dx / 2)) > 0.02  # the straight-leg answer would miss
    r = plant.step(th, thd, a, 0.3, dh=dh)
    assert r.ok
    assert r.step_length == pytest.approx(dx, abs=1e-6)
    assert step_length_for(bp, cfg.control, a, dh) == pytest.approx(dx, abs=1e-9)


def test_out_of_reach_footholds_are_refused(paper_cfg):
    bp, _ = build(paper_cfg)
    with pytest.raises(ValueError, match="out of reach"):
        foot_placement_for(bp, paper_cfg.control, 2.5, 0.0)
    with pytest.raises(ValueError, match="out of reach"):
        foot_placement_for(bp, paper_cfg.control, -0.1, 0.0)


class _AffineHeightMap:
    """An exactly affine map with a height drift: F = f(s) + g1 a + g2 p + h d(s)."""

    heights = True

    def f(self, s):
        return 0.2 + 0.9 * s

    def g1(self, s):
        return 1.5

    def g2(self, s):
        return -0.8

    def height_drift(self, s):
        return -3.0 + s

    def mean(self, s, a, p, h=0.0):
        return self.f(s) + self.g1(s) * a + self.g2(s) * p + h * self.height_drift(s)


def test_the_push_off_on_the_sliced_map_reaches_the_reference():
    """Eq. 13 on the map at height h: p = (ref - f(s) - h d(s) - g1 a) / g2 (solved by hand)."""
    m = _AffineHeightMap()
    s, ref, a, h = -1.0, -1.1, 0.4, 0.05
    sliced, viab = at_height(m, None, h)
    assert isinstance(sliced, AtHeight) and viab is None
    d = decide(sliced, s, ref, nominal_foot_placement=0.375, nominal_push_off=0.2,
               bounds=ControlBounds((0.2, 0.7), (0.0, 2.0)), fixed_foot_placement=a, tolerance=1e-12)
    expected = (ref - m.f(s) - h * m.height_drift(s) - m.g1(s) * a) / m.g2(s)
    assert d.push_off == pytest.approx(expected, abs=1e-9)
    assert m.mean(s, a, d.push_off, h) == pytest.approx(ref, abs=1e-9)
    # flat ground is the map itself
    assert at_height(m, "clf", 0.0) == (m, "clf")


def test_a_flat_map_refuses_a_height_and_the_classifier_sees_it():
    class Flat:
        heights = False
    with pytest.raises(ValueError, match="foothold-height input"):
        at_height(Flat(), None, 0.02)

    class Clf:
        def probability(self, X):
            return X[:, 3]
    v = ViabilityAtHeight(Clf(), 0.03)
    np.testing.assert_array_equal(v.probability(np.ones((2, 3))), [0.03, 0.03])


def test_ask_keeps_three_argument_controllers_on_flat_ground():
    calls = []

    def three(s, r, f):
        calls.append((s, r, f))
        return "d3"

    def four(s, r, f, h=0.0):
        calls.append((s, r, f, h))
        return "d4"
    assert ask(three, -1.0, -1.1, None, 0.0) == "d3"
    assert ask(four, -1.0, -1.1, 0.4, 0.02) == "d4"
    assert calls == [(-1.0, -1.1, None), (-1.0, -1.1, 0.4, 0.02)]


def test_the_loop_tells_the_controller_and_the_plant_the_height():
    """Look-ahead: the controller is told each step's height; blind: it is told 0, while the plant
    steps onto the same footholds either way (a 2 cm step down then up changes the next speeds)."""
    cfg = replace(load_config(ROBUST), **{"simulation.riser": 0.6, "controller.sections": None})
    plant = simulated_plant(cfg)
    seen = []

    def nominal(s, r, f, h=0.0):
        from types import SimpleNamespace
        seen.append(h)
        return SimpleNamespace(foot_placement=0.375, push_off=0.276114)

    heights = [-0.02, 0.02, 0.0]
    ahead = list(closed_loop(plant, nominal, -1.1148, [-1.1148] * 3, heights=heights))
    assert seen == heights and [st.height for st in ahead] == heights
    seen.clear()
    blind = list(closed_loop(plant, nominal, -1.1148, [-1.1148] * 3, heights=heights, lookahead=False))
    assert seen == [0.0, 0.0, 0.0]
    assert [st.result.next_speed for st in blind] == [st.result.next_speed for st in ahead]
    flat = list(closed_loop(plant, nominal, -1.1148, [-1.1148] * 3))
    assert ahead[0].result.next_speed < flat[0].result.next_speed - 0.02  # faster after stepping down


def test_courses():
    c = stairs(0.9, 0.05, 3)
    np.testing.assert_allclose(c.h, [0, 0.05, 0.1, 0.15, 0.1, 0.05, 0.0])
    np.testing.assert_allclose(c.dx, 0.9)
    np.testing.assert_allclose(c.dh, [0.05] * 3 + [-0.05] * 3)
    r1, r2 = rough(0.9, 0.02, 2000, 7), rough(0.9, 0.02, 2000, 7)
    np.testing.assert_array_equal(r1.h, r2.h)
    assert r1.h[0] == 0.0 and np.std(r1.dh) == pytest.approx(0.02, rel=0.05)
    np.testing.assert_array_equal(r1.footholds[:, 1], r1.h)
    with pytest.raises(ValueError, match="at least two footholds"):
        Course(np.array([0.0]), np.array([0.0]))


def test_course_foot_placements_name_the_step(paper_cfg):
    bp, _ = build(paper_cfg)
    c = Course(np.array([0.0, 0.73, 3.5]), np.zeros(3))
    with pytest.raises(ValueError, match="step 2: a foothold"):
        foot_placements(bp, paper_cfg.control, c)
    flat = Course(np.array([0.0, 0.7, 1.45]), np.zeros(3))
    np.testing.assert_allclose(foot_placements(bp, paper_cfg.control, flat),
                               np.arcsin(np.array([0.7, 0.75]) / 2), atol=1e-12)


def test_read_columns_csv(tmp_path):
    p = tmp_path / "s.csv"
    p.write_text("x,h\n0,0\n0.9,0.02\n")
    assert read_columns_csv(p, ["x"], optional=["h", "z"]) == {"x": [0.0, 0.9], "h": [0.0, 0.02]}
    p.write_text("x\n0\n0.9\n")
    assert read_columns_csv(p, ["x"], optional=["h"]) == {"x": [0.0, 0.9]}
    p.write_text("x,h\n0,0\n0.9,up\n")
    with pytest.raises(ValueError, match="line 3: h='up' is not a number"):
        read_columns_csv(p, ["x"], optional=["h"])
    p.write_text("x,h\n0,0\n0.9,nan\n")
    with pytest.raises(ValueError, match="line 3: h='nan' is not a number"):
        read_columns_csv(p, ["x"], optional=["h"])


def test_riser_config_key():
    from deadbeat_cli.config import ConfigError
    from deadbeat_cli.sim.step import StepSettings
    assert StepSettings.from_config(Config()).riser == pytest.approx(math.sin(0.375))
    assert StepSettings.from_config(replace(Config(), **{"simulation.riser": 0.6})).riser == 0.6
    with pytest.raises(ConfigError, match="simulation.riser"):
        replace(Config(), **{"simulation.riser": -0.1})
