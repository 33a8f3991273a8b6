"""The compiled drivers: many steps in one call (from the 1-D map's section or from full states),
and one step with its dense trajectory and joint torques.

No Python runs per step inside a batch: all rows go through one compiled call.
"""

from __future__ import annotations

import numpy as np

from ._jit import _jit
from .dynamics import _dense_row
from .step import _mid_stance, _step_core
from .tables import _N_PH, N_OUT, NO_PUSH


@_jit
def _batch(tab, cfg, x, pushes):
    """All rows of ``x`` (N, 3: speed, foot placement, push-off; or N, 4: and the foothold height)
    in one compiled loop, with the push of the same row of ``pushes`` (N, 3; or (0, 3): none);
    returns (N, N_OUT)."""
    n = x.shape[0]
    out = np.empty((n, N_OUT))
    th = np.empty(5)
    thd = np.empty(5)
    rec = np.empty((2, 0, 3))
    nrec = np.zeros(2, dtype=np.int64)
    phs = np.empty((2, _N_PH))
    for i in range(n):
        _mid_stance(cfg, x[i, 0], th, thd)
        _step_core(tab, cfg, th, thd, x[i, 1], x[i, 2], pushes[i] if pushes.shape[0] > 0 else NO_PUSH,
                   out[i], rec, nrec, phs, x[i, 3] if x.shape[1] > 3 else 0.0)
    return out


@_jit
def _batch_state(tab, cfg, states, controls, pushes):
    """Like ``_batch`` from full mid-stance states ``states`` (N, 10: th, thd) with ``controls``
    (N, 2: foot placement, push-off; or N, 3: and the foothold height)."""
    n = states.shape[0]
    out = np.empty((n, N_OUT))
    rec = np.empty((2, 0, 3))
    nrec = np.zeros(2, dtype=np.int64)
    phs = np.empty((2, _N_PH))
    for i in range(n):
        _step_core(tab, cfg, states[i, :5].copy(), states[i, 5:].copy(), controls[i, 0],
                   controls[i, 1], pushes[i] if pushes.shape[0] > 0 else NO_PUSH, out[i], rec,
                   nrec, phs, controls[i, 2] if controls.shape[1] > 2 else 0.0)
    return out


@_jit
def _dense_step(tab, cfg, th, thd, alpha, push_frac, push, rows, dh):
    """One step from (th, thd) onto a foothold ``dh`` above the stance foot with dense samples:
    returns (out, traj (2, rows, 15), counts (2,)),
    each sample (t, th 5, thd 5, tau 4) in its phase's own labelling and time."""
    out = np.empty(N_OUT)
    rec = np.empty((2, rows, 3))
    nrec = np.zeros(2, dtype=np.int64)
    phs = np.full((2, _N_PH), np.nan)
    _step_core(tab, cfg, th, thd, alpha, push_frac, push, out, rec, nrec, phs, dh)
    traj = np.full((2, rows, 15), np.nan)
    q = np.zeros(5)
    qd = np.zeros(5)
    qdd = np.zeros(5)
    sa = np.empty(5)
    ca = np.empty(5)
    ad = np.empty(5)
    tau = np.empty(4)
    for k in range(2):
        for r in range(nrec[k]):
            t = rec[k, r, 0]
            _dense_row(tab, phs[k], t, rec[k, r, 1], rec[k, r, 2], traj[k, r], q, qd, qdd, sa, ca, ad, tau)
    return out, traj, nrec
