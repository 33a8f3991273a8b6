"""Energy conservation of the free (no contact, no torque) floating 7-DOF chain of eq. 1.

With no contact and no actuation, ``M(q) qdd + C(q, qd) qd + G(q) = 0`` is a conservative system,
so kinetic plus potential energy is constant along exact solutions. A wrong mass matrix, Coriolis
term or gravity vector breaks this (the potential energy is computed from the COM heights, the
kinetic from M). The second test shows the check has teeth: halving the velocity-product terms of
the bias makes the energy drift by many orders of magnitude more than the tolerance.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from deadbeat_cli.model.dynamics import bias_forces, mass_matrix, total_energy
from deadbeat_cli.model.kinematics import Biped
from deadbeat_cli.model.params import BipedParams

BP = Biped.from_params(BipedParams())


def _initial_state(seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = np.concatenate([[0.0, 0.0], rng.uniform(-1.0, 1.0, 5)])
    qd = np.concatenate([rng.uniform(-0.5, 0.5, 2), rng.uniform(-2.0, 2.0, 5)])
    return q, qd


def _bias_velocity_halved(bp: Biped, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    G = bias_forces(bp, q, np.zeros(7))
    return G + 0.5 * (bias_forces(bp, q, qd) - G)


def _energy_drift(q0: np.ndarray, qd0: np.ndarray, bias, t_end: float = 1.0) -> tuple[float, float]:
    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        q, qd = y[:7], y[7:]
        qdd = np.linalg.solve(mass_matrix(BP, q), -bias(BP, q, qd))
        return np.concatenate([qd, qdd])

    sol = solve_ivp(rhs, (0.0, t_end), np.concatenate([q0, qd0]), method="DOP853", rtol=1e-12,
                    atol=1e-12, dense_output=True)
    assert sol.success
    E0 = total_energy(BP, q0, qd0)
    ts = np.linspace(0.0, t_end, 201)
    E = np.array([total_energy(BP, sol.sol(t)[:7], sol.sol(t)[7:]) for t in ts])
    # scale: the energy exchanged during the motion is large (free fall), |E0| is a fair yardstick
    return float(np.abs(E - E0).max() / abs(E0)), float(np.ptp([total_energy(BP, sol.sol(t)[:7],
                                                                            np.zeros(7)) for t in ts]))


@pytest.mark.parametrize("seed", [0, 1])
def test_free_chain_conserves_energy(seed: int) -> None:
    q0, qd0 = _initial_state(seed)
    drift, pe_swing = _energy_drift(q0, qd0, bias_forces)
    assert pe_swing > 1000.0  # the test exchanges a lot of energy (the chain falls ~5 m)
    assert drift < 1e-8, drift


def test_energy_check_has_teeth() -> None:
    q0, qd0 = _initial_state(0)
    drift, _ = _energy_drift(q0, qd0, _bias_velocity_halved, t_end=0.3)
    assert drift > 1e-4, drift
