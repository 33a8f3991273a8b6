"""``MujocoPlant``: the ``Plant`` protocol (``sim.plant``) on MuJoCo, the third backend.

MuJoCo is the plant, not a re-statement of ours: the stance contact, the foot impact and the
push-off happen in MuJoCo's soft contacts and forces (no eq. 3), the controller is the one a robot
would run (references and eqs. 6-7 on the controller's model at the measured state, zero-order hold
at ``mujoco.control_rate``), and the failures are read from MuJoCo's state with the project's names
(``sim.step.Failure``) plus ``slip``. The timestep loop is compiled (``loop``), the strike resolved
inside its timestep. Only ``control.tracking: computed-torque`` makes sense here.

The recovery after the foot-strike (``b_sections``, ``b_policy``) is decided inside the compiled
loop, so its policy must say what the loop is to do (:func:`_recovery`): ``compiled(sections)`` ->
(mode, forced section, the maps' table, the legs), and after the step ``observed(times, records)``
(``scenarios.rescue.RescuePolicy``; ``learn.rescue.SeeSection`` and ``TakeRecovery``, the sampler's).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from ...config import MujocoConfig
from ...model.kinematics import Biped
from ..fast.hardware import carried_state, control_steps, fresh_state, noise_seed, warm_rows
from ..fast.hardware import settings_vector as hardware_vector
from ..fast.sections import N_SEC
from ..fast.tables import NO_PUSH, model_table
from ..points import MapValues, check_inputs, heights, map_values, step_inputs
from ..recovery import MAP_WIDTH, RECORD_WIDTH
from ..sections import SectionState
from ..step import Failure, StepResult, StepSettings, Trajectory, mid_stance_state
from .loop import (
    _C_CS,
    _C_DA,
    _C_DB,
    _C_DT,
    _C_FSLIP,
    _C_GRACE,
    _C_ISCALE,
    _C_KD,
    _C_KP,
    _C_LIFT,
    _C_LIM,
    _C_MATCH,
    _C_MINSW,
    _C_N,
    _C_OFF,
    _C_PULSE,
    _C_PUSHT,
    _C_SLIP,
    _C_TA,
    _C_TB,
    _C_TMAX,
    _C_UNLOAD,
    _C_ZSTAR,
    _G_C0,
    _G_C2,
    _G_L1,
    _G_L2,
    _G_R,
    _O_B_T,
    _O_FAIL,
    _O_FAIL_T,
    _O_LEN,
    _O_PEAK,
    _O_POWORK,
    _O_PUSH,
    _O_PWORK,
    _O_SENSED,
    _O_STEP_T,
    _O_SWING_T,
    _O_TH,
    _O_THD,
    _O_WORK,
    N_OUT,
    N_REC,
    UNLOADED_SHARE,
    step_kernel,
)
from .mjcf import mjcf_from_biped

#: how far below the floor the strike's shortened timestep puts the swing sphere (m), so that its
#: contact is active from the strike's first timestep whatever the rounding
STRIKE_DEPTH = 1e-9
#: no phase-B sections
_NO_SECTIONS = (np.zeros(0), np.zeros((0, 2, MAP_WIDTH)), np.zeros((0, 5)), np.zeros(2))
#: no phase-A sections: times, plan, stop after the last
_NO_A = (np.zeros(0), np.zeros((0, 2)), False)


def _recovery(b_sections, b_policy) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The loop's phase-B arrays (times, table, legs, mode) for ``b_policy`` at ``b_sections``."""
    if not b_sections:
        return _NO_SECTIONS
    compiled = getattr(b_policy, "compiled", None)
    if compiled is None:
        raise TypeError("b_policy: MuJoCo's loop decides inside the step; it takes a policy with "
                        "compiled(sections) (scenarios.rescue.RescuePolicy, learn.rescue.SeeSection, "
                        f"learn.rescue.TakeRecovery), not {type(b_policy).__name__}")
    times = np.asarray(b_sections, dtype=float)
    if np.any(np.diff(times) <= 0):
        raise ValueError(f"b_sections must increase, got {b_sections!r}")
    mode, forced, table, legs = compiled(tuple(float(t) for t in times))
    table = np.ascontiguousarray(table, dtype=float).reshape(-1, 2, MAP_WIDTH)
    if len(table) not in (0, len(times)):
        raise ValueError(f"b_policy: {len(table)} maps for {len(times)} sections")
    if len(table) == 0:
        table = np.zeros((len(times), 2, MAP_WIDTH))
    legs = np.ascontiguousarray(legs, dtype=float).reshape(-1, 5)
    return times, table, legs, np.array([mode, forced], dtype=float)


