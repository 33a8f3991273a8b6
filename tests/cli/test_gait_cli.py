"""`deadbeat gait` against the paper's published gait (section 4.1) and the file it writes."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from tests.conftest import run_cli


@pytest.fixture(scope="module")
def ideal_gait(tmp_path_factory):
    out = tmp_path_factory.mktemp("gait")
    r = run_cli("gait", "--json", "--out", str(out))
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout), out


def test_gait_matches_paper(ideal_gait):
    s, _ = ideal_gait
    # paper: mid-stance speed -1.0928 rad/s, 1.27 m/s, 0.58 s, 0.73 m, one eigenvalue 0.75
    assert s["mid_stance_speed"] == pytest.approx(-1.0928, rel=0.03)
    assert s["speed"] == pytest.approx(1.27, abs=0.03)
    assert s["step_time"] == pytest.approx(0.58, abs=0.015)
    assert s["step_length"] == pytest.approx(0.73, abs=0.01)
    mags = [abs(complex(*e)) if isinstance(e, list) else abs(e) for e in s["eigenvalues"]]
    assert mags == sorted(mags, reverse=True)
    assert mags[0] == pytest.approx(0.75, abs=0.02)
    assert max(mags[1:]) < 1e-6


def test_gait_file(ideal_gait):
    s, out = ideal_gait
    with h5py.File(out / "gait.h5") as f:
        assert f.attrs["format"] == "deadbeat-gait"
        assert "kp: 100.0" in f.attrs["config"]
        x = f["fixed_point"][()]
        assert x.shape == (10,) and x[6] == pytest.approx(s["mid_stance_speed"])
        # controlled coordinates at their mid-stance targets (paper: th = [0,0,0,0,-0.5])
        np.testing.assert_allclose(x[[0, 2, 3, 4]], [0, 0, 0, -0.5], atol=1e-12)
        assert f["jacobian"].shape == (10, 10)
        assert abs(f["metrics"].attrs["next_speed"] - s["mid_stance_speed"]) < 1e-9
        # the summary's peak torques are the step's, sampled more finely than the trajectory
        torque = np.abs(f["trajectory/torque"][()]).max(axis=0)
    assert np.all(torque <= np.array(s["peak_torque"]) * (1 + 1e-9))
    np.testing.assert_allclose(torque, s["peak_torque"], rtol=5e-3)
    assert s["peak_torque"][1] == max(s["peak_torque"])  # the swing hip: the swing leg's acceleration
    assert 0 < s["joint_work"] < 50
    for name in ("gait-joints.png", "gait-strip.png", "gait.gif"):
        assert (out / name).stat().st_size > 1000


REST = "control: {reference_start: rest}\n"  # the model notes' literal computed-torque plant


def test_computed_torque_gait_at_paper_speed(tmp_path):
    (tmp_path / "rest.yaml").write_text(REST)
    r = run_cli("gait", "--json", "--tracking", "computed-torque", "--speed", "-1.0928",
                "-c", str(tmp_path / "rest.yaml"), "--no-plots", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    mags = [abs(complex(*e)) if isinstance(e, list) else abs(e) for e in s["eigenvalues"]]
    assert s["solved_for"] == "push_off" and 0 < s["push_off"] < 0.18
    assert 0.5 < mags[0] < 1.0
    assert 1e-6 < mags[1] < 0.1 * mags[0]  # the rest small, but not zero


def test_computed_torque_nominal_has_no_fixed_point(tmp_path):
    (tmp_path / "rest.yaml").write_text(REST)
    r = run_cli("gait", "--json", "--tracking", "computed-torque", "--no-plots",
                "-c", str(tmp_path / "rest.yaml"), "--out", str(tmp_path))
    assert r.returncode != 0 and "no periodic gait" in r.stderr and "Traceback" not in r.stderr
    assert r.stdout == "" and not (tmp_path / "gait.h5").exists()


def test_matched_computed_torque_gait_is_the_papers(tmp_path):
    """With references that start at the phase-start rates (the default) the computed-torque plant
    has a periodic gait at the nominal controls, at the paper's published -1.0928 rad/s (README)."""
    r = run_cli("gait", "--json", "--tracking", "computed-torque", "--no-plots", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["solved_for"] == "mid_stance_speed"
    assert s["mid_stance_speed"] == pytest.approx(-1.0928, abs=2e-4)  # the paper's eq. 16 value
    assert s["step_time"] == pytest.approx(0.58, abs=0.005) and s["speed"] == pytest.approx(1.27, abs=0.01)

