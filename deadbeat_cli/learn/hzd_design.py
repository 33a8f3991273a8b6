"""An HZD gait designed by optimisation over the virtual constraints' Bezier coefficients (issue 32).

The method of Westervelt, Grizzle and Koditschek (IEEE TAC 2003, section VI) and of the RABBIT
experiments (Chevallereau et al., IJRR 2004): the free coefficients ``alpha_2..alpha_M`` of the four
constraints and the strike angle ``theta-`` are the decision variables; ``alpha_0``, ``alpha_1``
follow from the invariance conditions (``control.hzd.invariant_start``), so every candidate is
an exact hybrid zero dynamics, and its periodic orbit, torques and ground force come in closed form
from the zero dynamics at the nodes of the step (``control.hzd.orbit``): a direct collocation whose
dynamics constraints are solved exactly. Minimised: the integral of the squared torques per metre.
Constraints: the forward speed, the swing foot on the ground at ``theta-`` and above it before,
every joint's torque within the budget, the stance foot's vertical force above ``min_normal`` of the
weight and its friction within ``friction``. Solved by SLSQP (scipy); the gait lands in a YAML file
the ``hzd`` controller reads.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from ..control.hzd import VirtualConstraints, invariant_start, orbit, zero_dynamics
from ..model.kinematics import Biped, swing_foot_height

#: the Bezier degree of the constraints
DEGREE = 5


@dataclass(frozen=True)
class HZDDesign:
    """What the design asks for: forward ``speed`` (m/s), ``budget`` (N m per joint), the swing
    foot's ``clearance`` at mid-swing (m; a sine in s between the ends), the stance foot's vertical
    force at least ``min_normal`` of the weight and its tangential force at most ``friction`` times it."""

    speed: float
    budget: float = 933.0
    clearance: float = 0.03
    min_normal: float = 0.2
    friction: float = 0.8
    nodes: int = 41


def initial_tail(alpha: float = 0.375, swing_knee: float = -0.5) -> tuple[np.ndarray, float]:
    """A start from the paper's postures: upright torso, straight stance knee, the swing thigh from
    behind to ``alpha`` ahead and the swing knee bent to ``swing_knee`` mid-swing; ``theta- = -alpha``."""
    s = np.linspace(0, 1, DEGREE + 1)[2:]
    tail = np.zeros((4, DEGREE - 1))
    tail[1] = -alpha + 2 * alpha * s
    tail[3] = swing_knee * np.sin(np.pi * s) * 1.3
    tail[3, -1] = 0.0
    return tail, -alpha


def _pack(tail: np.ndarray, theta_minus: float) -> np.ndarray:
    return np.concatenate([tail.ravel(), [theta_minus]])


def _unpack(z: np.ndarray) -> tuple[np.ndarray, float]:
    return z[:-1].reshape(4, DEGREE - 1), float(z[-1])


def constraints_of(bp: Biped, d: HZDDesign) -> tuple[Callable, Callable, Callable]:
    """(objective, equalities, inequalities) of z = [alpha_2..alpha_M (4 x (M-1)), theta-]."""
    weight = bp.masses.sum() * bp.params.g
    cache: dict[bytes, dict] = {}

    def evaluate(z: np.ndarray) -> dict:
        key = z.tobytes()
        if key in cache:
            return cache[key]
        tail, tm = _unpack(z)
        vc = invariant_start(bp, tail, tm)
        zd = zero_dynamics(bp, vc, d.nodes)
        zeta_minus = -zd.drop[-1] / (1 - zd.delta ** 2) if abs(zd.delta) < 1 else -1.0
        zeta = zd.zeta(zeta_minus)
        out = {"vc": vc, "zd": zd, "zeta_minus": zeta_minus, "zeta_min": float(zeta.min()),
               "end_height": swing_foot_height(bp, vc.q(tm))}
        o = orbit(bp, vc, d.nodes) if zeta_minus > 0 and zeta.min() > 0 else None
        out["orbit"] = o
        cache.clear()
        cache[key] = out
        return out

    def objective(z: np.ndarray) -> float:
        o = evaluate(z)["orbit"]
        if o is None:
            return 1e3
        td = np.abs(o.theta_dot)
        u2 = np.sum((o.torque / d.budget) ** 2, axis=1)
        dt = np.abs(np.diff(o.zd.theta)) * 0.5 * (1 / td[1:] + 1 / td[:-1])
        return float(np.sum(0.5 * (u2[1:] + u2[:-1]) * dt) / o.step_length)

    def equalities(z: np.ndarray) -> np.ndarray:
        e = evaluate(z)
        o = e["orbit"]
        speed = o.speed if o is not None else 0.0
        return np.array([e["end_height"] * 10, (speed - d.speed) / d.speed])

    def inequalities(z: np.ndarray) -> np.ndarray:
        e = evaluate(z)
        o = e["orbit"]
        # knees never hyperextend: their coefficients <= 0 (a Bezier lies in its coefficients' hull)
        knees = -e["vc"].alpha[2:4, 1:].ravel() * 10
        base = [e["zeta_minus"] / 100.0, e["zeta_min"] / 100.0, -z[-1] - 0.1, *knees]
        if o is None:
            n = d.nodes
            return np.concatenate([base, -np.ones(4 * n + 2 * n + n - 2)])  # as many as below
        s = np.array([e["vc"].s(t) for t in o.zd.theta])
        torque = 1.0 - np.abs(o.torque).ravel() / d.budget
        fy = o.ground_force[:, 1] / weight
        normal = fy - d.min_normal
        friction = d.friction * fy - np.abs(o.ground_force[:, 0]) / weight
        clear = (o.swing_height - d.clearance * np.sin(np.pi * s))[1:-1] * 10
        return np.concatenate([base, torque, normal, friction, clear])

    return objective, equalities, inequalities


@dataclass(frozen=True)
class DesignedGait:
    """The designed constraints, their orbit and how the optimiser ended."""

    constraints: VirtualConstraints
    success: bool
    message: str
    iterations: int

    def to_dict(self) -> dict:
        vc = self.constraints
        return {"alpha": vc.alpha.tolist(), "theta_plus": vc.theta_plus, "theta_minus": vc.theta_minus}


def _energetic_start(bp: Biped, z: np.ndarray, zeta_target: float, nodes: int) -> np.ndarray:
    """Phase one: the constraints nearest ``z`` whose zero dynamics have a periodic orbit with
    ``zeta- = zeta_target`` and the swing foot on the ground at ``theta-`` (the paper's postures
    have none: their step loses energy at the strike that gravity does not give back)."""
    def zeta_minus(x: np.ndarray) -> float:
        tail, tm = _unpack(x)
        zd = zero_dynamics(bp, invariant_start(bp, tail, tm), nodes)
        return -zd.drop[-1] / (1 - zd.delta ** 2)

    def end(x: np.ndarray) -> float:
        tail, tm = _unpack(x)
        return 10 * swing_foot_height(bp, invariant_start(bp, tail, tm).q(tm))

    res = minimize(lambda x: float(np.sum((x - z) ** 2)), z, method="SLSQP",
                   constraints=[{"type": "eq", "fun": lambda x: (zeta_minus(x) - zeta_target) / zeta_target},
                                {"type": "eq", "fun": end}], options={"maxiter": 200, "ftol": 1e-10})
    return res.x


def design_gait(bp: Biped, d: HZDDesign, start: tuple[np.ndarray, float] | None = None,
                max_iterations: int = 300, zeta_target: float = 8000.0) -> DesignedGait:
    """SLSQP from ``start`` (default :func:`initial_tail`, made periodic first by
    :func:`_energetic_start`) on the design's objective and constraints."""
    objective, eq, ineq = constraints_of(bp, d)
    tail, tm = start if start is not None else initial_tail()
    z0 = _pack(tail, tm)
    if _orbit_of(bp, z0, d.nodes) is None:
        z0 = _energetic_start(bp, z0, zeta_target, d.nodes)
    res = minimize(objective, z0, method="SLSQP",
                   constraints=[{"type": "eq", "fun": eq}, {"type": "ineq", "fun": ineq}],
                   options={"maxiter": max_iterations, "ftol": 1e-9})
    tail, tm = _unpack(res.x)
    ok = bool(res.success) and np.all(ineq(res.x) > -1e-6) and np.all(np.abs(eq(res.x)) < 1e-6)
    return DesignedGait(invariant_start(bp, tail, tm), bool(ok), str(res.message), int(res.nit))