def _settings_vector(st: StepSettings, ms: MujocoConfig, weight: float) -> np.ndarray:
    if st.tracking != "computed-torque":
        raise ValueError("simulation.simulator: mujoco needs control.tracking: computed-torque (ideal "
                         "tracking cannot be reproduced with finite torques)")
    v = np.zeros(_C_N)
    v[_C_DT] = ms.timestep
    v[_C_CS] = control_steps(st.hardware, ms)
    v[_C_KP], v[_C_KD], v[_C_LIM] = st.kp, st.kd, st.torque_limit
    v[_C_TMAX], v[_C_MINSW] = st.max_phase_time, st.min_swing_time
    v[_C_LIFT], v[_C_SLIP], v[_C_GRACE] = ms.lift_off, ms.max_slip, ms.impact_window
    v[_C_OFF], v[_C_PULSE] = ms.torque_off_steps, ms.pulse_steps
    v[_C_ZSTAR] = -STRIKE_DEPTH
    v[_C_DA], v[_C_DB] = st.duration_a, st.duration_b
    v[_C_MATCH] = 1.0 if st.matched else 0.0
    v[_C_TA:_C_TA + 4] = st.target_a
    v[_C_TB:_C_TB + 4] = st.target_b
    v[_C_ISCALE] = st.impulse_scale
    v[_C_PUSHT] = ms.push_pulse
    v[_C_FSLIP] = int(Failure.SLIP)
    v[_C_UNLOAD] = UNLOADED_SHARE * weight
    return v


