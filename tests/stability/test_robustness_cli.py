"""``deadbeat robustness --walks N --max-steps M``: the flags override the config's study length."""

from __future__ import annotations

import csv
import json

import pytest

from tests.conftest import run_cli

TINY = """\
fit: {restarts: 1}
robustness:
  controllers: [deadbeat, nominal]
  push: [8.0]
  sensor: [0.2]
  mismatch: [0.1]
  walks: 3
  max_steps: 12
  markov_bins: 12
  markov_samples: 2
  markov_budget: 30
  basin_points: 5
  basin_steps: 2
"""


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    p = tmp_path_factory.mktemp("tiny-cli") / "tiny.yaml"
    p.write_text(TINY)
    return p


def test_walks_and_max_steps_override_the_config(tiny, small_model, tmp_path) -> None:
    r = run_cli("robustness", "-c", str(tiny), "-o", str(tmp_path), "--model",
                str(small_model / "model.joblib"), "--jobs", "1", "--no-plots", "--json",
                "--walks", "2", "--max-steps", "5")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert (s["walks"], s["max_steps"]) == (2, 5)
    assert "2 walks of at most 5 steps" in " ".join(r.stderr.split())
    for entry in s["controllers"].values():
        for d in ("push", "sensor", "mismatch"):
            assert [row["walks"] for row in entry[d]] == [2]
    with open(tmp_path / "robustness" / "push.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 * 2  # two controllers, two walks
    assert all(1 <= int(row["steps"]) <= 5 for row in rows)


@pytest.mark.parametrize("flag, value", [("--walks", "0"), ("--walks", "-3"), ("--max-steps", "0"),
                                         ("--max-steps", "2000000")])
def test_bad_lengths_are_one_line_errors(tiny, tmp_path, flag, value) -> None:
    r = run_cli("robustness", "-c", str(tiny), "-o", str(tmp_path), flag, value)
    assert r.returncode == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"error: {flag}:"), r.stderr
    assert not (tmp_path / "robustness").exists()