def _orbit_of(bp: Biped, z: np.ndarray, nodes: int):
    tail, tm = _unpack(z)
    return orbit(bp, invariant_start(bp, tail, tm), nodes)


def gait_figures(bp: Biped, vc: VirtualConstraints, nodes: int = 81) -> dict[str, float]:
    """The orbit's speed (m/s), mid-stance speed (rad/s), step time and length, peak torque,
    smallest vertical force (N), largest friction ratio and the map's eigenvalue."""
    o = orbit(bp, vc, nodes)
    if o is None:
        raise ValueError("these constraints have no periodic orbit")
    fy = o.ground_force[:, 1]
    return {"speed": o.speed, "mid_stance_speed": o.mid_stance_speed, "step_time": o.step_time,
            "step_length": o.step_length, "peak_torque": float(np.abs(o.torque).max()),
            "min_normal_force": float(fy.min()),
            "max_friction_ratio": float(np.max(np.abs(o.ground_force[:, 0]) / fy)),
            "eigenvalue": o.zd.eigenvalue, "delta": o.zd.delta,
            "min_clearance_mid": float(o.swing_height[len(o.swing_height) // 2])}



#: the HZD gait of the paper's robot, shipped with the package (``bench/hzd_design.py`` writes it)
HZD_GAIT = Path(__file__).resolve().parents[1] / "configs" / "hzd-paper.json"


def load_gait(path: str | Path, bp: Biped, model: dict | None = None) -> VirtualConstraints:
    """The constraints of a gait file written by ``bench/hzd_design.py`` (:data:`HZD_GAIT`); with
    ``model`` (a config's ``model:`` mapping), a DataFileError unless the gait was designed for it."""
    import yaml

    from ..errors import DataFileError

    try:
        data = yaml.safe_load(Path(path).read_text())
        alpha = np.array(data["alpha"], dtype=float)
        theta = float(data["theta_plus"]), float(data["theta_minus"])
    except (OSError, KeyError, TypeError, ValueError, yaml.YAMLError) as exc:
        raise DataFileError(f"{path}: not an HZD gait file ({exc})") from None
    if alpha.shape != (4, DEGREE + 1):
        raise DataFileError(f"{path}: alpha: expected 4 rows of {DEGREE + 1} Bezier coefficients")
    if model is not None and data.get("model") != model:
        raise DataFileError(f"{path}: the HZD gait was designed for another robot than this config's "
                            "model:; design one for it with bench/hzd_design.py")
    return VirtualConstraints(alpha, *theta, bp.params.l1, bp.params.l2)
