"""The baseline a user would otherwise pick: deadbeat controls by root finding on the simulator.

No fit: for each decision, scipy's ``brentq`` solves ``F(s, a, p) = s_ref`` on the full one-step
simulator over the same one control that the two one-sided law picks (eqs. 12-13). Accurate to the
root tolerance, but every function evaluation is a whole simulated step.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
from scipy.optimize import brentq

from ..config import closed_form
from ..control.deadbeat import ControlBounds, Decision, SideRule, too_fast
from ..model.kinematics import Biped
from ..sim.batch import evaluate_points
from ..sim.step import StepSettings


def sim_map(bp: Biped, st: StepSettings) -> Callable[..., float]:
    """The simulated 1-D map (eq. 10) ``F(s, a, p, h=0)`` onto a foothold ``h`` m above the stance
    foot, NaN where the step fails."""
    if closed_form(st.simulator, st.hardware, st.max_slip):  # the compiled tables once, not at each call
        from ..sim.fast import CompiledPlant

        plant = CompiledPlant.of(bp, st)

        def F_fast(s: float, a: float, p: float, h: float = 0.0) -> float:
            row = [s, a, p] if h == 0.0 else [s, a, p, h]
            return float(plant.steps(np.array([row])).next_speed[0])
        return F_fast

    def F(s: float, a: float, p: float, h: float = 0.0) -> float:
        row = [s, a, p] if h == 0.0 else [s, a, p, h]
        return float(evaluate_points(bp, st, np.array([row])).next_speed[0])
    return F


def exact_decide(bp: Biped, st: StepSettings, speed: float, ref: float, *,
                 nominal_foot_placement: float, nominal_push_off: float, bounds: ControlBounds,
                 fixed_foot_placement: float | None = None, xtol: float = 1e-10,
                 scan: int = 9, rule: SideRule = "predicted",
                 step_map: Callable[[float, float, float], float] | None = None) -> Decision:
    """Root-find the deadbeat control on the simulator (NaN steps are skipped by a scan).

    ``rule`` decides the side of the two one-sided law as in :func:`control.deadbeat.too_fast`,
    on the simulated nominal step. ``step_map`` (from :func:`sim_map`, built once per controller)
    is the simulated map ``F(s, a, p)``; None builds it here.
    """
    t0 = time.perf_counter()
    for name, v in (("mid-stance speed", speed), ("reference speed", ref)):
        if not math.isfinite(v):
            raise ValueError(f"{name} must be finite, got {v!r}")
    F = sim_map(bp, st) if step_map is None else step_map
    nominal = F(speed, nominal_foot_placement, nominal_push_off)
    if fixed_foot_placement is None and too_fast(nominal, speed, ref, rule):
        mode, lo, hi = "foot_placement", *bounds.foot_placement
        def g(u: float) -> float:
            return F(speed, u, nominal_push_off) - ref
    else:
        a = nominal_foot_placement if fixed_foot_placement is None else fixed_foot_placement
        mode, lo, hi = "push_off", *bounds.push_off
        def g(u: float) -> float:
            return F(speed, a, u) - ref
    n = 1  # the nominal-prediction evaluation above
    calls = 0

    def counted(u: float) -> float:
        nonlocal calls
        calls += 1
        return g(u)

    xs = np.linspace(lo, hi, scan)
    vals = [counted(x) for x in xs]
    root, best = None, None
    for i in range(scan - 1):
        if np.isfinite(vals[i]) and np.isfinite(vals[i + 1]) and vals[i] * vals[i + 1] <= 0:
            root = brentq(counted, xs[i], xs[i + 1], xtol=xtol)
            break
    n += calls
    if root is None:  # unreachable: saturate at the control that comes closest
        finite = [(abs(v), x) for v, x in zip(vals, xs, strict=True) if np.isfinite(v)]
        best = min(finite)[1] if finite else (lo + hi) / 2
    u = root if root is not None else best
    if mode == "foot_placement":
        a_out, p_out = u, nominal_push_off
    else:
        a_out, p_out = (nominal_foot_placement if fixed_foot_placement is None
                        else fixed_foot_placement), u
    pred = F(speed, a_out, p_out)
    return Decision(foot_placement=float(a_out), push_off=float(p_out), mode=mode, iterations=n,
                    predicted_next_speed=pred, analytic_foot_placement=float(a_out),
                    analytic_push_off=float(p_out), converged=root is not None,
                    saturated=root is None, hit_iteration_cap=False,
                    microseconds=(time.perf_counter() - t0) * 1e6)
