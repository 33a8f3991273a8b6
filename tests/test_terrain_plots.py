"""Uneven-ground plots: the staircase profile, the animation on footholds, the terrain figure."""

from __future__ import annotations

import dataclasses
import math

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.collections import PolyCollection
from PIL import Image

from deadbeat_cli.model.kinematics import Biped
from deadbeat_cli.model.params import BipedParams
from deadbeat_cli.plots import gait
from deadbeat_cli.plots.gait import _segments, animate_steps, ground_profile
from deadbeat_cli.plots.scenarios import plot_terrain
from deadbeat_cli.scenarios.runner import ScenarioResult, StepRecord
from deadbeat_cli.sim.step import Trajectory

BP = Biped.from_params(BipedParams())
COURSE = np.array([[0.0, 0.0], [0.7, 0.05], [1.5, -0.02]])


def _traj(length: float, n: int = 41) -> Trajectory:
    """A tiny synthetic step: 0.4 s, foot-strike half-way, stance foot moves by ``length``."""
    t = np.linspace(0.0, 0.4, n)
    phase = (t >= 0.2).astype(int)
    th = np.tile([0.05, 0.1, -0.1, 0.0, -0.2], (n, 1)) + np.outer(t, [0.0, -0.5, 0.5, 0.0, 0.0])
    return Trajectory(t=t, th=th, thd=np.zeros((n, 5)), torque=np.zeros((n, 4)), phase=phase,
                      stance_x=np.where(phase == 1, length, 0.0))


@pytest.fixture
def figures(monkeypatch):
    """The figures the plot functions close, kept open for inspection (closed afterwards)."""
    kept: list = []
    monkeypatch.setattr(gait.plt, "close", kept.append)
    yield kept
    monkeypatch.undo()
    for fig in kept:
        plt.close(fig)


def test_ground_profile_is_the_staircase():
    xs, ys = ground_profile(COURSE, riser=0.3, before=1.0, after=1.0)
    want = [(-1.0, 0.0), (0.3, 0.0), (0.3, 0.05), (1.0, 0.05), (1.0, -0.02), (2.5, -0.02)]
    np.testing.assert_allclose(np.column_stack([xs, ys]), want)
    xs, ys = ground_profile(COURSE[:1], riser=0.3, before=0.5, after=2.0)
    np.testing.assert_allclose(np.column_stack([xs, ys]), [(-0.5, 0.0), (2.0, 0.0)])


def test_segments_stance_y_lifts_the_whole_figure():
    th = np.array([0.05, 0.1, -0.1, 0.0, -0.2])
    flat, up = _segments(BP, 0.4, th), _segments(BP, 0.4, th, stance_y=0.07)
    np.testing.assert_allclose(up["stance"][0], [0.4, 0.07])
    for name in flat:
        np.testing.assert_allclose(up[name] - flat[name], np.tile([0.0, 0.07], (len(flat[name]), 1)))


def test_animate_on_footholds(tmp_path, figures):
    out = animate_steps(BP, [_traj(0.7), _traj(0.8)], tmp_path / "walk.gif", fps=20,
                        footholds=COURSE, riser=0.3)
    assert out[0].exists()
    with Image.open(out[0]) as im:
        assert im.n_frames == 16
    (ax,) = figures[0].axes
    xs, ys = ground_profile(COURSE, 0.3)
    assert any(np.allclose(ln.get_xydata(), np.column_stack([xs, ys])) for ln in ax.lines)
    assert any(isinstance(c, PolyCollection) for c in ax.collections)  # the ground's fill
    np.testing.assert_allclose(ax.get_ylim(), (-0.12, 2.15))
    # the last frame is in phase B of the last step: stance foot on the last foothold
    stance = ax.lines[-3].get_xydata()  # _draw's artists: stance, swing, torso
    np.testing.assert_allclose(stance[0], [1.5, -0.02])


def test_animate_without_footholds_is_flat(tmp_path, figures):
    out = animate_steps(BP, [_traj(0.7)], tmp_path / "flat.gif", fps=20)
    assert out[0].exists()
    (ax,) = figures[0].axes
    assert not ax.collections
    assert any(np.allclose(ln.get_ydata(), 0.0) and ln.get_xdata()[0] == 0 for ln in ax.lines)
    np.testing.assert_allclose(ax.get_ylim(), (-0.1, 2.1))
    np.testing.assert_allclose(ax.lines[-3].get_xydata()[0], [0.7, 0.0])


def test_plot_terrain_writes_png(tmp_path):
    base = StepRecord(step=1, measured_speed=0.5, reference=0.5, foot_placement=0.375,
                      push_off=0.18, iterations=2, predicted_next_speed=0.5,
                      simulated_next_speed=0.51, error=0.01, saturated=False, status="ok",
                      mode="deadbeat", microseconds=10.0, peak_torque=40.0,
                      foothold_height=0.05, step_length=0.7)
    heights = np.r_[0.0, 0.04 * np.sin(np.arange(1, 7))]
    course = np.column_stack([0.7 * np.arange(7), heights])
    records = [dataclasses.replace(base, step=k + 1, foothold_height=float(np.diff(heights)[k]),
                                   simulated_next_speed=0.5 + 0.01 * k) for k in range(5)]
    records.append(dataclasses.replace(base, step=6, status="fell", simulated_next_speed=math.nan,
                                       error=math.nan, peak_torque=math.nan))
    res = ScenarioResult("terrain", records, [], True, "fell")
    path = plot_terrain(res, 0.5, course, 0.3, tmp_path / "terrain.png", torque_limit=100.0,
                        title="uneven ground")
    assert path.exists() and path.stat().st_size > 0
    with Image.open(path) as im:
        assert im.format == "PNG"
