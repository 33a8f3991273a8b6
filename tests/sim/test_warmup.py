"""The first run's compile helper (sim/fast/warmup.py): its recorded signatures are the ones the
plant's steps compile, it writes them into numba's cache, and it starts only on a cold cache."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from numba.core import types

from deadbeat_cli.sim.fast import CompiledPlant, warmup
from deadbeat_cli.sim.fast.warmup import (
    ENV,
    ORDER,
    compiling_helper,
    decode,
    dispatchers,
    encode,
    in_cache,
    recorded,
)


@pytest.fixture(scope="module")
def stepped(biped) -> None:
    """The plant stepped every way the paper's pipeline steps it (rows, a push, a dense step)."""
    plant = CompiledPlant.of(*biped, work=True)
    plant.rows(np.array([[-1.1, 0.375, 0.18]]), np.array([[4.0, 0.1, 0.1]]))
    th, thd = plant.mid_stance(-1.1)
    plant.step(th, thd, 0.375, 0.18, push=np.array([3.0, 0.1, 0.1]), dense=True)


def test_text_form_round_trips() -> None:
    for t in (types.float64, types.int64, types.boolean, types.Array(types.float64, 2, "C"),
              types.Array(types.int64, 1, "C", readonly=True), types.Array(types.float64, 3, "A")):
        assert decode(encode(t)) == t
    assert encode(types.Array(types.int64, 1, "C", readonly=True)) == "int64[1d,C,ro]"
    with pytest.raises(TypeError, match="no text form"):
        encode(types.UniTuple(types.float64, 2))


def test_recorded_signatures_are_the_ones_the_steps_compile(stepped) -> None:
    """Each recorded kernel is in numba's cache at its recorded signature after the plant stepped
    (numba empties a kernel's index when the package's source changes): a stale record would have
    the helper compile specialisations no command calls."""
    sigs, kernels = recorded(), dispatchers()
    assert set(ORDER) <= set(sigs) <= set(kernels)
    stale = [name for name, ss in sigs.items() for s in ss if not in_cache(kernels[name], s)]
    assert not stale, f"re-record: python bench/compile.py --record ({stale})"


def test_the_helper_writes_the_kernels_into_the_cache(tmp_path) -> None:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    subprocess.run([sys.executable, "-m", "deadbeat_cli.sim.fast.warmup", "events._triggered",
                    "events._event_failure"], env=env, check=True, timeout=300)
    for name in ("_triggered", "_event_failure"):
        assert list(tmp_path.rglob(f"*{name}*.nbi")) and list(tmp_path.rglob(f"*{name}*.nbc"))


def test_the_helper_starts_only_on_a_cold_cache(stepped, monkeypatch) -> None:
    monkeypatch.setenv(ENV, "1")
    with compiling_helper("fast") as proc:  # the cache is warm: the steps above filled it
        assert proc is None
    with compiling_helper("mujoco") as proc:
        assert proc is None
    monkeypatch.setattr(warmup, "in_cache", lambda *_: False)  # as on a fresh clone
    with compiling_helper("fast") as proc:
        assert proc is not None
    assert proc.returncode is not None  # stopped (or done) when the body ended
    monkeypatch.setenv(ENV, "0")
    with compiling_helper("fast") as proc:
        assert proc is None
