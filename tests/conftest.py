"""Shared fixtures: the paper's config, the biped and step settings, a CLI runner."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from deadbeat_cli.config import Config, load_config
from deadbeat_cli.sim.build import build

ROOT = Path(__file__).resolve().parents[1]
#: no compile helper beside the test workers (sim/fast/warmup.py; tests/sim/test_warmup.py turns it on)
os.environ.setdefault("DEADBEAT_PRECOMPILE", "0")
PAPER_YAML = ROOT / "configs" / "paper.yaml"


@pytest.fixture(scope="session")
def paper_cfg() -> Config:
    return load_config(PAPER_YAML)


@pytest.fixture(scope="session")
def biped(paper_cfg):
    return build(paper_cfg)


def run_cli(*args: str, cwd: Path | None = None, timeout: float = 600,
            env: dict | None = None) -> subprocess.CompletedProcess:
    """Run ``deadbeat ARGS`` in a subprocess (the real entry point, as a user would)."""
    e = dict(os.environ)
    e.update(env or {})
    return subprocess.run([sys.executable, "-m", "deadbeat_cli.cli", *args], cwd=cwd or ROOT,
                          capture_output=True, text=True, timeout=timeout, env=e)


FIT_YAML = """\
fit:
  restarts: 1
"""


@pytest.fixture(scope="session")
def fit_yaml(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("fit-config") / "fit1.yaml"
    p.write_text(FIT_YAML)
    return p


@pytest.fixture(scope="session")
def small_model(tmp_path_factory, fit_yaml) -> Path:
    """A folder with ``samples.h5`` (sobol 300, fast simulator) and ``model.joblib`` (1 restart)."""
    import warnings

    from deadbeat_cli.config import replace
    from deadbeat_cli.learn.sampling import sample_stage
    from deadbeat_cli.stages import fit_stage

    out = tmp_path_factory.mktemp("small-model")
    cfg = replace(load_config(fit_yaml), **{"sample.design": "sobol", "sample.n": 300})
    sample_stage(cfg, out, plots=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit_stage(cfg, out, plots=False)
    return out
