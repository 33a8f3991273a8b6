"""Shared fixtures: the paper's config, the biped and step settings, a CLI runner."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from deadbeat_cli.config import Config
from deadbeat_cli.stages import build

ROOT = Path(__file__).resolve().parents[1]
PAPER_YAML = ROOT / "configs" / "paper.yaml"


@pytest.fixture(scope="session")
def paper_cfg() -> Config:
    from deadbeat_cli.config import load_config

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
