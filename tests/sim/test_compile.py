"""What keeps the compiled simulator's first-run compile short (sim/fast/_jit.py) changes no output:
every way the plant steps goes through one specialisation of one batch kernel, the foot-strike's and a
push's linear systems are solved by LAPACK's ``dgesv`` as numba's ``np.linalg.solve`` solves them, and
a dense trajectory worked out at its kept samples only is the one of all samples, picked."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import lapack

from deadbeat_cli.config import replace
from deadbeat_cli.sim.build import build
from deadbeat_cli.sim.fast import NO_PUSH, CompiledPlant
from deadbeat_cli.sim.fast.batch import _dense_rows, _dense_step, _steps
from deadbeat_cli.sim.fast.lapack import _solve
from deadbeat_cli.sim.fast.plant import _picks
from deadbeat_cli.sim.fast.tables import _F_OK, _O_FAIL, _S_DTC, _S_TMAX


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def test_one_specialisation_of_the_batch_kernel(paper_cfg) -> None:
    """The 1-D map's rows (with foothold heights, with pushes), full-state steps, dense steps, and
    read-only inputs (``NO_PUSH``, a caller's frozen arrays) all run the same compiled kernel: a
    second specialisation would compile the whole step again on a first run."""
    for tracking in ("ideal", "computed-torque"):
        plant = CompiledPlant.of(*build(replace(paper_cfg, **{"control.tracking": tracking})), work=True)
        x = np.array([[-1.1, 0.375, 0.18], [-1.0, 0.4, 0.2]])
        pushes = np.array([[4.0, 0.1, 0.1], [-3.0, 0.2, 0.05]])
        plant.rows(x)
        plant.rows(_frozen(x), _frozen(pushes))
        plant.rows(np.c_[x, [0.0, 0.01]], pushes)
        th, thd = plant.mid_stance(-1.1)
        for push in (None, NO_PUSH, _frozen(pushes[0])):
            for dense in (False, True):
                plant.step(_frozen(th), thd, 0.375, 0.18, push=push, dense=dense)
        plant.state_steps(_frozen(np.r_[th, thd][None]), np.array([[0.375, 0.18]]), _frozen(pushes[:1]))
    assert len(_steps.signatures) == 1


@pytest.mark.parametrize("n", [5, 9])
def test_solve_is_lapack_dgesv_bit_for_bit(n: int) -> None:
    rng = np.random.default_rng(n)
    for _ in range(200):
        A = rng.normal(size=(n, n)) * 10.0 ** rng.uniform(-3, 3, size=(n, n))
        b = rng.normal(size=n)
        _, _, x, info = lapack.dgesv(np.asfortranarray(A), b)
        assert info == 0
        assert np.array_equal(_solve(A, b), x)


def test_solve_raises_as_numpy() -> None:
    with pytest.raises(np.linalg.LinAlgError, match="singular"):
        _solve(np.zeros((5, 5)), np.ones(5))
    with pytest.raises(np.linalg.LinAlgError, match="infs or NaNs"):
        _solve(np.eye(5), np.r_[1.0, np.nan, 0.0, 0.0, 0.0])


def test_dense_samples_worked_out_at_the_kept_ones_only(paper_cfg) -> None:
    plant = CompiledPlant.of(*build(paper_cfg), work=True)
    tab, cfg = plant.table, plant.settings
    th, thd = plant.mid_stance(-1.1)
    cap = int(np.ceil(cfg[_S_TMAX] / cfg[_S_DTC])) + 64
    out, rec, counts, phs = _dense_step(tab, cfg, th, thd, 0.375, 0.18, NO_PUSH, cap, 0.0)
    assert out[_O_FAIL] == _F_OK and np.all(counts > 100)
    every = _dense_rows(tab, phs, rec, [np.arange(c) for c in counts])
    picks = _picks(counts, 40)
    kept = _dense_rows(tab, phs, rec, picks)
    for k in range(2):
        assert np.array_equal(kept[k], every[k][picks[k]])
        assert np.array_equal(picks[k][[0, -1]], [0, counts[k] - 1])  # the phase's start and end


def test_the_mujoco_kernels_are_stamped_with_the_code_they_inline() -> None:
    """MuJoCo's loop inlines the hardware layer and the compiled simulator's kernels: its cache is
    keyed on all their files (``sim/fast/_jit.py``), so an edit of ``hardware.py`` alone recompiles
    it instead of leaving the loop's machine code stale."""
    pytest.importorskip("mujoco")
    from deadbeat_cli.sim.fast._jit import _PackageStamp
    from deadbeat_cli.sim.mujoco.loop import step_kernel

    locator = step_kernel._cache._impl._locator
    assert isinstance(locator, _PackageStamp)
    files = {name for name, *_ in locator.get_source_stamp()}
    assert {"mujoco/loop.py", "fast/hardware.py", "fast/torque.py", "fast/dynamics.py"} <= files
