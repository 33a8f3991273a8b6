"""One step of the Poincare map (eq. 9) in MuJoCo, compiled: the timestep loop of both phases.

mid-stance -> phase A (computed torque to ``[0, alpha, 0, 0]``) -> foot-strike = the swing sphere
reaching the floor -> the impact through MuJoCo's contact (no eq. 3), a push-off force pulse on the
trailing foot along the trailing calf, zero joint torques for ``torque_off`` -> leg relabelling ->
phase B (computed torque to ``[0, 0, 0, -0.5]``) -> mid-stance (``th0 + th1`` falling through 0,
interpolated between timesteps).

The strike is resolved inside its timestep: the timestep that takes the swing sphere below the
floor is undone and replaced by a shorter one that ends on the floor (MuJoCo's semi-implicit Euler
with the timestep's own acceleration, ``qacc``, which does not depend on the timestep's length).
Everything that starts at the strike (the pulse, the torque-off window, phase B's reference and its
control clock) starts there, so the map is smooth in its inputs. An external push (``push``:
impulse N s forward, height above the hip m, time after mid-stance s) is a horizontal force pulse
on the torso, each timestep carrying its share of the pulse.

At the phase-B sections of a recovery (``btimes``: s after the strike, decided at the first control
tick at or after each) the loop reads the controller's state and decides there, compiled, on the
recovery's maps (``sim.recovery.recovery_choice``, the compiled plant's rule); a recovery replaces
the rest of phase B's reference by its legs (``btab``/``blegs``: ``tracking._replan_vector`` from
the state the controller reads, its rates and the accelerations it expects). ``bmode`` selects what
the sections do: 0 the maps decide, 1 only record the state at each (``bstate``), 2 take the
recovery at section ``bmode[1]`` (the maps' sampler).

At the phase-A sections (``atimes``: s after mid-stance, taken at the first control tick at or after
each) the loop records the controller's reading (``astate``: th, thd, the accelerations it expects,
1.0) and, where ``aplan`` says so, re-plans the rest of phase A's reference from that reading to a new
foot placement (``tracking._replan_vector``, the compiled plant's ``sim/fast/sections.py``). The
decision itself is the caller's (``plant.MujocoPlant.step``): it reads the record of one run and
runs the step again with the re-plan, which is the same step up to the section's tick. ``astop``:
the loop returns after the last section's record (a state at a section, not a step).
"""

from __future__ import annotations

import math

import numpy as np

from ..fast._jit import _jit, _jit_inline
from ..fast.dynamics import write_row
from ..fast.hardware import (
    _H_ON,
    _H_SENSE,
    actuate,
    command,
    end_of_step,
    impact,
    joint_order,
    motors_off,
    sense,
)
from ..fast.sections import N_SEC
from ..fast.tables import _N_PH
from ..fast.tracking import _phase_vector, _replan_vector
from ..recovery import B_DECIDE, B_FORCE, REC_KEEP, REC_REACHED, REC_RESCUE, REC_TAKEN, recovery_choice
from .controller import _apply, _measure, computed_torque, mj_step

# ---- layout of the settings vector ---------------------------------------------------------------
(_C_DT, _C_CS, _C_KP, _C_KD, _C_LIM, _C_TMAX, _C_MINSW, _C_LIFT, _C_SLIP, _C_GRACE, _C_OFF, _C_PULSE,
 _C_ZSTAR, _C_DA, _C_DB, _C_MATCH, _C_ISCALE, _C_PUSHT, _C_FSLIP) = range(19)
#: the phase targets [torso, swing thigh, stance knee, swing knee] of phases A and B (4 each)
_C_TA, _C_TB = 19, 23
#: a slide past ``mujoco.max_slip`` on a foot pressed on average with less than this (N) is ``flight``
_C_UNLOAD = 27
_C_N = 28
# ---- layout of the geometry vector: l1, l2, c2, r (controller-independent: the plant's), c0
_G_L1, _G_L2, _G_C2, _G_R, _G_C0 = range(5)
# ---- layout of one output row
(_O_FAIL, _O_TH, _O_THD, _O_STEP_T, _O_SWING_T, _O_B_T, _O_LEN, _O_PUSH, _O_FAIL_T, _O_WORK, _O_PWORK,
 _O_POWORK, _O_PEAK, _O_PUSHED, _O_SLIP_A, _O_SLIP_B, _O_PEN, _O_LIFT) = (0, 1, 6, 11, 12, 13, 14, 15,
                                                                          17, 18, 19, 20, 21, 25, 26,
                                                                          27, 28, 29)
