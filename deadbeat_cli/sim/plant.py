"""The plant: one biped under one set of step settings, behind one step interface, two backends.

Every user of the physics (closed loops, gait search, sampling, the exact controller) takes a
:class:`Plant` instead of calling a simulator function:

- ``step(th, thd, foot_placement, push_off, *, push=None, dense=False, dh=0.0) -> StepResult``: one
  step of the Poincare map (eq. 9) from a full mid-stance state, onto a foothold ``dh`` (m) above
  the stance foot;
- ``evaluate(inputs) -> MapValues``: the 1-D map (eq. 10) at many (speed, foot placement,
  push-off[, foothold height]) rows.

Backends (``simulation.simulator``), a registry: ``reference`` (``sim.step``, scipy's ``solve_ivp``
on eq. 2 or eq. 8, dense trajectories from its interpolant) and ``fast`` (``sim.fast``, compiled).
Both read the failure conditions checked at a phase start from ``sim.step.START_GUARDS`` and
follow ``simulate_step``'s order of checks; they agree on flags and to about 1e-11 on the next
state (tests/sim/test_plant.py).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ..config import MujocoConfig, SimulationConfig, closed_form
from ..errors import UserError
from ..model.kinematics import Biped
from .points import MapValues, check_inputs, heights
from .sections import SectionState
from .step import StepResult, StepSettings, mid_stance_state, simulate_step, step_from_speed


class Plant(Protocol):
    """What every closed loop, gait search, sampler and controller takes."""

    def step(self, th: np.ndarray, thd: np.ndarray, foot_placement: float, push_off: float, *,
             push: np.ndarray | None = None, dense: bool = False,
             samples_per_phase: int = 120, sections: Sequence[float] = (),
             policy: Callable[[SectionState], tuple[float, float] | None] | None = None,
             min_remaining: float = 0.05, dh: float = 0.0, b_sections: Sequence[float] = (),
             b_policy: Callable[[SectionState], Sequence[tuple[np.ndarray, float]] | None] | None = None
             ) -> StepResult:
        """One step onto a foothold ``dh`` above the stance foot; at each of ``sections`` (s after
        mid-stance) ``policy`` may re-plan the rest of it (``sim.sections``), at each of
        ``b_sections`` (s after the foot-strike) ``b_policy`` the rest of phase B."""
        ...

    def evaluate(self, inputs: np.ndarray) -> MapValues: ...

    def mid_stance(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """The 1-D map's mid-stance state at mid-stance speed ``speed``."""
        ...


