"""The deadbeat controller on synthetic maps (paper eqs. 12-15)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from deadbeat_cli.control.deadbeat import ControlBounds, analytic_controls, decide

BOUNDS = ControlBounds(foot_placement=(0.2, 0.6), push_off=(0.0, 1.0))
NOM = dict(nominal_foot_placement=0.375, nominal_push_off=0.18)


class AffineMap:
    """F = f(s) + g1(s) a + g2(s) p with a larger foot placement slowing the biped (g1 > 0)."""

    def f(self, s):  # nominal controls give F = 0.75 s - 0.27 - 0.05 s^2 (fixed point near -1.1)
        return 0.75 * s - 0.27 - 0.05 * s * s - self.g1(s) * 0.375 - self.g2(s) * 0.18

    def g1(self, s):
        return 1.4 + 0.2 * s

    def g2(self, s):
        return -0.8 + 0.1 * s

    def mean(self, s, a, p):
        return self.f(s) + self.g1(s) * a + self.g2(s) * p


class BentMap(AffineMap):
    """The affine map plus a smooth nonlinearity the analytic step does not know about."""

    def mean(self, s, a, p):
        return super().mean(s, a, p) + 0.05 * math.sin(6 * a) * s + 0.04 * p * p


@pytest.mark.parametrize("speed", [-0.9, -1.3])
def test_analytic_law_solves_affine_map_exactly(speed):
    m = AffineMap()
    ref = -1.09
    mode, a, p = analytic_controls(m, speed, ref, 0.375, 0.18)
    assert mode == ("foot_placement" if abs(speed) > abs(ref) else "push_off")
    assert m.mean(speed, a, p) == pytest.approx(ref, abs=1e-13)
    d = decide(m, speed, ref, bounds=BOUNDS, **NOM)
    assert d.iterations == 1 and d.converged and not d.saturated
    assert abs(d.predicted_next_speed - ref) < 1e-12
    # the one-sided rule: only one control moves off nominal
    assert (d.push_off == 0.18) if mode == "foot_placement" else (d.foot_placement == 0.375)


@pytest.mark.parametrize("refinement", ["fixed-gain", "secant"])
@pytest.mark.parametrize("speed", [-0.9, -1.0, -1.25, -1.3])
def test_refinement_converges_on_nonlinear_map(refinement, speed):
    m = BentMap()
    ref = -1.09
    d = decide(m, speed, ref, bounds=BOUNDS, refinement=refinement, tolerance=1e-3, **NOM)
    assert d.converged and not d.saturated and 1 <= d.iterations <= 15
    assert abs(m.mean(speed, d.foot_placement, d.push_off) - ref) < 1e-3
    # the analytic step alone would have missed by more than the tolerance
    assert abs(m.mean(speed, d.analytic_foot_placement, d.analytic_push_off) - ref) > 1e-3


def test_stepping_stone_mode_fixes_foot_placement():
    m = BentMap()
    for alpha in (0.38, 0.45, 0.57):
        d = decide(m, -1.09, -1.09, bounds=BOUNDS, fixed_foot_placement=alpha, **NOM)
        assert d.foot_placement == alpha and d.mode == "push_off" and d.converged


def test_unreachable_target_saturates():
    m = AffineMap()
    # far too slow to recover in one step even with the largest push-off
    d = decide(m, -0.2, -3.0, bounds=BOUNDS, **NOM)
    assert d.saturated and not d.converged and d.push_off == BOUNDS.push_off[1]
    # push-off never goes negative
    d = decide(m, -1.5, -0.1, bounds=BOUNDS, fixed_foot_placement=0.375, **NOM)
    assert d.saturated and d.push_off == 0.0


def test_iteration_cap_is_reported():
    m = BentMap()
    d = decide(m, -1.3, -1.09, bounds=BOUNDS, refinement="fixed-gain", gain=1e-4, max_iterations=3,
               **NOM)
    assert d.hit_iteration_cap and not d.converged and not d.saturated and d.iterations == 3


def test_too_small_a_gain_falls_back_instead_of_crawling():
    """Gain 1e-4 would need thousands of iterations: the controller sees it and brackets."""
    m = BentMap()
    d = decide(m, -1.3, -1.09, bounds=BOUNDS, refinement="fixed-gain", gain=1e-4, max_iterations=50,
               **NOM)
    assert d.fell_back and d.converged and d.iterations <= 15
    assert abs(m.mean(-1.3, d.foot_placement, d.push_off) - (-1.09)) < 1e-3


class SteepPushOffMap(AffineMap):
    """A light robot's map (model-notes): next speed falls 4.4 rad/s per unit push-off, so the
    paper's gain 0.5 gives a loop gain 2.2 and the fixed-gain iteration oscillates outward."""

    def g2(self, s):
        return -4.4

    def mean(self, s, a, p):
        return super().mean(s, a, p) + 0.3 * p * p