#: with ``hardware:`` on, the controller's estimate of the next mid-stance state (th 5, thd 5)
_O_SENSED = 30
N_OUT = 40
#: columns of a recorded row: step time, th (5), thd (5), torques on th1..th4 (4), stance foot x,
#: its normal force over the timestep before (N, its touch sensor) and its sphere's bottom height (m)
N_REC = 18
#: a stance foot that slid more than ``mujoco.max_slip`` fails the step at the phase's end (so a
#: foot that lifts off while sliding is ``flight``), or at once past this many times it: ``slip``
#: if it slid loaded, ``flight`` if unloaded (``_slid``)
SLIDE_AWAY = 10.0
#: a slide is ``flight`` where the stance foot's normal force, averaged over its travel, is below
#: this share of the robot's weight: a sliding point foot on this leg hops (its force alternates
#: between nothing and kilonewton spikes), so its depth says little of the load it carries
UNLOADED_SHARE = 0.5
#: the failure codes (``sim.step.Failure``); slip's comes in the settings vector
_F_OK, _F_STUB, _F_SHORT, _F_FELL, _F_HIP, _F_FLIGHT, _F_TIMEOUT = 0, 1, 2, 3, 4, 5, 6
#: the column of a phase-A section's record (``sim.fast.sections.N_SEC`` wide) that says it was reached
_A_REACHED = N_SEC - 1
#: MuJoCo body ids (``mjcf``): torso, calves of legs 0 and 1
_B_TORSO = 1


@_jit_inline
def _foot(qpos, leg, geo):
    """Leg ``leg``'s calf end (x, z), its sphere's bottom height, the sphere's rolling contact x
    (``x_centre + r b``: constant while the sphere rolls without slipping), the calf's angle ``b``
    and its COM (x, z)."""
    a = qpos[2] + qpos[3 + 2 * leg]
    b = a + qpos[4 + 2 * leg]
    sa, ca = math.sin(a), math.cos(a)
    sb, cb = math.sin(b), math.cos(b)
    kx = qpos[0] + geo[_G_L1] * sa
    kz = qpos[1] - geo[_G_L1] * ca
    rr = geo[_G_L2]  # the sphere is centred on the calf end
    cz = kz - rr * cb
    return (kx + geo[_G_L2] * sb, kz - geo[_G_L2] * cb, cz - geo[_G_R], kx + rr * sb + geo[_G_R] * b, b,
            kx + geo[_G_C2] * sb, kz - geo[_G_C2] * cb)


@_jit_inline
def _slid(slide, phase, f_slip, unloaded):
    """The failure of a stance foot that slid past ``mujoco.max_slip`` in ``phase`` (0: A, 1: B):
    ``slip`` if it carried, on average over its travel, at least ``unloaded`` (N), ``flight`` if
    less (skimming the floor, as an unloaded foot does where the rigid plants lift it off)."""
    return f_slip if slide[2 * phase + 1] >= unloaded * slide[2 * phase] else _F_FLIGHT


@_jit_inline
def _tally_slide(slide, phase, dx, force):
    """Adds the stance foot's rolling-contact travel ``|dx|`` over one timestep to ``slide``'s
    travel of ``phase``, and ``|dx|`` times its normal force ``force`` (N) to the force's tally."""
    slide[2 * phase] += abs(dx)
    slide[2 * phase + 1] += abs(dx) * force


@_jit_inline
def _bottom(qpos, leg, geo):
    """Height of leg ``leg``'s sphere bottom above the floor (m)."""
    a = qpos[2] + qpos[3 + 2 * leg]
    b = a + qpos[4 + 2 * leg]
    return qpos[1] - geo[_G_L1] * math.cos(a) - geo[_G_L2] * math.cos(b) - geo[_G_R]


