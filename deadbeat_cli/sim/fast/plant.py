"""The Python face of the compiled simulator: :class:`CompiledPlant` (the ``fast`` backend of
``sim.plant``), :class:`PushedSteps`, and the functions of the 1-D map by it."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ...model.kinematics import Biped
from ..points import MapValues, check_inputs, step_inputs
from ..sections import SectionState
from ..step import Failure, StepResult, StepSettings, Trajectory
from .batch import _batch, _batch_state, _dense_rows, _dense_step, _pick_index
from .sections import (
    N_SEC,
    _b_section_states,
    _batch_section_states,
    _batch_sections,
    _dense_plan_step,
    _initial_vector,
    _plan_rows,
    _replan_at,
    _section_state,
)
from .step import _mid_stance
from .tables import (
    _CTRL,
    _F_OK,
    _N_PH,
    _O_B_T,
    _O_FAIL,
    _O_FAIL_T,
    _O_IMP,
    _O_LEN,
    _O_MARGIN,
    _O_PEAK,
    _O_POWORK,
    _O_PUSH,
    _O_PUSHED,
    _O_PWORK,
    _O_STEP_T,
    _O_SWING_T,
    _O_TH,
    _O_THD,
    _O_WORK,
    _S_DTC,
    _S_KD,
    _S_KP,
    _S_TMAX,
    MARGINS,
    NO_PUSH,
    model_table,
    settings_vector,
)
from .tracking import _replan_vector


def _check_finite(name: str, x: float) -> None:
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x!r}")


def _result(row: np.ndarray, trajectory: Trajectory | None = None) -> StepResult:
    failure = Failure(int(row[_O_FAIL]))
    ok = failure == Failure.OK
    nan5 = np.full(5, np.nan)
    return StepResult(
        failure=failure,
        th=row[_O_TH:_O_TH + 5].copy() if ok else nan5,
        thd=row[_O_THD:_O_THD + 5].copy() if ok else nan5.copy(),
        step_time=float(row[_O_STEP_T]), swing_time=float(row[_O_SWING_T]),
        phase_b_time=float(row[_O_B_T]), step_length=float(row[_O_LEN]),
        impact_impulse=row[_O_IMP:_O_IMP + 2].copy(), push_off_impulse=row[_O_PUSH:_O_PUSH + 2].copy(),
        failure_time=float(row[_O_FAIL_T]), peak_torque=row[_O_PEAK:_O_PEAK + 4].copy(),
        joint_work=float(row[_O_WORK]), positive_work=float(row[_O_PWORK]),
        push_off_work=float(row[_O_POWORK]), trajectory=trajectory,
    )


def _picks(counts: np.ndarray, samples_per_phase: int) -> list[np.ndarray]:
    """Which of each phase's ``counts[k]`` dense samples a ``Trajectory`` keeps: about
    ``samples_per_phase`` evenly spread ones, the phase's end included."""
    return [np.unique(np.round(np.linspace(0, n - 1, min(samples_per_phase, n))).astype(int))
            for n in (int(c) for c in counts)]


def _trajectory(phases: Sequence[np.ndarray], step_length: float) -> Trajectory:
    """Each phase's kept dense samples (:func:`_picks`; rows of t, th 5, thd 5, tau 4 in the phase's
    own labelling and time) as one ``Trajectory``."""
    parts = []
    t_off = 0.0
    for k, rows in enumerate(phases):
        if len(rows) == 0:
            continue
        parts.append(dict(t=rows[:, 0] + t_off, th=rows[:, 1:6], thd=rows[:, 6:11],
                          torque=rows[:, 11:15], phase=np.full(len(rows), k),
                          stance_x=np.full(len(rows), 0.0 if k == 0 else step_length)))
        t_off += rows[-1, 0]
    return Trajectory(**{key: np.concatenate([p[key] for p in parts]) for key in parts[0]})


#: ``pushes`` of the compiled batches meaning "no push in any row"
_NO_PUSHES = np.empty((0, 3))


def _rows(x: np.ndarray, width: int, name: str) -> np.ndarray:
    a = np.ascontiguousarray(np.asarray(x, dtype=float)).reshape(-1, width)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite")
    return a