@pytest.mark.parametrize("speed", [-0.8, -0.9])
def test_fixed_gain_that_would_diverge_falls_back_and_converges(speed):
    m = SteepPushOffMap()
    ref = -1.0
    # the paper's rule alone: the error grows step after step
    a0 = 0.375
    errs = []
    _, _, u = analytic_controls(m, speed, ref, 0.375, 0.18)
    for _ in range(6):
        e = m.mean(speed, a0, u) - ref
        errs.append(abs(e))
        u = u - 0.5 * math.copysign(1.0, -4.4) * e
    assert errs[-1] > errs[1]  # diverges without the safeguard
    d = decide(m, speed, ref, bounds=BOUNDS, refinement="fixed-gain", gain=0.5, tolerance=1e-6, **NOM)
    assert d.mode == "push_off" and d.fell_back and d.converged and not d.saturated
    assert abs(m.mean(speed, d.foot_placement, d.push_off) - ref) < 1e-6
    assert d.iterations < 15


def test_paper_like_map_keeps_the_papers_iteration():
    """Where lambda |dF/du| < 2 the fixed gain contracts and the fallback never triggers."""
    m = BentMap()
    for speed in (-0.9, -1.0, -1.25, -1.3):
        d = decide(m, speed, -1.09, bounds=BOUNDS, refinement="fixed-gain", **NOM)
        assert d.converged and not d.fell_back


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_speed_refused(bad):
    with pytest.raises(ValueError, match="finite"):
        decide(AffineMap(), bad, -1.09, bounds=BOUNDS, **NOM)
    with pytest.raises(ValueError, match="finite"):
        decide(AffineMap(), -1.0, bad, bounds=BOUNDS, **NOM)


# ---- viability: only controls the valid-region classifier admits -------------------------------

class HalfPlane:
    """A synthetic classifier: steps are valid below a foot placement (and above a push-off)."""

    def __init__(self, max_foot_placement=1.0, min_push_off=-1.0):
        self.amax, self.pmin = max_foot_placement, min_push_off

    def probability(self, X):
        X = np.atleast_2d(X)
        return ((X[:, 1] <= self.amax) & (X[:, 2] >= self.pmin)).astype(float)


def test_viable_target_is_met_inside_the_valid_interval():
    m = AffineMap()
    d0 = decide(m, -1.3, -1.09, bounds=BOUNDS, **NOM)
    d = decide(m, -1.3, -1.09, bounds=BOUNDS, viability=HalfPlane(0.59), **NOM)
    assert d.converged and d.viable and d.valid_probability == 1.0
    assert d.foot_placement == pytest.approx(d0.foot_placement, abs=1e-9)


def test_target_beyond_the_valid_region_takes_the_closest_reachable_speed():
    """Too fast: the law wants a long step; the classifier forbids the last 0.05 rad of it."""
    m = AffineMap()
    free = decide(m, -1.3, -1.09, bounds=BOUNDS, **NOM)
    assert free.converged and free.mode == "foot_placement"
    limit = free.foot_placement - 0.05
    d = decide(m, -1.3, -1.09, bounds=BOUNDS, viability=HalfPlane(limit), **NOM)
    assert d.saturated and not d.converged and d.viable and d.valid_probability == 1.0
    # the last scanned control below the limit (scan spacing 0.4 / 40 rad)
    assert limit - 0.4 / 40 <= d.foot_placement <= limit
    # the closest next speed the valid interval can give (F rises with foot placement here)
    assert d.predicted_next_speed == pytest.approx(m.mean(-1.3, d.foot_placement, d.push_off))
    assert d.predicted_next_speed < -1.09


