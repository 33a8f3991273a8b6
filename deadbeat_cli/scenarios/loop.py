"""The closed loop, once: measure the mid-stance speed -> decide the controls -> the plant steps.

``x_{k+1} = P(x_k, decide(s_k + noise_k, r_k), push_k)`` on the full mid-stance state ``x`` (eq. 9):
the controller sees the speed ``s = th1dot`` only (plus that step's sensor noise, and on uneven
ground the next foothold's height when it looks ahead), and every step is
taken by the plant (``sim.plant``, either backend) from the state the previous one left, with that
step's push. The scenarios (``scenarios.runner``) and the robustness walks (``robustness.walks``)
are both this loop; they differ only in what they record of it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from ..control.deadbeat import Decision
from ..control.footholds import ask
from ..sim.plant import Plant
from ..sim.step import StepResult

#: decide(measured speed, reference, fixed foot placement or None[, next foothold's height]) -> Decision
Controller = Callable[..., Decision]
#: status (failure name) of a step whose controller returned controls that are not finite numbers
CONTROLLER_STATUS = "controller"


@dataclass(frozen=True)
class LoopStep:
    """One pass of the loop. ``result`` is None when the controller's controls were not finite
    numbers (nothing was simulated; the loop stops there). ``model_error_before/after``: an adaptive
    controller's map error at this step (predicted - simulated) before and after it learnt it."""

    index: int  # 0-based
    speed: float  # the true mid-stance speed the step started from
    measured_speed: float  # what the controller saw
    reference: float
    decision: Decision
    result: StepResult | None
    model_error_before: float = math.nan
    model_error_after: float = math.nan
    height: float = 0.0  # the next foothold's height over the stance foot (m)

    @property
    def ok(self) -> bool:
        return self.result is not None and self.result.ok

    @property
    def inputs(self) -> np.ndarray:
        """The map's row of this step: (true speed, foot placement, push-off)."""
        return np.array([self.speed, self.decision.foot_placement, self.decision.push_off])


def closed_loop(plant: Plant, controller: Controller, start_speed: float,
                references: Sequence[float], *, foot_placements: Sequence[float] | None = None,
                noise: Sequence[float] | None = None, pushes: np.ndarray | None = None,
                heights: Sequence[float] | None = None, lookahead: bool = True,
                dense: bool = False, samples_per_phase: int = 60,
                stream: int = 0) -> Iterator[LoopStep]:
    """Walk from the mid-stance state of speed ``start_speed``, one step per entry of ``references``
    (the target of the mid-stance after that step); stop after the first step that fails.

    ``foot_placements`` fixes each step's foot placement (stepping stones: the controller solves for
    push-off); ``noise`` adds to each measured speed; ``pushes`` (steps, 3) is each step's torso push
    (impulse, height, time; ``sim.fast.NO_PUSH`` for none). ``heights`` is each step's next
    foothold height over the stance foot (m, uneven ground); the controller is told it
    (``lookahead``, as a camera would) or decides as if the ground were flat (blind). ``dense``
    records each step's trajectory. An adaptive controller (one with ``observe(inputs,
    next_speed)``) learns every flat-ground step that succeeds.
    A controller with a ``section_policy`` (``scenarios.sections``: ``policy(state, reference)``, its
    ``sections`` and ``min_remaining``) decides again within each step: the plant calls it at its
    sections (the paper's "multiple step-to-step maps along the trajectory"), on flat ground.
    A controller with ``sees_state(th, thd)`` is told the whole mid-stance state first (its speed
    as measured), as a robot reads it.
    On a plant with a robot's sensing (``hardware:``, ``StepResult.sensed``) the controller sees
    the estimate of the mid-stance speed, not the true one, and each step starts the sensing and
    actuation layer where the last one left it (``StepResult.carry``); its sensors draw from noise
    stream ``stream`` (``MujocoPlant.first_carry``: walks of different streams meet different noise).
    """
    th, thd = plant.mid_stance(float(start_speed))
    sensed = None  # under hardware: the estimate the last step ended on
    first = getattr(plant, "first_carry", None)
    carry = first(stream) if first is not None and stream else None
    observe = getattr(controller, "observe", None)
    sp = getattr(controller, "section_policy", None)
    rp = getattr(controller, "rescue_policy", None)
    sees = getattr(controller, "sees_state", None)
    for i, ref in enumerate(references):
        s = float(thd[1])
        measured = s if sensed is None else float(sensed[6])
        seen = measured if noise is None else measured + float(noise[i])
        fixed = None if foot_placements is None else float(foot_placements[i])
        dh = 0.0 if heights is None else float(heights[i])
        if sees is not None:  # what the robot reads at mid-stance, its speed as measured
            th_seen = np.array(th if sensed is None else sensed[:5], dtype=float)
            thd_seen = np.array(thd if sensed is None else sensed[5:], dtype=float)
            thd_seen[1] = seen
            sees(th_seen, thd_seen)
        d = ask(controller, seen, float(ref), fixed, dh if lookahead else 0.0)
        if not (math.isfinite(d.foot_placement) and math.isfinite(d.push_off)):
            yield LoopStep(i, s, seen, float(ref), d, None, height=dh)
            return
        within = {}
        if sp is not None and sp.sections and dh == 0.0:
            within = dict(sections=sp.sections, min_remaining=sp.min_remaining,
                          policy=lambda state, ref=float(ref): sp(state, ref))
        if rp is not None and dh == 0.0:
            within.update(b_sections=rp.sections, b_policy=rp)
        if carry is not None:
            within["carry"] = carry
        r = plant.step(th, thd, d.foot_placement, d.push_off,
                       push=None if pushes is None else pushes[i], dense=dense,
                       samples_per_phase=samples_per_phase, dh=dh, **within)
        step = LoopStep(i, s, seen, float(ref), d, r, height=dh)
        if observe is not None and r.ok and dh == 0.0:
            before, after = observe(step.inputs, r.next_speed)
            step = dataclasses.replace(step, model_error_before=before, model_error_after=after)
        yield step
        if not r.ok:
            return
        th, thd = r.th, r.thd
        sensed, carry = r.sensed, r.carry
