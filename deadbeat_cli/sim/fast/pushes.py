"""An external push on the torso within a phase: the impulsive jump of the rates, and a phase
integrated in two parts around it."""

from __future__ import annotations

import numpy as np

from ._jit import _jit, _jit_inline
from .dynamics import _full_dynamics, _trig
from .events import _EV_NONE
from .lapack import _solve
from .phase import _run_phase
from .tables import _CTRL, _P_TP, _P_V1, _R_A, _R_HIP, _X_HEIGHT, _X_IMP
from .tracking import _controlled_at


@_jit_inline
def _push_impulse(tab, th, thd, impulse, height, Mth, Q):
    """M_theta (5, 5) at ``th`` and the generalised impulse ``Q = J^T P`` (5,) of a horizontal
    impulse ``P`` on the torso at ``height`` above the hip, stance foot pinned (:func:`_push`)."""
    sa = np.empty(5)
    ca = np.empty(5)
    ad = np.empty(5)
    _trig(tab, th, thd, sa, ca, ad)
    Mxy = np.empty((2, 5))
    _full_dynamics(tab, th, Mth, Mxy)
    for jj in range(5):
        Q[jj] = 0.0
    for k in range(5):
        dx = tab[_R_HIP, k] * ca[k] - (height * ca[0] if k == 0 else 0.0)  # d x_p / d a_k
        for jj in range(5):
            Q[jj] += impulse * dx * tab[_R_A + k, jj]


@_jit
def _push(tab, ph, t, y, impulse, height, ideal):
    """A horizontal impulse ``P`` on the torso at ``height`` above the hip, stance foot pinned:
    ``M_theta dthd = J^T P + B dtau`` (eq. 2's impulsive form, B = [0; I4]).

    ``(J^T P)_j = P dx_p/dth_j`` with ``x_p = sum_k c_hip,k sin a_k - height sin a_0``; its torso
    entry is the impulse's moment about the stance foot, ``-y_p P``.

    - ``ideal``: impulsive joint torques keep the controlled rates, so only ``th1dot`` jumps,
      ``M[0, 1] dth1dot = -y_p P`` (the angular momentum about the foot changes by the moment);
    - computed torque: the torques are finite, ``dtau = 0`` and ``dthd = M^-1 J^T P``; the
      controlled rates' jump becomes a tracking error that the PD law damps (``_P_V1``, ``_P_TP``).
    """
    th = np.zeros(5)
    thd = np.zeros(5)
    thdd = np.zeros(5)
    _controlled_at(t, ph, th, thd, thdd)
    th[1] = y[0]
    Mth = np.empty((5, 5))
    Q = np.empty(5)
    _push_impulse(tab, th, thd, impulse, height, Mth, Q)
    if ideal:
        y[1] += Q[0] / Mth[0, 1]
        return
    dthd = _solve(Mth, Q)
    y[1] += dthd[1]
    for k in range(4):
        ph[_P_V1 + k] = dthd[_CTRL[k]]
    ph[_P_TP] = t


@_jit
def push_rates(tab, th, thd, impulse, height):
    """A horizontal impulse on the torso at ``height`` above the hip under finite torques:
    ``thd += M^-1 J^T P`` (:func:`_push`'s computed-torque reading), in place: the plants that
    integrate all of eq. 2 (the HZD loop, ``hwloop``)."""
    Mth = np.empty((5, 5))
    Q = np.empty(5)
    _push_impulse(tab, th, thd, impulse, height, Mth, Q)
    dthd = _solve(Mth, Q)
    for i in range(5):
        thd[i] += dthd[i]


@_jit_inline
def _phase_with_push(tab, ph, y0, active, tmax, rtol, atol, hmax, dtc, y, push, t_push, work, rec,
                     nrec, ideal, fmin):
    """``_run_phase`` from 0 with the push applied at phase time ``t_push`` if the phase lasts that
    long; returns (event, time, pushed)."""
    if push[_X_IMP] == 0.0 or t_push < 0.0 or t_push >= tmax:
        ev, t = _run_phase(tab, ph, y0, active, tmax, rtol, atol, hmax, dtc, y, 0.0, work, rec,
                           nrec, fmin)
        return ev, t, False
    if t_push > 0.0:
        ev, t = _run_phase(tab, ph, y0, active, t_push, rtol, atol, hmax, dtc, y, 0.0, work, rec,
                           nrec, fmin)
        if ev != _EV_NONE or t < t_push:  # an event first (or the integrator gave up)
            return ev, t, False
    else:
        y[0] = y0[0]
        y[1] = y0[1]
    _push(tab, ph, t_push, y, push[_X_IMP], push[_X_HEIGHT], ideal)
    yp = np.empty(2)
    yp[0] = y[0]
    yp[1] = y[1]
    ev, t = _run_phase(tab, ph, yp, active, tmax, rtol, atol, hmax, dtc, y, t_push, work, rec, nrec,
                       fmin)
    return ev, t, True
