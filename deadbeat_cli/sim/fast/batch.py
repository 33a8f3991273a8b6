"""The compiled drivers: many steps in one call (from the 1-D map's section or from full states),
and one step with its dense trajectory and joint torques.

No Python runs per step inside a batch: all rows go through one compiled call. Every kind of batch
is the one kernel :func:`_steps` (numba compiles and caches each kernel with all the code it calls
linked in, the whole step here: one such kernel compiles the step once); the functions after it are
its Python faces.
"""

from __future__ import annotations

import numpy as np

from ._jit import _jit
from .dynamics import _dense_row
from .step import _mid_stance, _step_core
from .tables import _N_PH, N_OUT

#: ``rec`` of a batch without dense samples
_NO_REC = np.empty((2, 0, 3))


@_jit
def _steps(tab, cfg, x, pushes, rec, nrec, phs):
    """One step per row of ``x``, in one compiled loop, with the push of the same row of ``pushes``
    (N, 3; or (0, 3): none); returns (N, N_OUT). A row of ``x`` is either the 1-D map's
    (3: mid-stance speed, foot placement, push-off; or 4: and the foothold height) or a full
    mid-stance state with controls (12: th 5, thd 5, foot placement, push-off; or 13: and the
    foothold height). ``rec`` (2, R, 3), ``nrec`` (2,) and ``phs`` (2, _N_PH) receive the dense
    samples and phase references of the last row (``_step_core``; R = 0: none)."""
    n = x.shape[0]
    m = x.shape[1]
    full = m >= 12
    c = 10 if full else 1  # the first control's column
    out = np.empty((n, N_OUT))
    th = np.empty(5)
    thd = np.empty(5)
    none = np.zeros(3)  # (not the global NO_PUSH: a read-only constant here, another specialisation)
    for i in range(n):
        if full:
            for k in range(5):
                th[k] = x[i, k]
                thd[k] = x[i, 5 + k]
        else:
            _mid_stance(cfg, x[i, 0], th, thd)
        nrec[0] = 0
        nrec[1] = 0
        _step_core(tab, cfg, th, thd, x[i, c], x[i, c + 1], pushes[i] if pushes.shape[0] > 0 else none,
                   out[i], rec, nrec, phs, x[i, c + 2] if m > c + 2 else 0.0)
    return out


@_jit
def _dense_kernel(tab, phs, rec, idx, nidx):
    """The dense samples ``rec[k, idx[k, :nidx[k]]]`` of a step's phases ``k`` under their references
    ``phs`` as (2, P, 15), each sample (t, th 5, thd 5, tau 4) in its phase's own labelling and time."""
    traj = np.full((2, idx.shape[1], 15), np.nan)
    q = np.zeros(5)
    qd = np.zeros(5)
    qdd = np.zeros(5)
    sa = np.empty(5)
    ca = np.empty(5)
    ad = np.empty(5)
    tau = np.empty(4)
    for k in range(2):
        for r in range(nidx[k]):
            j = idx[k, r]
            _dense_row(tab, phs[k], rec[k, j, 0], rec[k, j, 1], rec[k, j, 2], traj[k, r], q, qd, qdd, sa, ca,
                       ad, tau)
    return traj


def _own(a: np.ndarray) -> np.ndarray:
    """``a`` as a C-contiguous float array the kernels may write (a read-only array would be
    compiled for anew)."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    return a if a.flags.writeable else a.copy()


def _batch(tab: np.ndarray, cfg: np.ndarray, x: np.ndarray, pushes: np.ndarray) -> np.ndarray:
    """All rows of ``x`` (N, 3: speed, foot placement, push-off; or N, 4: and the foothold height)
    from the 1-D map's mid-stance state, with the push of the same row of ``pushes`` (N, 3; or
    (0, 3): none); returns (N, N_OUT)."""
    return _steps(tab, cfg, _own(x), _own(pushes), _NO_REC, np.zeros(2, dtype=np.int64), np.empty((2, _N_PH)))


def _batch_state(tab: np.ndarray, cfg: np.ndarray, states: np.ndarray, controls: np.ndarray,
                 pushes: np.ndarray) -> np.ndarray:
    """Like ``_batch`` from full mid-stance states ``states`` (N, 10: th, thd) with ``controls``
    (N, 2: foot placement, push-off; or N, 3: and the foothold height)."""
    x = np.concatenate([states, controls], axis=1)
    return _steps(tab, cfg, x, _own(pushes), _NO_REC, np.zeros(2, dtype=np.int64), np.empty((2, _N_PH)))


def _dense_step(tab: np.ndarray, cfg: np.ndarray, th: np.ndarray, thd: np.ndarray, alpha: float,
                push_frac: float, push: np.ndarray, rows: int,
                dh: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One step from (th, thd) onto a foothold ``dh`` above the stance foot, recording up to ``rows``
    dense samples (t, th1, th1d) of each phase: returns (out, the samples (2, rows, 3), their counts
    (2,), the phases' references (2, _N_PH)); :func:`_dense_rows` makes full samples of them."""
    x = np.empty((1, 13))
    x[0, :5] = th
    x[0, 5:10] = thd
    x[0, 10:] = alpha, push_frac, dh
    rec = np.empty((2, rows, 3))
    nrec = np.zeros(2, dtype=np.int64)
    phs = np.full((2, _N_PH), np.nan)
    out = _steps(tab, cfg, x, _own(push).reshape(1, 3), rec, nrec, phs)[0]
    return out, rec, nrec, phs


def _dense_rows(tab: np.ndarray, phs: np.ndarray, rec: np.ndarray,
                picks: list[np.ndarray]) -> list[np.ndarray]:
    """The samples ``picks[k]`` (indices) of :func:`_dense_step`'s phase ``k``, each a (len, 15) array
    of (t, th 5, thd 5, tau 4) in the phase's own labelling and time (only the samples a trajectory
    keeps are worked out)."""
    idx, nidx = _pick_index(picks)
    traj = _dense_kernel(tab, phs, rec, idx, nidx)
    return [traj[k, :nidx[k]] for k in range(2)]


def _pick_index(picks: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Each phase's sample indices as one (2, P) array and the count of each row."""
    nidx = np.array([len(p) for p in picks], dtype=np.int64)
    idx = np.zeros((2, max(1, int(nidx.max()))), dtype=np.int64)
    for k, p in enumerate(picks):
        idx[k, :len(p)] = p
    return idx, nidx
