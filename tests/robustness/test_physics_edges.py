"""Physics edge cases: a fall is a result, a NaN or inf is refused at the API boundary.

Start states and controls that make the biped fall come back as a step whose ``failure`` says how
(in the library, in ``control --verify``'s JSON and in a scenario that stops cleanly), never as an
exception or a non-zero exit. NaN or inf in a state or control raises ValueError in
``simulate_step``, ``step_from_speed``, ``evaluate_points`` (both simulators) and ``decide``; on the
command line ``--speed nan`` is one line and exit 2.
"""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from robustness_checks import assert_complete, assert_no_partial_files, assert_one_line_error

from deadbeat_cli.config import Config, config_from_dict, config_to_dict, replace
from deadbeat_cli.control.deadbeat import bounds_from_box, decide
from deadbeat_cli.errors import ConfigError
from deadbeat_cli.sim.batch import evaluate_points
from deadbeat_cli.sim.build import build
from deadbeat_cli.sim.step import FAILURE_NAMES, mid_stance_state, simulate_step, step_from_speed
from tests.conftest import run_cli

NONFINITE = st.sampled_from([math.nan, math.inf, -math.inf, -math.nan])
SETTINGS = settings(max_examples=60, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow])


@pytest.fixture(scope="module")
def sims():
    """(biped, settings) for the reference and the fast simulator."""
    return {kind: build(replace(Config(), **{"simulation.simulator": kind}))
            for kind in ("reference", "fast")}


@pytest.fixture(scope="module")
def fitted(small_model):
    from deadbeat_cli.io.modelfile import load_step_map

    model, _ = load_step_map(small_model / "model.joblib")
    return model


# ------------------------------------------------------------------------------------ NaN / inf
@SETTINGS
@given(where=st.sampled_from(["th", "thd", "foot_placement", "push_off"]), index=st.integers(0, 4),
       bad=NONFINITE)
def test_simulate_step_refuses_non_finite(sims, where, index, bad) -> None:
    bp, stt = sims["reference"]
    th, thd = mid_stance_state(stt, -1.0928)
    args = {"th": th.copy(), "thd": thd.copy(), "foot_placement": 0.375, "push_off": 0.18}
    if where in ("th", "thd"):
        args[where][index] = bad
    else:
        args[where] = bad
    with pytest.raises(ValueError, match="finite"):
        simulate_step(bp, stt, args["th"], args["thd"], args["foot_placement"], args["push_off"])


@SETTINGS
@given(index=st.integers(0, 2), bad=NONFINITE)
def test_step_from_speed_refuses_non_finite(sims, index, bad) -> None:
    bp, stt = sims["reference"]
    x = [-1.0928, 0.375, 0.18]
    x[index] = bad
    with pytest.raises(ValueError, match="finite"):
        step_from_speed(bp, stt, *x)


@SETTINGS
@given(kind=st.sampled_from(["reference", "fast"]), rows=st.integers(1, 4), data=st.data())
def test_evaluate_points_refuses_non_finite(sims, kind, rows, data) -> None:
    bp, stt = sims[kind]
    x = np.tile([-1.0928, 0.375, 0.18], (rows, 1))
    x[data.draw(st.integers(0, rows - 1)), data.draw(st.integers(0, 2))] = data.draw(NONFINITE)
    with pytest.raises(ValueError, match="finite"):
        evaluate_points(bp, stt, x)


@SETTINGS
@given(where=st.sampled_from(["speed", "ref", "fixed_foot_placement"]), bad=NONFINITE)
def test_decide_refuses_non_finite(fitted, where, bad) -> None:
    kw = {"speed": -1.0, "ref": -1.1, "fixed_foot_placement": None}
    kw[where] = bad
    with pytest.raises(ValueError, match="finite"):
        decide(fitted, kw["speed"], kw["ref"], nominal_foot_placement=0.375, nominal_push_off=0.18,
               bounds=bounds_from_box(fitted.box.low, fitted.box.high),
               fixed_foot_placement=kw["fixed_foot_placement"])


@pytest.mark.parametrize("args, flag", [
    (["control", "--speed", "nan", "--ref", "-1.1"], "--speed"),
    (["control", "--speed", "-1.0", "--ref", "inf"], "--ref"),
    (["control", "--speed", "-inf", "--ref", "-1.1"], "--speed"),
    (["gait", "--speed", "nan", "--no-plots"], "--speed"),
])
def test_cli_non_finite_speed_is_one_line(tmp_path, args, flag) -> None:
    r = run_cli(*args, "--out", str(tmp_path / "out"), timeout=120)
    assert_one_line_error(r, 2, flag)
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------------------------ falls are results
@settings(max_examples=40, deadline=None, derandomize=True, database=None)
@given(dth=st.lists(st.floats(-0.6, 0.6), min_size=5, max_size=5),
       dthd=st.lists(st.floats(-3, 3), min_size=5, max_size=5),
       alpha=st.floats(-1.5, 1.5), push=st.floats(0, 3))