class MujocoPlant:
    """The biped ``biped`` in MuJoCo under the model's step settings ``settings`` (the controller's
    gains, references, failure times and push-off scale) and the contact settings ``mujoco``; the
    controller computes its torques on ``controller`` (default: ``biped``), the model it was given.

    Not thread-safe (one MuJoCo data per plant); it pickles as its inputs, and rebuilds MuJoCo's
    objects where it is unpickled (a worker process).
    """

    def __init__(self, biped: Biped, settings: StepSettings, mujoco_settings: MujocoConfig | None = None,
                 *, controller: Biped | None = None) -> None:
        self.biped = biped
        self.settings = settings
        self.mujoco = mujoco_settings or settings.contact  # checked by mjcf_from_biped
        self.controller = controller or biped
        self._build()

    def _build(self) -> None:
        self.xml = mjcf_from_biped(self.biped, self.mujoco)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        p = self.biped.params
        self._cfg = _settings_vector(self.settings, self.mujoco, p.total_mass * p.g)
        self._geo = np.empty(5)
        self._geo[[_G_L1, _G_L2, _G_C2, _G_R, _G_C0]] = [p.l1, p.l2, p.c2, self.mujoco.foot_radius, p.c0]
        self._tab = model_table(self.controller)
        cap = int(math.ceil(self.settings.max_phase_time / self.mujoco.timestep)) + 4
        self._rec = np.zeros((2, cap, N_REC))
        self._nrec = np.zeros(2, dtype=np.int64)
        self._out = np.empty(N_OUT)
        self._hv = hardware_vector(self.settings.hardware, self.mujoco)
        self._hw = not self.settings.hardware.ideal

    def __getstate__(self) -> dict:
        return {"biped": self.biped, "settings": self.settings, "mujoco": self.mujoco,
                "controller": self.controller}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._build()

    def _run(self, th: np.ndarray, thd: np.ndarray, alpha: float, push_off: float,
             push: np.ndarray, carry: np.ndarray | None = None,
             recovery: tuple = _NO_SECTIONS, within_a: tuple = _NO_A
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The step's output row, the hardware layer's state after it (a copy of ``carry``, or
        a walk's first state) and the phase-B sections' records (``recovery``: :func:`_recovery`).
        ``within_a``: the phase-A sections' times, plan and whether to stop after the last
        (``loop`` module docstring); their record is ``self._astate``."""
        d = self.data
        hs = carried_state(self._hv, carry)
        times, table, legs, mode = recovery
        records = np.zeros((len(times), RECORD_WIDTH))
        atimes, aplan, astop = within_a
        self._astate = np.zeros((len(atimes) + 1, N_SEC))
        step_kernel(self.model._address, d._address, d.qpos, d.qvel, d.qacc, d.qacc_warmstart, d.ctrl,
                    d.xfrc_applied, self._cfg, self._geo, self._tab, th, thd, float(alpha),
                    float(push_off), push, self._out, self._rec, self._nrec, self._hv, hs,
                    noise_seed(self.settings.hardware, hs) if self._hw else 0, times, table, legs, mode,
                    records, d.sensordata, atimes, aplan, self._astate, bool(astop))
        return self._out.copy(), hs, records

    def first_carry(self, walk: int) -> np.ndarray | None:
        """A walk's first ``carry`` with its sensors on noise stream ``walk`` (``hardware:``; None
        on a plant without a robot's sensing, where there is nothing to carry)."""
        return fresh_state(self._hv, walk) if self._hw else None

    def _result(self, row: np.ndarray, trajectory: Trajectory | None = None,
                carry: np.ndarray | None = None) -> StepResult:
        failure = Failure(int(row[_O_FAIL]))
        ok = failure == 0
        hw = self._hw and ok
        nan5 = np.full(5, np.nan)
        return StepResult(
            failure=failure, th=row[_O_TH:_O_TH + 5].copy() if ok else nan5,
            thd=row[_O_THD:_O_THD + 5].copy() if ok else nan5.copy(),
            step_time=float(row[_O_STEP_T]), swing_time=float(row[_O_SWING_T]),
            phase_b_time=float(row[_O_B_T]), step_length=float(row[_O_LEN]),
            push_off_impulse=row[_O_PUSH:_O_PUSH + 2].copy(), failure_time=float(row[_O_FAIL_T]),
            peak_torque=row[_O_PEAK:_O_PEAK + 4].copy(), joint_work=float(row[_O_WORK]),
            positive_work=float(row[_O_PWORK]), push_off_work=float(row[_O_POWORK]),
            trajectory=trajectory, sensed=row[_O_SENSED:_O_SENSED + 10].copy() if hw else None,
            carry=carry if hw else None)

    def _recorded(self, k: int) -> np.ndarray:
        """The last step's recorded rows of phase ``k`` (``loop.N_REC`` columns)."""
        return self._rec[k, :int(self._nrec[k])]

    def contact_record(self) -> dict[str, np.ndarray]:
        """The last step's stance foot at every timestep, failed or not: ``t`` (s after
        mid-stance), ``phase`` (0: A, 1: B), ``x`` (its calf end, m), ``force`` (its normal force
        over the timestep before, N, from its sole's touch sensor) and ``height`` (its sphere's
        bottom above the floor, m; below zero it is pressed in)."""
        parts = [self._recorded(k) for k in range(2)]
        rows = np.concatenate(parts)
        phase = np.concatenate([np.full(len(r), k) for k, r in enumerate(parts)])
        return {"t": rows[:, 0].copy(), "phase": phase, "x": rows[:, 15].copy(), "force": rows[:, 16].copy(),
                "height": rows[:, 17].copy()}

    def _trajectory(self, samples_per_phase: int) -> Trajectory:
        parts = []
        for k in range(2):
            rows = self._recorded(k)
            if len(rows) == 0:
                continue
            pick = np.unique(np.round(np.linspace(0, len(rows) - 1, min(samples_per_phase, len(rows))))
                             .astype(int))
            rows = rows[pick]
            parts.append(dict(t=rows[:, 0], th=rows[:, 1:6], thd=rows[:, 6:11], torque=rows[:, 11:15],
                              phase=np.full(len(rows), k), stance_x=rows[:, 15]))
        return Trajectory(**{key: np.concatenate([p[key] for p in parts]) for key in parts[0]})

    def step(self, th: np.ndarray, thd: np.ndarray, foot_placement: float, push_off: float, *,
             push: np.ndarray | None = None, dense: bool = False,
             samples_per_phase: int = 120, dh: float = 0.0, carry: np.ndarray | None = None,
             sections: Sequence[float] = (), policy: Callable[[SectionState], tuple[float, float] | None]
             | None = None, min_remaining: float = 0.05,
             b_sections: tuple[float, ...] | None = None, b_policy=None) -> StepResult:
        """One step (eq. 9) from the full mid-stance state ``(th, thd)`` (stance foot on the floor at
        x = 0, rolling); ``push_off`` is the fraction of M sqrt(g L) of the model (``sim.step``),
        ``push`` an external push (impulse N s forward, height above the hip m, time after
        mid-stance s) as a ``mujoco.push_pulse`` force pulse on the torso. ``dense``: the
        trajectory at every timestep, thinned to ``samples_per_phase`` per phase. ``carry``: the
        previous step's ``StepResult.carry`` under ``hardware:`` (None: a walk's first step).
        ``sections`` (s after mid-stance) with a ``policy``: at each the policy sees the
        controller's reading (:class:`~deadbeat_cli.sim.sections.SectionState`, the start state
        the reading at mid-stance) and may re-plan the rest of phase A to a new foot placement
        (from that reading, lasting at least ``min_remaining`` s) and the push-off; the step is run
        again with the re-plan, the same up to the section (:meth:`_within_a`). While no section
        re-plans the step is the one without sections, bit for bit. ``b_sections``, ``b_policy``:
        the recovery's phase-B sections (s after the strike) and its policy, decided inside the
        loop (module docstring)."""
        th, thd, pu = step_inputs(th, thd, push, foot_placement=foot_placement, push_off=push_off)
        _flat_only(np.array([dh], dtype=float))
        recovery = _recovery(b_sections, b_policy)
        args = (np.ascontiguousarray(th), np.ascontiguousarray(thd))
        if sections and policy is not None:
            row, hs, records = self._within_a(*args, foot_placement, push_off, np.ascontiguousarray(pu),
                                              carry, recovery, sections, policy, min_remaining)
        else:
            row, hs, records = self._run(*args, foot_placement, push_off, np.ascontiguousarray(pu),
                                         carry, recovery)
        observed = getattr(b_policy, "observed", None)
        if b_sections and observed is not None:
            observed(recovery[0], records)
        tr = self._trajectory(samples_per_phase) if dense and row[_O_FAIL] == 0 else None
        return self._result(row, tr, hs)

    def _within_a(self, th, thd, alpha, push_off, push, carry, recovery, sections, policy,
                  min_remaining) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The step under ``policy`` at the phase-A ``sections``: one run records the reading at
        each; wherever the policy answers a new plan the step runs again from the start with the
        plans so far (MuJoCo and the sensors' noise are deterministic, so the run is the same up
        to that section's tick), and the sections after it are read from the new run (the section
        policy of ``scenarios.sections`` re-plans once a step, so at most two runs)."""
        times = np.array(sorted(float(t) for t in sections))
        plan = np.full((len(times), 2), np.nan)
        plan[:, 1] = float(min_remaining)
        a, p = float(alpha), float(push_off)  # the plan in force
        result = self._run(th, thd, alpha, p, push, carry, recovery, (times, plan, False))
        start = self._astate[-1]
        replanned = False
        for k, t in enumerate(times):
            sec = self._astate[k]
            if sec[N_SEC - 1] != 1.0:
                break
            new = policy(SectionState(k, float(t), sec[0:5].copy(), sec[5:10].copy(), a, p, replanned,
                                      start[0:5].copy(), start[5:10].copy()))
            if new is None:
                continue
            a, p = float(new[0]), float(new[1])
            plan[k, 0] = a
            replanned = True
            result = self._run(th, thd, alpha, p, push, carry, recovery, (times, plan, False))
        return result

    def _states_at(self, th, thd, alpha, push, t_sec, plan_to=None, push_off=0.0,
                   min_remaining=0.05, stop=True) -> tuple[np.ndarray, np.ndarray]:
        """(output row, the reading at phase-A time ``t_sec`` (``N_SEC``)) of the step from (th, thd)
        to ``alpha``, re-planned there to ``plan_to`` (None: kept); ``stop``: end at the section."""
        plan = np.array([[np.nan if plan_to is None else float(plan_to), float(min_remaining)]])
        row, _, _ = self._run(np.ascontiguousarray(th, dtype=float), np.ascontiguousarray(thd, dtype=float),
                              float(alpha), float(push_off), np.ascontiguousarray(push, dtype=float), None,
                              _NO_SECTIONS, (np.array([float(t_sec)]), plan, stop))
        return row, self._astate[0].copy()

    def undisturbed_section(self, th: np.ndarray, thd: np.ndarray, foot_placement: float,
                            t_sec: float) -> np.ndarray | None:
        """The reading at section time ``t_sec`` (``N_SEC`` row) of the undisturbed step from the
        mid-stance state (th, thd) to ``foot_placement`` (a walk's first sensing under
        ``hardware:``); None where phase A ends first (``sim.fast.CompiledPlant``'s)."""
        _, sec = self._states_at(th, thd, foot_placement, NO_PUSH, t_sec)
        return sec if sec[N_SEC - 1] == 1.0 else None

    def section_states(self, inputs: np.ndarray, t_sec: float,
                       pushes: np.ndarray | None = None) -> np.ndarray:
        """The reading at section time ``t_sec`` of one step per row of ``inputs`` (N, 2: mid-stance
        speed, foot placement) from the 1-D map's mid-stance state, with the push of the same row
        (N, ``N_SEC``; ``sim.fast.CompiledPlant``'s)."""
        x = np.atleast_2d(np.asarray(inputs, dtype=float))
        pu = _push_rows(pushes, len(x))
        return np.array([self._states_at(*self.mid_stance(r[0]), r[1], pu[i], t_sec)[1]
                         for i, r in enumerate(x)]).reshape(len(x), N_SEC)

    def section_rows(self, inputs: np.ndarray, t_sec: float, pushes: np.ndarray | None = None,
                     min_remaining: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
        """Steps re-planned at ``t_sec``, one per row of ``inputs`` (N, 4: mid-stance speed, the
        mid-stance plan's foot placement, the section's foot placement and push-off), with the push
        of the same row: (output rows (N, N_OUT), readings (N, N_SEC); ``sim.fast.CompiledPlant``'s)."""
        x = np.atleast_2d(np.asarray(inputs, dtype=float))
        pu = _push_rows(pushes, len(x))
        rows = [self._states_at(*self.mid_stance(r[0]), r[1], pu[i], t_sec, plan_to=r[2], push_off=r[3],
                                min_remaining=min_remaining, stop=False) for i, r in enumerate(x)]
        return (np.array([o for o, _ in rows]).reshape(len(x), N_OUT),
                np.array([s for _, s in rows]).reshape(len(x), N_SEC))

    def mid_stance(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """The 1-D map's mid-stance state (``sim.step.mid_stance_state``)."""
        return mid_stance_state(self.settings, speed)

    def rows(self, inputs: np.ndarray) -> np.ndarray:
        """Raw output rows (N, ``loop.N_OUT``) of one step per (speed, foot placement, push-off) row;
        under ``hardware:`` with ``warm_start`` each from where a walking step with the row's
        controls ends, its speed set to the row's (a row whose first step fails starts fresh)."""
        x = check_inputs(inputs)
        _flat_only(heights(x))

        def run(th, thd, row, carry):
            out, hs, _ = self._run(th, thd, row[1], row[2], NO_PUSH, carry)
            return out, hs

        return warm_rows(run, self.mid_stance, x, self._hw and self.settings.hardware.warm_start, _O_FAIL,
                         _O_TH, _O_THD, N_OUT)

    def evaluate(self, inputs: np.ndarray) -> MapValues:
        """The step-to-step map (eq. 10) at each row of ``inputs`` (N, 3)."""
        return map_values(self.rows(inputs), _O_FAIL, _O_THD, _O_STEP_T, _O_LEN)


def _push_rows(pushes: np.ndarray | None, n: int) -> np.ndarray:
    """``n`` push rows (impulse, height, time): ``pushes`` or none."""
    if pushes is None:
        return np.tile(NO_PUSH, (n, 1))
    pu = np.atleast_2d(np.asarray(pushes, dtype=float))
    if pu.shape != (n, 3):
        raise ValueError(f"pushes: shape {pu.shape}, expected ({n}, 3)")
    return pu


def _flat_only(dh: np.ndarray) -> None:
    """The MuJoCo scene is a flat floor: a foothold height other than 0 is refused."""
    if np.any(dh != 0.0):
        raise ValueError("a foothold height (dh != 0) needs simulation.simulator: fast or reference")


def mujoco_plant(bp: Biped, st: StepSettings, metrics: bool = False, *,
                 mujoco_settings: MujocoConfig | None = None, controller: Biped | None = None
                 ) -> MujocoPlant:
    """The ``mujoco`` entry of ``sim.plant.BACKENDS`` (``metrics`` is always on: the loop tracks the
    peak torques and the work anyway)."""
    return MujocoPlant(bp, st, mujoco_settings, controller=controller)


__all__ = ["MujocoPlant", "mujoco_plant", "STRIKE_DEPTH"]