@dataclass(frozen=True, eq=False)
class ReferencePlant:
    """The reference backend: :func:`deadbeat_cli.sim.step.simulate_step`, step by step."""

    biped: Biped
    settings: StepSettings

    def step(self, th: np.ndarray, thd: np.ndarray, foot_placement: float, push_off: float, *,
             push: np.ndarray | None = None, dense: bool = False,
             samples_per_phase: int = 120, sections: Sequence[float] = (),
             policy: Callable[[SectionState], tuple[float, float] | None] | None = None,
             min_remaining: float = 0.05, dh: float = 0.0, b_sections: Sequence[float] = (),
             b_policy: Callable[[SectionState], Sequence[tuple[np.ndarray, float]] | None] | None = None
             ) -> StepResult:
        if push is not None and np.any(np.asarray(push, dtype=float)[..., 0] != 0.0):
            raise ValueError("a push during the step needs simulation.simulator: fast")
        if sections and policy is not None or b_sections and b_policy is not None:
            raise ValueError("decisions within the step (sections) need simulation.simulator: fast")
        return simulate_step(self.biped, self.settings, th, thd, foot_placement, push_off,
                             dense=dense, samples_per_phase=samples_per_phase, dh=dh)

    def mid_stance(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        return mid_stance_state(self.settings, speed)

    def evaluate(self, inputs: np.ndarray) -> MapValues:
        x = check_inputs(inputs)
        n = len(x)
        out = MapValues(np.full(n, np.nan), np.zeros(n, dtype=np.int64), np.full(n, np.nan),
                        np.full(n, np.nan))
        for i, ((s, a, p), h) in enumerate(zip(x[:, :3], heights(x), strict=True)):
            r = step_from_speed(self.biped, self.settings, s, a, p, dh=float(h))
            out.failure[i] = int(r.failure)
            out.next_speed[i] = r.next_speed
            out.step_time[i] = r.step_time
            out.step_length[i] = r.step_length
        return out


def _reference(bp: Biped, st: StepSettings, metrics: bool, model: Biped) -> Plant:
    return ReferencePlant(bp, st)


def _compiled(bp: Biped, st: StepSettings, metrics: bool, model: Biped) -> Plant:
    """The closed form of eq. 8 (``sim.fast``); under a robot's ``hardware:`` all of eq. 2 at a
    fixed timestep, the controller's torques computed on ``model`` (``sim.fast.hwplant``)."""
    from .fast import CompiledPlant  # noqa: PLC0415 (numba is imported only when used)

    if not closed_form(st.simulator, st.hardware, st.max_slip):
        from .fast.hwplant import HardwarePlant  # noqa: PLC0415

        return HardwarePlant(bp, st, controller=model)
    return CompiledPlant.of(bp, st, work=metrics)


def _mujoco(bp: Biped, st: StepSettings, metrics: bool, model: Biped) -> Plant:
    """MuJoCo simulates ``bp``; its controller computes the torques on ``model`` (``sim.mujoco``)."""
    try:
        from .mujoco.plant import MujocoPlant  # noqa: PLC0415 (an optional extra)
    except ImportError:
        raise UserError("simulation.simulator: mujoco needs the mujoco extra: "
                        "pip install -e '.[mujoco]'") from None
    return MujocoPlant(bp, st, st.contact, controller=model)


#: simulation.simulator -> backend(simulated biped, settings, metrics, the controller's model)
BACKENDS: dict[str, Callable[[Biped, StepSettings, bool, Biped], Plant]] = {
    "reference": _reference,
    "fast": _compiled,
    "mujoco": _mujoco,
}


#: the two backends of the project's own plant (they agree to about 1e-11: the compiled map stands
#: for both); the others (MuJoCo) are other plants
OWN_BACKENDS = frozenset({"reference", "fast"})
#: the backends whose step takes a foothold height ``dh != 0`` (MuJoCo's scene is a flat floor)
TERRAIN_BACKENDS = OWN_BACKENDS
#: the backends whose step takes a push within it (``push=``), and how, in a summary's words, from
#: ``mujoco.push_pulse`` (s): the compiled plant jumps the rates, MuJoCo pushes over a pulse
#: (docs/robust-walking.md: a short pulse lifts MuJoCo's foot where the pinned one pulls)
PUSH_MODELS: dict[str, Callable[[float], str]] = {
    "fast": lambda pulse: "as an impulse on the torso, the stance foot pinned",
    "mujoco": lambda pulse: f"as a force pulse of {pulse * 1e3:g} ms on the torso",
}
PUSH_BACKENDS = frozenset(PUSH_MODELS)
#: what each backend is, in the words a summary uses for the plant a number was walked on
PLANT_NAMES = {"reference": "reference (scipy)", "fast": "compiled", "mujoco": "MuJoCo"}


def plant_name(simulator: str, tracking: str) -> str:
    """The plant of ``simulation.simulator`` under ``control.tracking``, as summaries name it: e.g.
    ``compiled, computed-torque``."""
    return f"{PLANT_NAMES.get(simulator, simulator)}, {tracking}"


#: the floor of the paper's rigid plants, which reports leave unsaid
PINNED = "the stance foot pinned"


def floor_name(simulation: SimulationConfig, mujoco: MujocoConfig) -> str:
    """The floor under the stance foot, as summaries name it: MuJoCo's (``mujoco.friction``), or
    the rigid plants' pinned foot, their friction cone (``simulation.friction``) and its sliding
    foot (``simulation.max_slip``)."""
    if simulation.simulator == "mujoco":
        return f"MuJoCo's floor, friction {mujoco.friction:g}"
    if simulation.friction is None:
        return PINNED
    slip = simulation.max_slip
    slide = "" if slip is None else f", the foot sliding on it (slip past {slip * 1e3:g} mm)"
    return f"a friction cone of {simulation.friction:g}{slide}"


def make_plant(bp: Biped, st: StepSettings, *, metrics: bool = False, model: Biped | None = None) -> Plant:
    """The plant of ``st.simulator`` simulating ``bp``. ``metrics``: the compiled backend also
    integrates each step's joint work and peak torques (about 30 % more per step; the others always
    do). ``model``: the robot the controller's computed torques assume (default ``bp``); the
    reference and compiled backends track their references exactly (eq. 8) and need no model."""
    try:
        backend = BACKENDS[st.simulator]
    except KeyError:
        raise ValueError(f"simulation.simulator: {st.simulator!r} is not one of "
                         f"{', '.join(BACKENDS)}") from None
    return backend(bp, st, metrics, bp if model is None else model)


__all__ = ["Plant", "ReferencePlant", "BACKENDS", "OWN_BACKENDS", "TERRAIN_BACKENDS", "PUSH_BACKENDS",
           "PUSH_MODELS", "PLANT_NAMES", "make_plant", "plant_name", "floor_name", "PINNED"]
