"""Shared, session-scoped artifacts of the robustness suite (each is made once, in-process).

``narrow_yaml``: the reference simulator (slow steps, so workers start and runs can be interrupted
part-way) on a small box where most steps are valid, chunks of 2 rows. ``ref_baseline``: the
uninterrupted, in-process dataset of that config for ``BASELINE_N`` rows and ``BASELINE_SEED``,
which interrupted-and-resumed runs and other backends must reproduce array for array.
``small_model`` (tests/conftest.py): a 300-point sobol design with the fast simulator and a
one-restart fit.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from robustness_checks import BASELINE_N, BASELINE_SEED

from deadbeat_cli.config import load_config, replace

NARROW_YAML = """\
sample:
  design: random
  chunk_size: 2
  speed: [-1.3, -0.9]
  foot_placement: [0.3, 0.45]
  push_off: [0.1, 0.4]
  grid_step: [0.1, 0.05, 0.1]
simulation:
  simulator: reference
"""

@pytest.fixture(scope="session")
def robust_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("robust")


@pytest.fixture(scope="session")
def narrow_yaml(robust_dir) -> Path:
    p = robust_dir / "narrow.yaml"
    p.write_text(NARROW_YAML)
    return p


@pytest.fixture(scope="session")
def ref_baseline(robust_dir, narrow_yaml):
    """(SampleSet, summary) of the uninterrupted in-process run of ``narrow_yaml``."""
    from deadbeat_cli.io.datasets import read_samples
    from deadbeat_cli.learn.sampling import sample_stage

    cfg = replace(load_config(narrow_yaml), **{"sample.n": BASELINE_N, "sample.seed": BASELINE_SEED})
    out = robust_dir / "baseline"
    summary = sample_stage(cfg, out, jobs=1, plots=False)
    assert summary["backend"] == "in-process"
    return read_samples(out / "samples.h5"), summary


@pytest.fixture()
def model_copy(small_model, tmp_path) -> Path:
    """A private copy of the small model's folder (tests may damage or overwrite its files)."""
    dst = tmp_path / "m"
    shutil.copytree(small_model, dst)
    return dst
