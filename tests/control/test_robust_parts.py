"""The robust controller's parts (issue 22): the Kalman filter on the 1-D map, the max-margin member
of the deadbeat family, the two-step plan, their config fields and the fit's margin model."""

from __future__ import annotations

import math
import types

import numpy as np
import pytest

from deadbeat_cli.config import config_from_dict, load_config, replace
from deadbeat_cli.control import filter as kalman
from deadbeat_cli.control.deadbeat import ControlBounds, decide
from deadbeat_cli.control.maxmargin import decide_max_margin, solve_family
from deadbeat_cli.control.twostep import two_step
from deadbeat_cli.errors import ConfigError
from deadbeat_cli.learn.gp import Box
from deadbeat_cli.learn.viability import MarginModel
from deadbeat_cli.scenarios.controllers import FilteredController, make_controller
from tests.conftest import PAPER_YAML, run_cli

BOUNDS = ControlBounds(foot_placement=(0.2, 0.6), push_off=(0.0, 1.0))
NOM = dict(nominal_foot_placement=0.375, nominal_push_off=0.18)


class AffineMap:
    """F = f(s) + g1(s) a + g2(s) p, a larger foot placement slowing the biped (g1 > 0)."""

    def f(self, s):
        return 0.75 * s - 0.27 - 0.05 * s * s - self.g1(s) * 0.375 - self.g2(s) * 0.18

    def g1(self, s):
        return 1.4 + 0.2 * s

    def g2(self, s):
        return -0.8 + 0.1 * s

    def mean(self, s, a, p):
        return self.f(s) + self.g1(s) * a + self.g2(s) * p


def batch(m):
    return lambda X: np.array([m.mean(*x) for x in np.atleast_2d(X)])


# ---------------------------------------------------------------------------- Kalman filter
def test_gain_and_update_are_the_closed_form():
    prior = kalman.Estimate(-1.0, 0.04)
    post = kalman.update(prior, -1.2, 0.1)
    k = 0.04 / (0.04 + 0.01)
    assert kalman.gain(0.04, 0.01) == pytest.approx(k)
    assert post.mean == pytest.approx(-1.0 + k * (-1.2 + 1.0))
    assert post.variance == pytest.approx((1 - k) * 0.04)
    # no prior, or a perfect sensor: the measurement
    first = kalman.update(None, -1.2, 0.1)
    assert first.mean == -1.2 and first.variance == pytest.approx(0.01)
    assert kalman.update(prior, -1.2, 0.0).mean == -1.2


def test_linear_gaussian_filter_reaches_the_riccati_steady_state():
    """s' = A s + b + w, z = s + v: the filter's gain converges to the algebraic Riccati solution."""
    A, Q, R = 0.75, 0.05 ** 2, 0.2 ** 2
    c = R - A * A * R - Q
    p_minus = (-c + math.sqrt(c * c + 4 * Q * R)) / 2  # P- = A^2 P- R / (P- + R) + Q
    k_inf = p_minus / (p_minus + R)
    est = kalman.update(None, -1.1, math.sqrt(R))
    for _ in range(60):
        prior = kalman.predict(est, A * est.mean - 0.27, A, 0.0, math.sqrt(Q))
        k = kalman.gain(prior.variance, R)
        est = kalman.update(prior, -1.1, math.sqrt(R))
    assert k == pytest.approx(k_inf, rel=1e-9)
    assert prior.variance == pytest.approx(p_minus, rel=1e-9)


