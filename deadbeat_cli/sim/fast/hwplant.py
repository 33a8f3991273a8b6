""":class:`HardwarePlant`: the compiled rigid plant under ``hardware:`` (``hwloop``), the ``fast``
backend of ``sim.plant`` when the config's hardware is not ideal or its stance foot slides
(``simulation.max_slip``).

It has the ``Plant`` protocol of MuJoCo's plant (``sim.mujoco.plant``): a walk's sensors, filters,
delay line and motors run on from one step to the next (``StepResult.carry``), the controller's
estimate of the next mid-stance is ``StepResult.sensed``, and a sampled row starts where a walking
step ends (``hardware.warm_start``). Decisions within the step (sections) are not taken here: the
config refuses them with this plant.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ...model.kinematics import Biped
from ..points import MapValues, check_inputs, map_values, step_inputs
from ..step import StepResult, StepSettings, mid_stance_state
from .hardware import carried_state, control_steps, fresh_state, noise_seed, warm_rows
from .hardware import settings_vector as hardware_vector
from .hwloop import N_REC, hardware_step
from .plant import _picks, _result, _trajectory
from .tables import _O_FAIL, _O_LEN, _O_STEP_T, _O_TH, _O_THD, N_OUT, NO_PUSH, model_table, settings_vector


class HardwarePlant:
    """The biped ``biped`` (its friction cone, ``simulation.friction``, on which its stance foot may
    slide, ``simulation.max_slip``: ``hwloop``) under the step settings
    ``settings`` and their ``hardware:``; the controller computes its torques on ``controller``
    (default: ``biped``), the model it was given. Not thread-safe (one set of buffers)."""

    def __init__(self, biped: Biped, settings: StepSettings, *, controller: Biped | None = None) -> None:
        if settings.tracking != "computed-torque":
            raise ValueError("hardware: needs control.tracking: computed-torque (ideal tracking resets "
                             "the joints by impulsive torques, which no motor gives)")
        if settings.hardware.ideal and settings.max_slip is None:
            raise ValueError("hardware: ideal on a pinned foot; the compiled plant's closed form "
                             "(CompiledPlant) is exact")
        self.biped = biped
        self.settings = settings
        self.controller = controller or biped
        hw, ms = settings.hardware, settings.contact
        self._tab = model_table(biped, settings.friction, settings.max_slip)
        self._mtab = model_table(self.controller)
        self._cfg = settings_vector(settings, work=True)
        self._hv = hardware_vector(hw, ms)
        self._dt = ms.timestep
        self._cs = control_steps(hw, ms)
        cap = int(math.ceil(settings.max_phase_time / self._dt)) + 4
        self._rec = np.zeros((2, cap, N_REC))
        self._nrec = np.zeros(2, dtype=np.int64)

    def _run(self, th: np.ndarray, thd: np.ndarray, alpha: float, push_off: float, push: np.ndarray,
             dh: float, carry: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The step's output row (``tables.N_OUT``), the layer's state after it and the estimate."""
        hs = carried_state(self._hv, carry)
        out = np.empty(N_OUT)
        sensed = np.empty(10)
        hardware_step(self._tab, self._mtab, self._cfg, self._hv, hs, self._dt, self._cs,
                      noise_seed(self.settings.hardware, hs), np.ascontiguousarray(th, dtype=float),
                      np.ascontiguousarray(thd, dtype=float), float(alpha), float(push_off),
                      np.ascontiguousarray(push, dtype=float), float(dh), out, sensed, self._rec,
                      self._nrec)
        return out, hs, sensed

    def first_carry(self, walk: int) -> np.ndarray:
        """A walk's first ``carry``, its sensors on noise stream ``walk`` (``MujocoPlant.first_carry``)."""
        return fresh_state(self._hv, walk)

    def step(self, th: np.ndarray, thd: np.ndarray, foot_placement: float, push_off: float, *,
             push: np.ndarray | None = None, dense: bool = False, samples_per_phase: int = 120,
             dh: float = 0.0, carry: np.ndarray | None = None) -> StepResult:
        """One step (eq. 9) from the full mid-stance state ``(th, thd)`` onto a foothold ``dh`` (m),
        ``push`` an impulse on the torso (N s forward, height above the hip m, time after
        mid-stance s), ``carry`` the last step's ``StepResult.carry`` (None: a walk's first step);
        ``dense`` adds the trajectory at every timestep, thinned to ``samples_per_phase``."""
        th, thd, pu = step_inputs(th, thd, push, foot_placement=foot_placement, push_off=push_off, dh=dh)
        out, hs, sensed = self._run(th, thd, foot_placement, push_off, pu, dh, carry)
        ok = out[_O_FAIL] == 0
        tr = None
        if dense and ok:
            picks = _picks(self._nrec, samples_per_phase)
            tr = _trajectory([self._rec[k, :int(self._nrec[k])][picks[k]] for k in range(2)],
                             float(out[_O_LEN]))
        return dataclasses.replace(_result(out, tr), sensed=sensed if ok else None, carry=hs if ok else None)

    def mid_stance(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """The 1-D map's mid-stance state (``sim.step.mid_stance_state``)."""
        return mid_stance_state(self.settings, speed)

    def rows(self, inputs: np.ndarray) -> np.ndarray:
        """Raw output rows (N, ``tables.N_OUT``) of one step per (speed, foot placement, push-off[,
        foothold height]) row, each from where a walking step with its controls ends
        (``hardware.warm_start``; :func:`hardware.warm_rows`)."""
        x = check_inputs(inputs)

        def run(th, thd, row, carry):
            out, hs, _ = self._run(th, thd, row[1], row[2], NO_PUSH, 0.0 if len(row) < 4 else row[3], carry)
            return out, hs

        return warm_rows(run, self.mid_stance, x, self.settings.hardware.warm_start, _O_FAIL, _O_TH, _O_THD,
                         N_OUT)

    def evaluate(self, inputs: np.ndarray) -> MapValues:
        """The step-to-step map (eq. 10) at each row of ``inputs`` (N, 3 or 4)."""
        return map_values(self.rows(inputs), _O_FAIL, _O_THD, _O_STEP_T, _O_LEN)


__all__ = ["HardwarePlant"]