@_jit
def place(qpos, qvel, geo, th, thd, depth):
    """MuJoCo's state for the project's mid-stance ``(th, thd)`` with leg 0 in stance: the stance
    sphere ``depth`` m into the floor at x = 0 (its contact active), rolling (its bottom at rest)."""
    joint_order(th, thd, 0, qpos, qvel)
    a = th[0] + th[1]
    b = a + th[3]
    ad = thd[0] + thd[1]
    bd = ad + thd[3]
    rr = geo[_G_L2]  # the sphere is centred on the calf end
    l1 = geo[_G_L1]
    r = geo[_G_R]
    qpos[0] = -rr * math.sin(b) - l1 * math.sin(a)
    qpos[1] = r + rr * math.cos(b) + l1 * math.cos(a) - depth
    qvel[0] = -r * bd - rr * bd * math.cos(b) - l1 * ad * math.cos(a)
    qvel[1] = -rr * bd * math.sin(b) - l1 * ad * math.sin(a)


@_jit
def _strike_time(q0, v0, acc, geo, leg, dt, zstar):
    """The time ``h`` in (0, dt] at which a semi-implicit Euler step of length h from (q0, v0) with
    acceleration ``acc`` puts leg ``leg``'s sphere bottom at ``zstar`` (bisection)."""
    q = np.empty(7)
    lo, hi = 0.0, dt
    for _ in range(80):
        h = 0.5 * (lo + hi)
        for i in range(7):
            q[i] = q0[i] + h * (v0[i] + h * acc[i])
        if _bottom(q, leg, geo) > zstar:
            lo = h
        else:
            hi = h
        if hi - lo <= 1e-16:
            break
    return hi


@_jit_inline
def _push_share(t, dt, tp, T):
    """The share of a pulse on [tp, tp + T) that falls in the timestep [t, t + dt), over dt."""
    lo = max(t, tp)
    hi = min(t + dt, tp + T)
    return max(hi - lo, 0.0) / dt


@_jit_inline
def _torso_push(qpos, xfrc, geo, force, height):
    """A horizontal force (N) on the torso at ``height`` above the hip, as MuJoCo's force and torque
    at the torso's COM."""
    c = math.cos(qpos[2])
    xfrc[_B_TORSO, 0] += force
    xfrc[_B_TORSO, 4] += (height - geo[_G_C0]) * c * force  # (r x F)_y = r_z F_x


@_jit_inline
def _record(rec, n, t, th, thd, tau, foot, force):
    if n < rec.shape[0]:
        write_row(rec[n], t, th, thd, tau)
        rec[n, 15] = foot[0]
        rec[n, 16] = force
        rec[n, 17] = foot[2]


@_jit_inline
def _work(qpos, q0, s, tau, acc):
    """The joints' work over one timestep, ``tau . (joint angles' change)``; net, positive, peak."""
    o = 1 - s
    idx = (3 + 2 * s, 3 + 2 * o, 4 + 2 * s, 4 + 2 * o)
    for i in range(4):
        w = tau[i] * (qpos[idx[i]] - q0[idx[i]])
        acc[0] += w
        if w > 0.0:
            acc[1] += w
        if abs(tau[i]) > acc[2 + i]:
            acc[2 + i] = abs(tau[i])


@_jit_inline
def _a_record(astate, k, th, thd, tacc):
    """Row ``k`` of the phase-A sections' record: the controller's reading and expected
    accelerations, and 1.0 (reached)."""
    for i in range(5):
        astate[k, i] = th[i]
        astate[k, 5 + i] = thd[i]
        astate[k, 10 + i] = tacc[i]
    astate[k, _A_REACHED] = 1.0


@_jit
def _section(th, thd, k, btab, bmode, bstate, x, dec):
    """Phase-B section ``k`` with the controller's reading ``th, thd``: records it in ``bstate[k]``
    and says whether the recovery is taken (``bmode``: the maps' rule, never, or at its section)."""
    for i in range(5):
        x[i] = th[i]
        x[5 + i] = thd[i]
    for i in range(10):
        bstate[k, i] = x[i]
    bstate[k, REC_REACHED] = 1.0
    mode = int(bmode[0])
    dec[0] = 0.0
    dec[1] = np.nan
    dec[2] = np.nan
    if mode == B_DECIDE:
        recovery_choice(btab, k, x, dec)
    elif mode == B_FORCE and k == int(bmode[1]):
        dec[0] = 1.0
    bstate[k, REC_KEEP] = dec[1]
    bstate[k, REC_RESCUE] = dec[2]
    bstate[k, REC_TAKEN] = dec[0]
    return dec[0] != 0.0