def test_no_valid_control_on_the_law_s_line_switches_to_the_other_control():
    """Too slow: the law would raise push-off, but push-off at nominal foot placement is all
    invalid here (push-off >= 1.5 is needed); the foot-placement line at nominal push-off is taken."""
    m = AffineMap()
    d = decide(m, -1.0, -1.09, bounds=BOUNDS, viability=HalfPlane(1.0, min_push_off=0.1), **NOM)
    assert d.mode == "push_off" and d.viable
    d = decide(m, -1.0, -1.09, bounds=BOUNDS, viability=HalfPlane(1.0, min_push_off=1.5), **NOM)
    assert not d.viable and d.saturated  # nothing valid anywhere searched
    blocked = HalfPlane(0.3, min_push_off=0.0)

    class NotThisLine(HalfPlane):
        def probability(self, X):  # invalid on the nominal foot placement line only
            X = np.atleast_2d(X)
            return (np.abs(X[:, 1] - 0.375) > 1e-12).astype(float) * blocked.probability(X)

    d = decide(m, -1.0, -1.09, bounds=BOUNDS, viability=NotThisLine(), **NOM)
    assert d.mode == "foot_placement" and d.viable and d.foot_placement <= 0.3


class Graded:
    """P(valid) 1 up to foot placement a1, 0.7 up to a2, 0 beyond."""

    def __init__(self, a1, a2):
        self.a1, self.a2 = a1, a2

    def probability(self, X):
        a = np.atleast_2d(X)[:, 1]
        return np.where(a <= self.a1, 1.0, np.where(a <= self.a2, 0.7, 0.0))


def test_looser_margin_only_where_the_strict_one_cannot_reach_the_target():
    m = AffineMap()
    free = decide(m, -1.3, -1.09, bounds=BOUNDS, **NOM)
    a_star = free.foot_placement
    # the target needs a P = 0.7 control: taken under the second margin, and it says so
    d = decide(m, -1.3, -1.09, bounds=BOUNDS, viability=Graded(a_star - 0.05, a_star + 0.05), **NOM)
    assert d.converged and not d.saturated and d.valid_probability == 0.7
    assert d.foot_placement == pytest.approx(a_star, abs=1e-9)
    # out of reach under both margins: the strict margin's closest reachable next speed (its
    # interval's end, found to the bisection's resolution), saturated: a safe step, not a gamble
    # (here the push-off line at nominal foot placement comes closer than the foot-placement line)
    d = decide(m, -1.3, -1.09, bounds=BOUNDS, viability=Graded(a_star - 0.1, a_star - 0.05), **NOM)
    assert d.saturated and d.valid_probability == 1.0
    end_of_law_line = m.mean(-1.3, a_star - 0.1, 0.18)
    assert abs(d.predicted_next_speed + 1.09) <= abs(end_of_law_line + 1.09)
    # a single strict margin never takes the P = 0.7 control
    d = decide(m, -1.3, -1.09, bounds=BOUNDS, viability=Graded(a_star - 0.05, a_star + 0.05),
               valid_probability=(0.9,), **NOM)
    assert d.saturated and d.valid_probability == 1.0


@pytest.mark.parametrize("rule, mode", [("measured", "foot_placement"), ("predicted", "push_off")])
def test_exact_controller_honours_the_one_sided_rule(rule, mode):
    """Holding -1.19 rad/s from -1.2: faster than the reference (measured: too fast), but the
    nominal step alone slows the biped below it (predicted: too slow). Through make_controller."""
    from deadbeat_cli.config import Config, replace
    from deadbeat_cli.learn.gp import Box
    from deadbeat_cli.scenarios.controllers import make_controller

    class BoxOnly:  # the exact controller takes only the box from the model
        box = Box(low=np.array([-1.5, 0.2, 0.0]), high=np.array([-0.7, 0.6, 1.0]))

    cfg = replace(Config(), **{"controller.kind": "exact", "controller.one_sided_rule": rule})
    d = make_controller(BoxOnly(), cfg)(-1.2, -1.19, None)
    assert d.mode == mode
    if rule == "predicted":  # push-off reaches it; the printed rule asks for a shorter step, which
        assert d.converged  # at this speed lies in the swing-too-short band (README, controller)
        assert d.predicted_next_speed == pytest.approx(-1.19, abs=1e-8)