def fast_step_from_speed(bp: Biped, st: StepSettings, speed: float, foot_placement: float,
                         push_off: float, *, dh: float = 0.0, **kw: float) -> StepResult:
    """The 1-D step-to-step map (eq. 10) by the fast simulator; like ``sim.step.step_from_speed``.

    ``push_off`` is the fraction of M sqrt(g L), ``dh`` the next foothold's height (m). No dense
    trajectory. ``kw`` go to :func:`settings_vector` (``rtol``, ``atol``, ``hmax``, ``dt_check``,
    ``work``).
    """
    _check_finite("mid_stance_speed", speed)
    _check_finite("foot_placement", foot_placement)
    _check_finite("push_off", push_off)
    _check_finite("dh", dh)
    x = np.array([[speed, foot_placement, push_off, dh]], dtype=float)
    return _result(_batch(model_table(bp, st.friction), settings_vector(st, **kw), x, _NO_PUSHES)[0])


@dataclass(frozen=True, eq=False)
class CompiledPlant:
    """One biped (``model_table``) under one set of step settings (``settings_vector``), stepped by
    the compiled kernels; a mismatched plant is another biped under the model's settings.

    The compiled backend of the plant: :meth:`step` from a full mid-stance state is the
    counterpart of :func:`deadbeat_cli.sim.step.simulate_step`, :meth:`evaluate` of
    ``sim.batch.evaluate_points``.
    """

    table: np.ndarray
    settings: np.ndarray

    @classmethod
    def of(cls, bp: Biped, st: StepSettings, **kw: float) -> CompiledPlant:
        return cls(model_table(bp, st.friction), settings_vector(st, **kw))

    def _pushes(self, pushes: np.ndarray | None, n: int) -> np.ndarray:
        if pushes is None:
            return _NO_PUSHES
        pu = _rows(pushes, 3, "pushes")
        if len(pu) != n:
            raise ValueError(f"pushes: {len(pu)} rows for {n} steps")
        return pu

    def mid_stance(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """The 1-D map's mid-stance state (``sim.step.mid_stance_state``)."""
        th = np.empty(5)
        thd = np.empty(5)
        _mid_stance(self.settings, float(speed), th, thd)
        return th, thd

    def rows(self, inputs: np.ndarray, pushes: np.ndarray | None = None) -> np.ndarray:
        """Raw (N, N_OUT) rows of one step per row of ``inputs`` (N, 3: mid-stance speed, foot
        placement, push-off; N, 4: and the foothold height) from the 1-D map's mid-stance state,
        with the push of the same row of ``pushes`` (N, 3: impulse N s, + forward; height above
        the hip m; time after mid-stance s; None: no push). Under computed torque a push knocks the
        controlled joints off their references (``_push``) and the next mid-stance state is off
        the 1-D map's section: see :meth:`state_steps`."""
        a = np.asarray(inputs)
        x = _rows(inputs, 4 if a.ndim == 2 and a.shape[1] == 4 else 3, "inputs")
        return _batch(self.table, self.settings, x, self._pushes(pushes, len(x)))

    def failure_margins(self, inputs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each row's failure code and its :data:`MARGINS` (N, 4; NaN where the step ended first):
        how far the step kept from a flight or a short swing, which a pass/fail outcome does not
        say (``learn.viability.MarginClassifier``)."""
        out = self.rows(inputs)
        return out[:, _O_FAIL].astype(np.int64), out[:, _O_MARGIN:_O_MARGIN + len(MARGINS)].copy()

    def steps(self, inputs: np.ndarray, pushes: np.ndarray | None = None) -> PushedSteps:
        """:meth:`rows` as a ``PushedSteps``."""
        return PushedSteps.of(self.rows(inputs, pushes))

    def state_steps(self, states: np.ndarray, controls: np.ndarray,
                    pushes: np.ndarray | None = None) -> PushedSteps:
        """:meth:`state_rows` (full mid-stance states, N x 10) as a ``PushedSteps``."""
        return PushedSteps.of(self.state_rows(states, controls, pushes))

    def evaluate(self, inputs: np.ndarray) -> MapValues:
        """The step-to-step map (eq. 10) at each row of ``inputs`` (N, 3 or 4 with the foothold
        height), in one compiled call."""
        r = self.steps(check_inputs(inputs))
        return MapValues(next_speed=r.next_speed, failure=r.failure, step_time=r.step_time,
                         step_length=r.step_length)

    def state_rows(self, states: np.ndarray, controls: np.ndarray,
                   pushes: np.ndarray | None = None) -> np.ndarray:
        """Raw (N, N_OUT) rows of one step per row of ``states`` (N, 10: the mid-stance angles and
        rates, any of them) with ``controls`` (N, 2: foot placement, push-off)."""
        x = _rows(states, 10, "mid-stance states")
        u = _rows(controls, 2, "controls")
        if len(u) != len(x):
            raise ValueError(f"controls: {len(u)} rows for {len(x)} states")
        return _batch_state(self.table, self.settings, x, u, self._pushes(pushes, len(x)))

    def _plan(self, th: np.ndarray, thd: np.ndarray, foot_placement: float, push_off: float,
              push: np.ndarray, sections: Sequence[float],
              policy: Callable[[SectionState], tuple[float, float] | None],
              min_remaining: float) -> tuple[np.ndarray, np.ndarray, int, float]:
        """Phase A's plan history after the policy's decisions at ``sections`` (in time order; one
        after the foot-strike, or not after the last switch, is skipped): (reference vectors,
        switch times, count, final push-off)."""
        times = sorted(float(t) for t in sections)
        phh = np.empty((1 + len(times), _N_PH))
        tsw = np.zeros(1 + len(times))
        _initial_vector(self.settings, th, thd, float(foot_placement), phh[0])
        m, a, p = 1, float(foot_placement), float(push_off)
        sec = np.empty(N_SEC)
        for k, t in enumerate(times):
            if not t > tsw[m - 1]:
                continue
            _section_state(self.table, self.settings, th, thd, phh, tsw, m, t, push, sec)
            if sec[N_SEC - 1] == 0.0:  # phase A ended first: so it did for every later section
                break
            new = policy(SectionState(k, t, sec[0:5].copy(), sec[5:10].copy(), a, p, m > 1,
                                      th.copy(), thd.copy()))
            if new is None:
                continue
            a_new, p_new = float(new[0]), float(new[1])
            _check_finite("section foot_placement", a_new)
            _check_finite("section push_off", p_new)
            if a_new != a:
                _replan_at(self.settings, sec, t, a_new, float(min_remaining), phh[m])
                tsw[m] = t
                m += 1
                a = a_new
            p = p_new
        return phh, tsw, m, p

    def step(self, th: np.ndarray, thd: np.ndarray, foot_placement: float, push_off: float, *,
             push: np.ndarray | None = None, dense: bool = False,
             samples_per_phase: int = 120, sections: Sequence[float] = (),
             policy: Callable[[SectionState], tuple[float, float] | None] | None = None,
             min_remaining: float = 0.05, dh: float = 0.0, b_sections: Sequence[float] = (),
             b_policy: Callable[[SectionState], Sequence[tuple[np.ndarray, float]] | None] | None = None
             ) -> StepResult:
        """One step (eq. 9) from the full mid-stance state (th, thd) onto a foothold ``dh`` (m) above
        the stance foot; like ``simulate_step``, with the peak joint torques and (with ``work=True``
        settings) the joints' work. ``dense`` adds the trajectory, sampled on the event-check grid.

        ``sections`` (s after mid-stance) with a ``policy``: the integration stops at each section
        of phase A, the policy sees its :class:`~deadbeat_cli.sim.sections.SectionState` and
        returns a new (foot placement, push-off) or None; a new foot placement re-plans the rest of
        phase A from the actual state (continuous in position, rate and acceleration; ending at
        phase A's reference end, at least ``min_remaining`` s later), a new push-off acts at
        foot-strike. While no section changes the plan the step is the one without sections, bit
        for bit."""
        th, thd, _ = step_inputs(th, thd, foot_placement=foot_placement, push_off=push_off, dh=dh)
        pu = NO_PUSH if push is None else self._pushes(push, 1)[0]
        within_a = bool(sections) and policy is not None
        within_b = bool(b_sections) and b_policy is not None
        if (within_a or within_b) and dh != 0.0:
            raise ValueError("decisions within the step (sections) are on flat ground only (dh = 0)")
        if within_a or within_b:
            if within_a:
                phh, tsw, m, p = self._plan(th, thd, foot_placement, push_off, pu, sections, policy,
                                            min_remaining)
            else:
                phh, tsw, m, p = np.empty((1, _N_PH)), np.zeros(1), 1, float(push_off)
                _initial_vector(self.settings, th, thd, float(foot_placement), phh[0])
            phbh, tbsw, mb = (self._plan_b(th, thd, phh, tsw, m, p, pu, b_sections, b_policy) if within_b
                              else (np.empty((1, _N_PH)), np.zeros(1), 0))
            if m > 1 or mb > 0:
                return self._planned_step(th, thd, phh, tsw, m, p, pu, dense, samples_per_phase,
                                          phbh, tbsw, mb)
            push_off = p  # only the push-off changed: phase A is the mid-stance plan's
        if not dense:
            u = np.array([[foot_placement, push_off, dh]])
            return _result(_batch_state(self.table, self.settings, np.concatenate([th, thd])[None],
                                        u, pu[None])[0])
        cap = int(math.ceil(self.settings[_S_TMAX] / self.settings[_S_DTC])) + 64
        out, rec, counts, phs = _dense_step(self.table, self.settings, th.copy(), thd.copy(),
                                            float(foot_placement), float(push_off), pu, cap, float(dh))
        tr = None
        if out[_O_FAIL] == _F_OK:
            tr = _trajectory(_dense_rows(self.table, phs, rec, _picks(counts, samples_per_phase)),
                             float(out[_O_LEN]))
        return _result(out, tr)


    def undisturbed_section(self, th: np.ndarray, thd: np.ndarray, foot_placement: float,
                            t_sec: float) -> np.ndarray | None:
        """The state at section time ``t_sec`` (N_SEC row) of the undisturbed step from the full
        mid-stance state (th, thd) under the mid-stance plan to ``foot_placement``; None where phase
        A ends first. What a model predicts at a section when the step starts off the 1-D map's
        section (computed torque after a pushed step), where ``learn.sections.UndisturbedSection``
        does not apply."""
        th = np.asarray(th, dtype=float)
        thd = np.asarray(thd, dtype=float)
        phh = np.empty((1, _N_PH))
        _initial_vector(self.settings, th, thd, float(foot_placement), phh[0])
        sec = np.empty(N_SEC)
        _section_state(self.table, self.settings, th, thd, phh, np.zeros(1), 1, float(t_sec), NO_PUSH, sec)
        return sec if sec[N_SEC - 1] == 1.0 else None

    def section_states(self, inputs: np.ndarray, t_sec: float,
                       pushes: np.ndarray | None = None) -> np.ndarray:
        """The state at section time ``t_sec`` of one step per row of ``inputs`` (N, 2: mid-stance
        speed, foot placement) from the 1-D map's mid-stance state, with the push of the same row:
        (N, N_SEC: th 5, thd 5, thdd 5, 1.0 if reached before the foot-strike)."""
        x = _rows(inputs, 2, "inputs")
        return _batch_section_states(self.table, self.settings, x, self._pushes(pushes, len(x)),
                                     float(t_sec))

    def section_rows(self, inputs: np.ndarray, t_sec: float, pushes: np.ndarray | None = None,
                     min_remaining: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
        """Steps re-planned at ``t_sec``, one per row of ``inputs`` (N, 4: mid-stance speed, the
        mid-stance plan's foot placement, the section's foot placement and push-off), with the push
        of the same row: (raw rows (N, N_OUT), section states (N, N_SEC)), in one compiled call."""
        x = _rows(inputs, 4, "inputs")
        return _batch_sections(self.table, self.settings, x, self._pushes(pushes, len(x)),
                               float(t_sec), float(min_remaining))

    def _plan_b(self, th: np.ndarray, thd: np.ndarray, phh: np.ndarray, tsw: np.ndarray, m: int,
                push_off: float, push: np.ndarray, sections: Sequence[float],
                policy: Callable[[SectionState], Sequence[tuple[np.ndarray, float]] | None]
                ) -> tuple[np.ndarray, np.ndarray, int]:
        """Phase B's plan history after the policy's decision at ``sections`` (phase time after the
        foot-strike, in order; one re-plan per step): (reference vectors, switch times, count; 0:
        no re-plan, phase B is the strike's own reference). A re-plan is a sequence of legs
        (target (4), duration): the first from the actual state at the section, each next one from
        the last one's target at rest when it ends."""
        times = np.array(sorted(float(t) for t in sections if t > 0.0))
        one = np.empty((1, _N_PH))
        secs = np.empty((len(times), N_SEC))
        _b_section_states(self.table, self.settings, th, thd, phh, tsw, m, float(push_off), push, times,
                          one[0], secs)
        for k, t in enumerate(times):
            sec = secs[k]
            if sec[N_SEC - 1] == 0.0:  # the step failed or phase B ended first: so for later ones
                break
            legs = policy(SectionState(k, float(t), sec[0:5].copy(), sec[5:10].copy(), math.nan,
                                       float(push_off), False, th.copy(), thd.copy(), phase="B"))
            if legs is None:
                continue
            return self._legs(legs, float(t), sec, one[0])
        return one, np.zeros(1), 0

    def _legs(self, legs: Sequence[tuple[np.ndarray, float]], t: float, sec: np.ndarray,
              strike_vector: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
        """The plan history of a phase-B re-plan at phase time ``t`` (state ``sec``)."""
        if len(legs) == 0:
            raise ValueError("phase-B section: a re-plan needs at least one leg")
        phbh = np.empty((1 + len(legs), _N_PH))
        tbsw = np.zeros(1 + len(legs))
        phbh[0] = strike_vector
        q, qd, qdd = sec[0:5].copy(), sec[5:10].copy(), sec[10:15].copy()
        kp, kd = self.settings[_S_KP], self.settings[_S_KD]
        for j, (target, duration) in enumerate(legs):
            target, duration = np.asarray(target, dtype=float), float(duration)
            if target.shape != (4,) or not np.all(np.isfinite(target)) or not duration > 0.0:
                raise ValueError(f"phase-B section: a leg is 4 finite targets and a duration > 0, "
                                 f"got {(target, duration)!r}")
            _replan_vector(t, q, qd, qdd, target, duration, kp, kd, phbh[1 + j])
            tbsw[1 + j] = t
            t += duration
            q[_CTRL] = target  # the next leg starts where this one ends, at rest
            qd[:] = 0.0
            qdd[:] = 0.0
        return phbh, tbsw, 1 + len(legs)

    def _planned_step(self, th: np.ndarray, thd: np.ndarray, phh: np.ndarray, tsw: np.ndarray,
                      m: int, push_off: float, pu: np.ndarray, dense: bool,
                      samples_per_phase: int, phbh: np.ndarray, tbsw: np.ndarray, mb: int) -> StepResult:
        """A step whose phase A (and phase B, ``mb > 0``) follows a plan history (:meth:`_plan`,
        :meth:`_plan_b`)."""
        cap = int(math.ceil(self.settings[_S_TMAX] / self.settings[_S_DTC])) + 64 + 2 * (m + mb)
        out, rec, counts, phs, jend, jbend = _dense_plan_step(
            self.table, self.settings, th.copy(), thd.copy(), phh, tsw, m, float(push_off), pu, phbh,
            tbsw, mb, cap if dense else 0)
        tr = None
        if dense and out[_O_FAIL] == _F_OK:
            idx, nidx = _pick_index(_picks(counts, samples_per_phase))
            traj = _plan_rows(self.table, phh, tsw, jend, phbh, tbsw, jbend, mb, phs, rec, idx, nidx)
            tr = _trajectory([traj[k, :nidx[k]] for k in range(2)], float(out[_O_LEN]))
        return _result(out, tr)


@dataclass(frozen=True)
class PushedSteps:
    """Outcome of :meth:`CompiledPlant.steps`: like ``MapValues`` plus whether each push landed
    (a push timed after the step's end is not applied) and the step's mechanical work (J, NaN
    where it failed): the four joint torques' net and positive work (continuous, plus the
    impulsive reset of ideal tracking) and the push-off impulse's ``I_C1 . v_C1+ / 2``."""

    next_speed: np.ndarray
    failure: np.ndarray
    step_time: np.ndarray
    step_length: np.ndarray
    pushed: np.ndarray
    joint_work: np.ndarray
    positive_work: np.ndarray
    push_off_work: np.ndarray
    next_state: np.ndarray  # (N, 10): the next mid-stance angles and rates (NaN where it failed)

    @classmethod
    def of(cls, out: np.ndarray) -> PushedSteps:
        failure = out[:, _O_FAIL].astype(np.int64)
        ok = (failure == 0)[:, None]
        return cls(next_speed=np.where(failure == 0, out[:, _O_THD + 1], np.nan),
                   failure=failure, step_time=out[:, _O_STEP_T].copy(),
                   step_length=out[:, _O_LEN].copy(), pushed=out[:, _O_PUSHED] != 0.0,
                   joint_work=out[:, _O_WORK].copy(), positive_work=out[:, _O_PWORK].copy(),
                   push_off_work=out[:, _O_POWORK].copy(),
                   next_state=np.where(ok, out[:, _O_TH:_O_THD + 5], np.nan))


def evaluate_points_fast(bp: Biped, st: StepSettings, inputs: np.ndarray, **kw: float) -> MapValues:
    """``sim.batch.evaluate_points`` by the fast simulator: one compiled call over all rows (N, 3)."""
    return CompiledPlant.of(bp, st, **kw).evaluate(inputs)


def fast_step_rows(bp: Biped, st: StepSettings, inputs: np.ndarray, **kw: float) -> np.ndarray:
    """Raw (N, N_OUT) output rows of the compiled batch (for diagnostics and benchmarks)."""
    return CompiledPlant.of(bp, st, **kw).rows(inputs)