def test_filtered_controller_decides_on_the_fused_speed():
    m = AffineMap()
    inner_seen = []

    def inner(s, ref, fixed=None):
        inner_seen.append(s)
        return decide(m, s, ref, bounds=BOUNDS, **NOM)

    fc = FilteredController(inner, m, sensor_noise=0.2, process_noise=0.05)
    ref = -1.09
    d0 = fc(-1.0, ref)
    assert inner_seen[-1] == -1.0 and d0.estimated_speed == -1.0  # first step: the measurement
    # the prediction from the first step, fused with a noisy second measurement
    slope = (m.mean(-1.0 + 1e-4, d0.foot_placement, d0.push_off)
             - m.mean(-1.0 - 1e-4, d0.foot_placement, d0.push_off)) / 2e-4
    p_minus = slope ** 2 * 0.04 + 0.05 ** 2  # no GP: no model variance
    pred = m.mean(-1.0, d0.foot_placement, d0.push_off)
    d1 = fc(-1.4, ref)
    k = p_minus / (p_minus + 0.04)
    assert d1.estimated_speed == pytest.approx(pred + k * (-1.4 - pred), rel=1e-6)
    assert inner_seen[-1] == pytest.approx(d1.estimated_speed)
    fc.reset()
    assert fc(-1.4, ref).estimated_speed == -1.4


# ---------------------------------------------------------------------------- max-margin
class Margins:
    """A margin score that grows toward a foot placement of 0.5."""

    def score(self, X):
        return 1.0 - 20 * (np.asarray(X)[:, 1] - 0.5) ** 2


@pytest.mark.parametrize("speed", [-0.95, -1.09, -1.25])
def test_max_margin_picks_a_safer_member_that_still_reaches_the_target(speed):
    m = AffineMap()
    ref = -1.09
    one = decide(m, speed, ref, bounds=BOUNDS, **NOM)
    mm = decide_max_margin(m, batch(m), Margins(), speed, ref, bounds=BOUNDS, **NOM)
    score = Margins().score
    assert mm.mode == "max-margin" and mm.converged
    assert abs(m.mean(speed, mm.foot_placement, mm.push_off) - ref) < 1e-3
    assert score(np.array([[speed, mm.foot_placement, mm.push_off]]))[0] > \
        score(np.array([[speed, one.foot_placement, one.push_off]]))[0]
    assert abs(mm.foot_placement - 0.5) <= 0.4 / 20 / 2 + 1e-9  # the family's nearest scan point


def test_family_solves_the_push_off_at_each_foot_placement():
    m = AffineMap()
    a = np.linspace(0.2, 0.6, 9)
    p, y, ok, _ = solve_family(batch(m), -1.2, -1.09, a, (0.0, 1.0), m.f(-1.2), m.g1(-1.2), m.g2(-1.2),
                               1e-9)
    assert np.allclose(y[ok], -1.09) and ok.sum() >= 5
    assert np.all((p[ok] >= 0) & (p[ok] <= 1))


def test_max_margin_keeps_a_fixed_foot_placement():
    m = AffineMap()
    d = decide_max_margin(m, batch(m), Margins(), -1.0, -1.09, bounds=BOUNDS, fixed_foot_placement=0.45,
                          **NOM)
    assert d.foot_placement == 0.45 and d.mode == "push_off"


# ---------------------------------------------------------------------------- two steps
def test_two_step_reaches_a_far_reference_where_one_step_saturates():
    m = AffineMap()
    narrow = ControlBounds(foot_placement=(0.2, 0.5), push_off=(0.0, 1.0))
    start, ref = -1.25, -1.09

    def dec(s, r):
        return decide(m, s, r, bounds=narrow, **NOM)

    one = dec(start, ref)
    assert one.saturated and abs(one.predicted_next_speed - ref) > 0.04
    first = two_step(dec, start, ref)
    assert math.isfinite(first.intermediate_target) and first.converged
    s1 = m.mean(start, first.foot_placement, first.push_off)
    second = two_step(dec, s1, ref)
    assert math.isnan(second.intermediate_target) and second.converged
    assert abs(m.mean(s1, second.foot_placement, second.push_off) - ref) < 1e-3


def test_two_step_leaves_a_reachable_target_alone():
    m = AffineMap()

    def dec(s, r):
        return decide(m, s, r, bounds=BOUNDS, **NOM)

    one, two = dec(-1.2, -1.09), two_step(dec, -1.2, -1.09)
    assert (two.foot_placement, two.push_off, two.mode) == (one.foot_placement, one.push_off, one.mode)
    assert math.isnan(two.intermediate_target)