def test_odd_start_states_are_results(sims, dth, dthd, alpha, push) -> None:
    """Any finite start state and controls: a StepResult with a known status, never an exception."""
    bp, stt = sims["reference"]
    th, thd = mid_stance_state(stt, -1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        r = simulate_step(bp, stt, th + np.array(dth), thd + np.array(dthd), alpha, push)
    assert r.status in FAILURE_NAMES.values()
    if r.ok:
        assert np.all(np.isfinite(r.thd)) and r.next_speed < 0
    else:
        assert math.isnan(r.next_speed)


@pytest.mark.parametrize("speed, alpha, push, status", [
    (0.3, 0.375, 0.18, "fell_backward"),  # walking backward at mid-stance
    (-1e-9, 0.375, 0.0, "fell_backward"),
    (-2.5, 0.2, 0.0, "swing_too_short"),
    (-4.9, 0.2, 0.0, "flight"),  # M v^2 / L > M g already at mid-stance: a phase-start failure
    (-1.09, 1.5, 0.0, "flight"),
])
def test_falls_are_step_results(sims, speed, alpha, push, status) -> None:
    for kind in ("reference", "fast"):
        bp, stt = sims[kind]
        r = step_from_speed(bp, stt, speed, alpha, push)
        assert r.status == status and math.isnan(r.next_speed), kind
        v = evaluate_points(bp, stt, [[speed, alpha, push]])
        assert FAILURE_NAMES[int(v.failure[0])] == status and math.isnan(v.next_speed[0]), kind


LINK = st.fixed_dictionaries({
    "mass": st.floats(1e-3, 1e4), "inertia": st.floats(1e-4, 1e4), "length": st.floats(0.05, 5.0),
    "com_fraction": st.floats(0, 1)})


@settings(max_examples=80, deadline=None, derandomize=True, database=None)
@given(links=st.fixed_dictionaries({"torso": LINK, "thigh": LINK, "calf": LINK}),
       g=st.floats(0.1, 100), kp=st.floats(1e-2, 1e5),
       rows=st.lists(st.tuples(st.floats(-5, -1e-6), st.floats(-1.5, 1.5), st.floats(0, 10)),
                     min_size=1, max_size=6))
def test_any_valid_biped_gives_failure_codes_not_errors(links, g, kp, rows) -> None:
    """Odd but valid robots (config passes) on odd inputs: failure codes and NaNs, never an error."""
    d = config_to_dict(Config())
    for name, link in links.items():
        d["model"][name] = {"mass": link["mass"], "inertia": link["inertia"], "length": link["length"],
                            "com": link["com_fraction"] * link["length"]}
    d["model"]["g"], d["control"]["kp"] = g, kp
    try:
        cfg = config_from_dict(d)
    except ConfigError:
        return
    bp, stt = build(cfg)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        v = evaluate_points(bp, stt, np.array(rows))
    assert set(np.unique(v.failure)) <= set(FAILURE_NAMES)
    ok = v.failure == 0
    assert np.all(np.isfinite(v.next_speed[ok])) and np.all(np.isnan(v.next_speed[~ok]))


def _strict_json(text: str) -> dict:
    def no_constants(name: str):
        raise AssertionError(f"non-standard JSON constant {name} in --json output")

    return json.loads(text, parse_constant=no_constants)


def test_control_verify_reports_a_failed_step(tmp_path, small_model) -> None:
    r = run_cli("control", "--speed", "-3.0", "--ref", "-1.09", "--verify", "--json", "--model",
                str(small_model / "model.joblib"), "--out", str(tmp_path), timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "Traceback" not in r.stderr
    s = _strict_json(r.stdout)
    assert s["simulated_status"] in FAILURE_NAMES.values() and s["simulated_status"] != "ok"
    assert s["simulated_next_speed"] is None  # NaN is written as null
    assert s["speed_in_training_box"] is False


def test_scenario_where_the_biped_falls_stops_cleanly(tmp_path, small_model) -> None:
    cfg = tmp_path / "c.yaml"
    cfg.write_text("scenarios:\n  perturbation_speeds: [-4.5]\n  perturbation_steps: 3\n")
    out = tmp_path / "out"
    r = run_cli("scenario", "perturbation", "--config", str(cfg), "--model",
                str(small_model / "model.joblib"), "--out", str(out), "--json", "--no-plots",
                timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "Traceback" not in r.stderr
    s = _strict_json(r.stdout)
    assert s["failed"] is True and s["failure"] in FAILURE_NAMES.values() and s["failure"] != "ok"
    assert s["failed_at_step"] == 1 and s["steps"] == 1
    assert "stopped" in r.stderr
    steps = out / "scenario-perturbation" / "steps.csv"
    assert_complete(steps)
    assert s["failure"] in steps.read_text().splitlines()[-1]
    assert_no_partial_files(out)


def test_no_periodic_gait_is_exit_3_and_no_file(tmp_path) -> None:
    cfg = tmp_path / "c.yaml"
    cfg.write_text("gait:\n  speed_bracket: [-1.5, -1.4]\n")  # F(s) - s keeps its sign here
    out = tmp_path / "out"
    r = run_cli("gait", "--config", str(cfg), "--out", str(out), "--no-plots", "--json", timeout=120)
    assert r.returncode == 3, r.stderr[-2000:]
    assert "Traceback" not in r.stderr and r.stdout == ""
    last = [ln for ln in r.stderr.splitlines() if ln.strip()][-1]
    assert last.startswith("error: no periodic gait") and "--speed" in last
    assert not (out / "gait.h5").exists()
    assert_no_partial_files(out)
