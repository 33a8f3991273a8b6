"""Closed-loop scenarios: the loop of ``scenarios.loop``, recorded step by step.

The fit only chooses the controls; every step is taken by the plant (``sim.plant``: the compiled or
the reference backend) from the full mid-stance state the previous step left, so the recorded error
is the real one-step deadbeat error.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..sim.plant import Plant
from ..sim.step import Trajectory
from .loop import CONTROLLER_STATUS, Controller, closed_loop


@dataclass(frozen=True)
class StepRecord:
    """One closed-loop step; ``error`` is simulated minus reference (rad/s)."""

    step: int
    measured_speed: float
    reference: float
    foot_placement: float
    push_off: float
    iterations: int
    predicted_next_speed: float
    simulated_next_speed: float
    error: float
    saturated: bool
    status: str
    mode: str
    microseconds: float
    fell_back: bool = False  # the refinement did not contract; a bracketed root finder decided
    hit_iteration_cap: bool = False
    valid_probability: float = math.nan  # the valid-region classifier at the chosen controls
    # controller.adapt: the map's error at this step (predicted - simulated) before and after the
    # controller learnt from it
    model_error_before: float = math.nan
    model_error_after: float = math.nan
    peak_torque: float = math.nan  # max |torque| over the four joints and the step (N m)
    joint_work: float = math.nan  # the joints' net work over the step (J)
    foothold_height: float = 0.0  # the next foothold's height over the stance foot (m)
    step_length: float = math.nan  # the simulated step (m, stance foot to the new stance foot)


@dataclass(frozen=True)
class ScenarioResult:
    name: str
    records: list[StepRecord]
    trajectories: list[Trajectory] = field(repr=False)
    failed: bool
    failure: str  # "" or the failure reason of the step that failed
    #: uneven ground: (steps + 1, 2) world (x, h) of each step's stance foot and the last landing
    footholds: np.ndarray | None = field(default=None, repr=False)

    @property
    def max_rel_error(self) -> float:
        """max |simulated - reference| / |reference| over the steps (NaN-free steps only)."""
        errs = [abs(r.error) / abs(r.reference) for r in self.records if math.isfinite(r.error)]
        return max(errs) if errs else math.nan

    @property
    def mean_iterations(self) -> float:
        return float(np.mean([r.iterations for r in self.records])) if self.records else math.nan

    @property
    def saturated_steps(self) -> int:
        return sum(r.saturated for r in self.records)


def run_closed_loop(plant: Plant, controller: Controller, start_speed: float,
                    references: Sequence[float], *, name: str = "scenario",
                    foot_placements: Sequence[float] | None = None,
                    heights: Sequence[float] | None = None, footholds: np.ndarray | None = None,
                    dense: bool = True) -> ScenarioResult:
    """Walk ``len(references)`` steps from mid-stance speed ``start_speed``.

    ``references[i]`` is the target for the mid-stance after step ``i``; ``foot_placements``, when
    given, fixes each step's foot placement (stepping stones) and the controller solves for push-off;
    ``heights`` (m) are the footholds' heights over each step's stance foot, which the controller sees.
    The loop stops cleanly at the first failed step and records why.
    """
    records: list[StepRecord] = []
    trajs: list[Trajectory] = []
    for st in closed_loop(plant, controller, start_speed, references,
                          foot_placements=foot_placements, heights=heights, dense=dense):
        d, r = st.decision, st.result
        nxt = r.next_speed if r is not None else math.nan
        records.append(StepRecord(
            step=st.index + 1, measured_speed=st.measured_speed, reference=st.reference,
            foot_placement=d.foot_placement, push_off=d.push_off, iterations=d.iterations,
            predicted_next_speed=d.predicted_next_speed, simulated_next_speed=nxt,
            error=nxt - st.reference, saturated=d.saturated,
            status=r.status if r is not None else CONTROLLER_STATUS, mode=d.mode,
            microseconds=d.microseconds, fell_back=d.fell_back,
            hit_iteration_cap=d.hit_iteration_cap, valid_probability=d.valid_probability,
            model_error_before=st.model_error_before, model_error_after=st.model_error_after,
            peak_torque=float(np.max(r.peak_torque)) if r is not None else math.nan,
            joint_work=r.joint_work if r is not None else math.nan, foothold_height=st.height,
            step_length=r.step_length if r is not None else math.nan))
        if not st.ok:
            return ScenarioResult(name, records, trajs, True, records[-1].status, footholds)
        if r.trajectory is not None:
            trajs.append(r.trajectory)
    return ScenarioResult(name, records, trajs, False, "", footholds)


def sinusoid_references(nominal: float, amplitude: float, period: float, steps: int) -> list[float]:
    """Figure 5's reference: ``nominal + amplitude sin(2 pi i / period)``, i = 1..steps."""
    return [nominal + amplitude * math.sin(2 * math.pi * (i + 1) / period) for i in range(steps)]


def random_stones(low: float, high: float, n: int, seed: int) -> list[float]:
    """Figure 6's foot placements: uniform in [low, high] (rad), seeded."""
    rng = np.random.default_rng(seed)
    return [float(x) for x in rng.uniform(low, high, n)]