# ---------------------------------------------------------------------------- the margin model
def test_margin_model_means_are_the_gp_posterior_mean():
    rng = np.random.default_rng(0)
    box = Box(np.array([-1.5, 0.2, 0.0]), np.array([-0.7, 0.6, 1.0]))
    X = box.low + rng.random((60, 3)) * (box.high - box.low)
    M = np.column_stack([X[:, 1] - 0.35 + 0.1 * X[:, 0] + 1.1, 200 * X[:, 2] - 30 * X[:, 0]])
    M[:5, 1] = np.nan  # steps that ended before the second margin
    mm = MarginModel(box, fit_rows=40).fit(X, M)
    Xt = box.low + rng.random((7, 3)) * (box.high - box.low)
    truth = np.column_stack([Xt[:, 1] - 0.35 + 0.1 * Xt[:, 0] + 1.1, 200 * Xt[:, 2] - 30 * Xt[:, 0]])
    assert np.allclose(mm.means(Xt), truth, atol=0.05 * np.abs(truth).max())
    assert np.allclose(mm.score(Xt), np.min(mm.means(Xt) / np.asarray(mm.scale_), axis=1))


# ---------------------------------------------------------------------------- config
@pytest.mark.parametrize("section, key, value", [
    ("controller", "filter", "ukf"), ("controller", "sensor_noise", -0.1),
    ("controller", "process_noise", "a lot"), ("controller", "choose", "safest"),
    ("controller", "two_step", "maybe"), ("robustness", "robust_filter", "median"),
    ("robustness", "robust_choose", 3), ("robustness", "controllers", ["deadbeat", "robust2"]),
])
def test_bad_values_are_one_line_config_errors(section, key, value):
    with pytest.raises(ConfigError) as e:
        config_from_dict({section: {key: value}})
    assert f"{section}.{key}" in str(e.value) and "\n" not in str(e.value)


def test_cli_bad_filter_exits_2_in_one_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("controller: {filter: ukf}\n")
    r = run_cli("gait", "--config", str(bad), "--out", str(tmp_path), timeout=120)
    lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and "controller.filter" in lines[0]


def test_max_margin_without_a_margin_model_is_a_config_error():
    cfg = replace(load_config(PAPER_YAML), **{"controller.choose": "max-margin"})
    model = types.SimpleNamespace(margin_model=None)
    with pytest.raises(ConfigError, match="controller.choose"):
        make_controller(model, cfg)


def test_paper_config_keeps_the_parts_off():
    c = load_config(PAPER_YAML).controller
    assert (c.filter, c.choose, c.two_step) == ("none", "one-sided", False)


def test_max_margin_without_readable_margins_chooses_by_the_classifier(small_model):
    """Where a plant's margins are unreadable (MuJoCo), max-margin scores the family by the
    valid-region classifier's decision value: the chosen member still reaches the target on the
    map and lies at least as deep inside the learnt valid region as the one-sided law's."""
    from deadbeat_cli.io.modelfile import load_step_map
    from deadbeat_cli.learn.viability import ClassifierMargin

    model, payload = load_step_map(small_model / "model.joblib")
    model.margin_model = None
    clf = payload["valid_classifier"]
    cfg = load_config(PAPER_YAML)  # (the small model's: the paper's, fitted with one restart)
    safest = make_controller(model, replace(cfg, **{"controller.choose": "max-margin"}), clf)
    one_sided = make_controller(model, cfg, clf)
    score = ClassifierMargin(clf).score
    gains = []
    for speed in (-1.0, -1.1, -1.2):
        d, o = safest(speed, -1.1148), one_sided(speed, -1.1148)
        assert d.mode == "max-margin"
        assert abs(model.mean(speed, d.foot_placement, d.push_off) - (-1.1148)) < 2e-3
        gains.append(score(np.array([[speed, d.foot_placement, d.push_off]]))[0]
                     - score(np.array([[speed, o.foot_placement, o.push_off]]))[0])
    assert min(gains) >= -1e-9 and max(gains) > 0.1, gains
