"""Fast one-step simulator: eq. 8 alone, compiled with numba (``simulation.simulator: fast``).

Under computed torque control (eqs. 4-7) the controlled coordinates ``th_c = [th0, th2, th3, th4]``
are known in closed form (``tracking``); only the unactuated stance-thigh angle ``th1`` is
integrated, by the torso row of the pinned dynamics (eq. 8, ``dynamics``), with Dormand-Prince
8(5,3) (the tableau of scipy's DOP853) and its own adaptive step (``integrator``, ``phase``).
Events (paper 2.3, 4.2) are found by sign change on the step's interpolant and polished on exact
integrator steps (``events``). Foot-strike is eq. 3 (``impact``), followed by the leg swap and,
under ideal tracking, the momentum-conserving reset of the actuated rates (model-notes); failure
classification follows :func:`deadbeat_cli.sim.step.simulate_step` check by check (``step``).

The modules, from the bottom up:

- ``tables``: the flat arrays the kernels share (model table, settings, phase vector, output row);
- ``tracking``: the references and the closed-form tracking error;
- ``dynamics``: eq. 8, the mass matrix, the joint torques and power at a full state;
- ``integrator``: one DOP853 step, its error norm, the Hermite interpolant;
- ``events``: the guards as event functions, the trigger rule, root finding and polish;
- ``phase``: one stance phase integrated to its first event;
- ``pushes``: an external push within a phase;
- ``impact``: foot-strike (eq. 3), its linear system solved by ``lapack``;
- ``step``: one step of the Poincare map (eq. 9), mid-stance to mid-stance;
- ``sections``: decisions within the step: phase A stopped at sections and re-planned from there
  (the paper's "multiple step-to-step maps along the trajectory");
- ``batch``: many steps in one compiled call, and a step with its dense trajectory;
- ``plant``: :class:`CompiledPlant`, :class:`PushedSteps` and the Python functions.

No Python runs per step inside :func:`evaluate_points_fast`: all rows go through one compiled call.
"""

from .plant import (
    CompiledPlant,
    PushedSteps,
    evaluate_points_fast,
    fast_step_from_speed,
    fast_step_rows,
)
from .tables import FAST_HMAX, MARGINS, N_OUT, NO_PUSH, model_table, settings_vector

__all__ = ["fast_step_from_speed", "evaluate_points_fast", "fast_step_rows", "model_table",
           "settings_vector", "CompiledPlant", "PushedSteps", "FAST_HMAX", "MARGINS", "N_OUT", "NO_PUSH"]