@_jit_inline
def _torques(hw, hs, ctrl, s, tab, ph, t, th, thd, kp, kd, lim, tau, tacc):
    """A control tick's torques (eq. 7 at the controller's reading ``th, thd``, phase time ``t``): to
    the motors' commands under ``hardware:``, else straight to MuJoCo's actuators."""
    computed_torque(tab, ph, t, th, thd, kp, kd, lim, tau, tacc)
    if hw:
        command(hs, s, tau, tacc)
    else:
        _apply(ctrl, s, tau)


@_jit
def step_kernel(ma, da, qpos, qvel, qacc, qws, ctrl, xfrc, cfg, geo, tab, th_in, thd_in, alpha,
                push_frac, push, out, rec, nrec, hv, hs, seed, btimes, btab, blegs, bmode, bstate, touch,
                atimes, aplan, astate, astop):
    """One step (eq. 9) from the mid-stance state ``(th_in, thd_in)``; fills ``out`` (N_OUT), the
    recorded rows ``rec`` (2, R, N_REC) and their counts ``nrec`` (2,). ``ma, da``: the addresses of
    MuJoCo's model and data, whose ``qpos, qvel, qacc, qacc_warmstart, ctrl, xfrc_applied`` are the
    array arguments. ``hv``, ``hs``: the hardware layer's settings and carried state
    (``hardware``; off: the controller reads the true state, its torques act at once), ``seed``
    its sensors' noise. ``btimes, btab, blegs, bmode, bstate``: the recovery's phase-B sections
    (module docstring; no sections: ``btimes`` empty); ``bstate`` (sections, 14) gets the state
    read at each section, 1.0 where it was reached, the maps' P(ok) kept and recovered there and
    1.0 where the recovery was taken (``sim.recovery.RECORD_WIDTH``). ``touch``: MuJoCo's
    ``sensordata``, each foot's normal force (N; ``mjcf``'s touch sensors, leg 0 then 1).
    ``atimes, aplan, astate, astop``: the phase-A sections (module docstring): ``aplan`` (K, 2) the
    foot placement to re-plan to at each (NaN: keep) and the re-planned reference's shortest
    duration (s); ``astate`` (K + 1, ``sections.N_SEC``) gets the reading at each section and, in
    its last row, at mid-stance."""
    for i in range(N_OUT):
        out[i] = np.nan
    nrec[0] = 0
    nrec[1] = 0
    dt = cfg[_C_DT]
    cs = int(cfg[_C_CS])
    kp = cfg[_C_KP]
    kd = cfg[_C_KD]
    lim = cfg[_C_LIM]
    tmax = cfg[_C_TMAX]
    lift = cfg[_C_LIFT]
    max_slip = cfg[_C_SLIP]
    grace = cfg[_C_GRACE]
    n_off = int(cfg[_C_OFF])
    n_pulse = int(cfg[_C_PULSE])
    zstar = cfg[_C_ZSTAR]
    f_slip = int(cfg[_C_FSLIP])
    unloaded = cfg[_C_UNLOAD]
    push_T = cfg[_C_PUSHT]
    push_imp = push[0]
    push_h = push[1]
    push_t = push[2]
    pushed = False
    hw = hv[_H_ON] != 0.0
    if hw and hv[_H_SENSE] != 0.0:
        np.random.seed(seed)
    place(qpos, qvel, geo, th_in, thd_in, -zstar)
    for i in range(7):
        qws[i] = 0.0
    for i in range(4):
        ctrl[i] = 0.0
    for i in range(xfrc.shape[0]):
        for j in range(6):
            xfrc[i, j] = 0.0
    th = np.empty(5)
    thd = np.empty(5)
    tau = np.zeros(4)
    tap = np.zeros(4)  # the torques the motors apply (hardware on)
    tw = tap if hw else tau  # the torques that act on the joints
    eth = np.empty(5)  # the controller's estimate (hardware on)
    ethd = np.empty(5)
    mth = eth if hw else th  # what the controller reads: its estimate, or the true state
    mthd = ethd if hw else thd
    tacc = np.zeros(5)  # the accelerations the controller expects
    acc = np.zeros(6)  # net and positive joint work, peak |torque| of th1..th4
    q0 = np.empty(7)
    v0 = np.empty(7)
    w0 = np.empty(7)
    ph = np.empty(_N_PH)
    tgt = np.empty(4)
    slip_a = 0.0
    slip_b = 0.0
    slide = np.zeros(4)  # the stance foot's travel, and travel times force (N m); phases A, B
    pen = 0.0
    s = 0
    o = 1
    # ---- phase A: mid-stance -> foot-strike
    _measure(qpos, qvel, s, th, thd)
    for k in range(4):
        tgt[k] = cfg[_C_TA + k]
    tgt[1] = alpha
    if hw:
        sense(hv, hs, qpos, qvel, 0.0, s, eth, ethd)
    _phase_vector(mth, tgt, cfg[_C_DA], mthd, kp, kd, ph, cfg[_C_MATCH] != 0.0)
    out[_O_FAIL] = _F_OK
    nb = btimes.shape[0]
    for i in range(nb):
        bstate[i, REC_REACHED] = 0.0
    na = atimes.shape[0]
    for i in range(na):
        astate[i, _A_REACHED] = 0.0
    if na:
        _a_record(astate, na, mth, mthd, tacc)
    ka = 0  # the next phase-A section
    if thd[1] >= 0.0:  # a failure that already holds at the phase start (sim.step.START_GUARDS)
        out[_O_FAIL] = _F_FELL
    elif qpos[1] <= 0.0:
        out[_O_FAIL] = _F_HIP
    if out[_O_FAIL] != _F_OK:
        out[_O_FAIL_T] = 0.0
        return
    x0 = _foot(qpos, s, geo)[3]
    xp = x0
    k = 0
    ts = 0.0
    fail = -1
    while True:
        t = k * dt
        _measure(qpos, qvel, s, th, thd)
        if k % cs == 0:
            if hw:
                sense(hv, hs, qpos, qvel, t, s, eth, ethd)
            while ka < na and atimes[ka] <= t + 1e-12:
                _a_record(astate, ka, mth, mthd, tacc)
                if not math.isnan(aplan[ka, 0]):
                    tgt[1] = aplan[ka, 0]
                    _replan_vector(t, mth, mthd, tacc, tgt, max(cfg[_C_DA] - t, aplan[ka, 1]), kp, kd, ph)
                ka += 1
            if astop and ka == na:
                return
            _torques(hw, hs, ctrl, s, tab, ph, t, mth, mthd, kp, kd, lim, tau, tacc)
        if hw:
            actuate(hv, hs, ctrl, dt, s, tap)
        _record(rec[0], nrec[0], t, th, thd, tw, _foot(qpos, s, geo), touch[s])
        nrec[0] += 1
        xfrc[_B_TORSO, 0] = 0.0
        xfrc[_B_TORSO, 4] = 0.0
        if push_imp != 0.0:
            w = _push_share(t, dt, push_t, push_T)
            if w > 0.0:
                pushed = True
                _torso_push(qpos, xfrc, geo, w * push_imp / push_T, push_h)
        for i in range(7):
            q0[i] = qpos[i]
            v0[i] = qvel[i]
            w0[i] = qws[i]
        mj_step(ma, da)
        if _bottom(qpos, o, geo) <= zstar:  # foot-strike in this timestep: end the timestep there
            h = _strike_time(q0, v0, qacc, geo, o, dt, zstar)
            for i in range(7):
                qvel[i] = v0[i] + h * qacc[i]
                qpos[i] = q0[i] + h * qvel[i]
                qws[i] = qacc[i]
            _work(qpos, q0, s, tw, acc)
            ts = t + h
            break
        _work(qpos, q0, s, tw, acc)
        t1 = t + dt
        st = _foot(qpos, s, geo)
        pen = max(pen, -st[2])
        slip_a = max(slip_a, abs(st[3] - x0))
        _tally_slide(slide, 0, st[3] - xp, touch[s])
        xp = st[3]
        if qvel[3 + 2 * s] >= 0.0:
            fail = _F_FELL
        elif qpos[1] <= 0.0:
            fail = _F_HIP
        elif st[2] > lift:
            fail = _F_FLIGHT
        elif slip_a > SLIDE_AWAY * max_slip:  # sliding away; a smaller slip is judged at the strike
            fail = _slid(slide, 0, f_slip, unloaded)
        elif t1 >= tmax:
            fail = _F_TIMEOUT
        if fail >= 0:
            out[_O_FAIL] = fail
            out[_O_FAIL_T] = t1
            out[_O_SLIP_A] = slip_a
            return
        k += 1
    out[_O_SLIP_A] = slip_a
    out[_O_SWING_T] = ts
    if slip_a > max_slip:  # the phase ended on a foot that slid (a lift-off first is flight)
        out[_O_FAIL] = _slid(slide, 0, f_slip, unloaded)
        out[_O_FAIL_T] = ts
        return
    fa = _foot(qpos, s, geo)
    fb = _foot(qpos, o, geo)
    if fb[0] <= fa[0]:
        out[_O_FAIL] = _F_STUB
        out[_O_FAIL_T] = ts
        return
    if ts < cfg[_C_MINSW]:
        out[_O_FAIL] = _F_SHORT
        out[_O_FAIL_T] = ts
        return
    step_len = fb[0] - fa[0]
    out[_O_LEN] = step_len
    # ---- the strike: legs relabel, the pulse and the torque-off window start now
    if hw:
        impact(hv, hs, tab, s, push_frac * cfg[_C_ISCALE])
    s, o = o, s
    pulse_f = push_frac * cfg[_C_ISCALE] / (n_pulse * dt)
    out[_O_PUSH] = -push_frac * cfg[_C_ISCALE] * math.sin(fa[4])
    out[_O_PUSH + 1] = push_frac * cfg[_C_ISCALE] * math.cos(fa[4])
    pwork = 0.0
    if qpos[1] <= 0.0:
        out[_O_FAIL] = _F_HIP
        out[_O_FAIL_T] = ts
        return
    x0b = _foot(qpos, s, geo)[3]
    xp = x0b
    for k in range(4):
        tgt[k] = cfg[_C_TB + k]
    for i in range(4):
        tau[i] = 0.0
        if not hw:
            ctrl[i] = 0.0
    if hw:
        motors_off(hs)  # the motors' lag runs on through the torque-off window
    lifted = False
    j = 0
    kb = 0  # the next phase-B section
    leg = -1  # the recovery's leg in force (-1: none taken)
    t_leg = 0.0
    xb = np.empty(10)
    dec = np.empty(3)
    _measure(qpos, qvel, s, th, thd)
    sprev = th[0] + th[1]
    while True:
        tau_b = j * dt
        t = ts + tau_b
        _measure(qpos, qvel, s, th, thd)
        if hw and j < n_off and j % cs == 0:  # the sensors run on through the torque-off window
            sense(hv, hs, qpos, qvel, t, s, eth, ethd)
        if j >= n_off and (j - n_off) % cs == 0:  # (the window's end is a tick)
            if hw:
                sense(hv, hs, qpos, qvel, t, s, eth, ethd)
            if j == n_off:
                _phase_vector(mth, tgt, cfg[_C_DB], mthd, kp, kd, ph, cfg[_C_MATCH] != 0.0)
            tph = (j - n_off) * dt
            if leg < 0:
                while kb < nb and btimes[kb] <= tau_b + 1e-12:
                    if _section(mth, mthd, kb, btab, bmode, bstate, xb, dec):
                        leg = 0
                        t_leg = tau_b
                        _replan_vector(tph, mth, mthd, tacc, blegs[0, :4], blegs[0, 4], kp, kd, ph)
                        break
                    kb += 1
            elif leg + 1 < blegs.shape[0] and tau_b - t_leg >= blegs[leg, 4] - 1e-12:
                leg += 1  # the recovery's next leg (back to phase B's own target)
                t_leg = tau_b
                _replan_vector(tph, mth, mthd, tacc, blegs[leg, :4], blegs[leg, 4], kp, kd, ph)
            _torques(hw, hs, ctrl, s, tab, ph, tph, mth, mthd, kp, kd, lim, tau, tacc)
        if hw:
            actuate(hv, hs, ctrl, dt, s, tap)
        _record(rec[1], nrec[1], t, th, thd, tw, _foot(qpos, s, geo), touch[s])
        nrec[1] += 1
        for i in range(xfrc.shape[0]):
            for c in range(6):
                xfrc[i, c] = 0.0
        tr = _foot(qpos, o, geo)
        fx = 0.0
        fz = 0.0
        if j < n_pulse and pulse_f != 0.0:  # along the trailing calf, foot to knee, at the foot
            fx = -pulse_f * math.sin(tr[4])
            fz = pulse_f * math.cos(tr[4])
            rx = tr[0] - tr[5]
            rz = tr[1] - tr[6]
            body = 3 if o == 0 else 5
            xfrc[body, 0] = fx
            xfrc[body, 2] = fz
            xfrc[body, 4] = rz * fx - rx * fz
        if push_imp != 0.0:
            w = _push_share(t, dt, push_t, push_T)
            if w > 0.0:
                pushed = True
                _torso_push(qpos, xfrc, geo, w * push_imp / push_T, push_h)
        for i in range(7):
            q0[i] = qpos[i]
            v0[i] = qvel[i]
        mj_step(ma, da)
        _work(qpos, q0, s, tw, acc)
        trn = _foot(qpos, o, geo)
        if j < n_pulse and pulse_f != 0.0:
            pwork += fx * (trn[0] - tr[0]) + fz * (trn[1] - tr[1])
        tau_b1 = tau_b + dt
        _measure(qpos, qvel, s, th, thd)
        snow = th[0] + th[1]
        st = _foot(qpos, s, geo)
        pen = max(pen, -st[2])
        slip_b = max(slip_b, abs(st[3] - x0b))
        if j >= n_off:  # the landing's impact (eq. 3's, instantaneous) is over: the slide's load
            _tally_slide(slide, 1, st[3] - xp, touch[s])
        xp = st[3]
        if trn[2] > lift:
            lifted = True
        if sprev > 0.0 and snow <= 0.0:  # mid-stance inside this timestep: interpolate
            f = sprev / (sprev - snow)
            thp = np.empty(5)
            thdp = np.empty(5)
            _measure(q0, v0, s, thp, thdp)
            for i in range(5):
                out[_O_TH + i] = thp[i] + f * (th[i] - thp[i])
                out[_O_THD + i] = thdp[i] + f * (thd[i] - thdp[i])
            tb = tau_b + f * dt
            out[_O_FAIL] = _F_OK if slip_b <= max_slip else _slid(slide, 1, f_slip, unloaded)
            out[_O_STEP_T] = ts + tb
            out[_O_B_T] = tb
            if hw:  # what the controller knows at mid-stance: its estimate of the last tick
                for i in range(5):
                    out[_O_SENSED + i] = eth[i]
                    out[_O_SENSED + 5 + i] = ethd[i]
                end_of_step(hs, ts + tb)
            break
        fail = -1
        if trn[2] <= 0.0 and (lifted or tau_b1 > grace):
            fail = _F_STUB
        elif tau_b1 > grace and thd[1] >= 0.0:
            fail = _F_FELL
        elif qpos[1] <= 0.0:
            fail = _F_HIP
        elif st[2] > lift:
            fail = _F_FLIGHT
        elif slip_b > SLIDE_AWAY * max_slip:
            fail = _slid(slide, 1, f_slip, unloaded)
        elif tau_b1 >= tmax:
            fail = _F_TIMEOUT
        if fail >= 0:
            out[_O_FAIL] = fail
            out[_O_FAIL_T] = ts + tau_b1
            break
        sprev = snow
        j += 1
    out[_O_SLIP_B] = slip_b
    out[_O_PEN] = pen
    out[_O_WORK] = acc[0]
    out[_O_PWORK] = acc[1]
    out[_O_POWORK] = pwork
    for i in range(4):
        out[_O_PEAK + i] = acc[2 + i]
    out[_O_PUSHED] = 1.0 if pushed else 0.0
