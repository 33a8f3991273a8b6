"""MuJoCo's contact and timing settings (the ``mujoco:`` config section), with the defaults measured
for the paper's robot (shared docs, mujoco-notes) and the checks that refuse an unstable setting."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

from ...errors import ConfigError

#: the relative tolerance within which a duration counts as a whole number of timesteps
_WHOLE = 1e-9


def _steps(duration: float, dt: float) -> float:
    """``duration / dt`` when it is a whole number (within :data:`_WHOLE`), else NaN."""
    n = duration / dt
    return float(round(n)) if abs(n - round(n)) <= _WHOLE * max(1.0, n) else math.nan


@dataclass(frozen=True)
class MujocoSettings:
    """One MuJoCo plant's contact model and clocks (SI units).

    ``solref = (time constant, damping ratio)`` and ``solimp = (dmin, dmax, width, midpoint, power)``
    are MuJoCo's soft-constraint parameters, the same on the feet and the floor. A step of the
    plant: computed torque at ``control_rate`` (zero-order hold), and after the foot-strike a
    push-off force pulse of ``push_off_pulse`` s and ``torque_off`` s of zero joint torques; the
    stance foot slipping more than ``max_slip`` m is ``slip``, a stance foot more than ``lift_off``
    m above the floor is ``flight``. In the first ``impact_window`` s after the strike the trailing
    foot may still touch the floor and the new stance rate may still be rising (the impact through
    the contact spreads over a few ms). An external push is a force pulse of ``push_pulse`` s.
    """

    timestep: float = 0.00025
    solref: tuple[float, float] = (0.002, 1.0)
    solimp: tuple[float, float, float, float, float] = (0.5, 0.95, 0.001, 0.5, 2.0)
    friction: float = 2.0
    cone: str = "elliptic"
    iterations: int = 100
    tolerance: float = 1e-12
    control_rate: float = 4000.0
    push_off_pulse: float = 0.001
    torque_off: float = 0.003
    max_slip: float = 0.005
    lift_off: float = 0.001
    foot_radius: float = 0.002
    impact_window: float = 0.02
    push_pulse: float = 0.001

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any] | Any) -> MujocoSettings:
        """From a ``mujoco:`` mapping (or an object with these attribute names), checked."""
        names = {f.name for f in fields(cls)}
        if not isinstance(values, Mapping):
            values = {n: getattr(values, n) for n in names if hasattr(values, n)}
        unknown = sorted(set(values) - names)
        if unknown:
            raise ConfigError(f"mujoco.{unknown[0]}: unknown setting (known: {', '.join(sorted(names))})")
        kw = dict(values)
        for k in ("solref", "solimp"):
            if k in kw:
                kw[k] = tuple(float(x) for x in kw[k])
        return cls(**kw).check()

    @property
    def control_steps(self) -> int:
        """Timesteps per control period."""
        return int(_steps(1.0 / self.control_rate, self.timestep))

    @property
    def pulse_steps(self) -> int:
        return int(_steps(self.push_off_pulse, self.timestep))

    @property
    def torque_off_steps(self) -> int:
        return int(_steps(self.torque_off, self.timestep))

    def check(self) -> MujocoSettings:
        """Raise :class:`ConfigError` (one line naming ``mujoco.<field>`` and the allowed range) for a
        setting MuJoCo cannot simulate stably or this plant cannot honour; return ``self``."""
        dt = self.timestep

        def bad(name: str, why: str) -> None:
            raise ConfigError(f"mujoco.{name}: {getattr(self, name)!r} {why}")

        if not (math.isfinite(dt) and 1e-6 <= dt <= 0.002):
            bad("timestep", "must be in [1e-06, 0.002] s")
        if len(self.solref) != 2 or not all(math.isfinite(x) for x in self.solref):
            bad("solref", "must be two finite numbers (time constant s, damping ratio)")
        if self.solref[0] < 2.0 * dt:
            bad("solref", f"time constant must be at least two timesteps (>= {2 * dt:g} s): a stiffer "
                "contact is unstable")
        if not 0.1 <= self.solref[1] <= 10.0:
            bad("solref", "damping ratio must be in [0.1, 10] (1: critically damped)")
        if len(self.solimp) != 5 or not all(math.isfinite(x) for x in self.solimp):
            bad("solimp", "must be five finite numbers (dmin, dmax, width, midpoint, power)")
        dmin, dmax, width, mid, power = self.solimp
        if not 0.0 < dmin <= dmax < 1.0:
            bad("solimp", "needs 0 < dmin <= dmax < 1")
        if not (width > 0.0 and 0.0 < mid < 1.0 and power >= 1.0):
            bad("solimp", "needs width > 0, midpoint in (0, 1) and power >= 1")
        if not (math.isfinite(self.friction) and 0.0 < self.friction <= 100.0):
            bad("friction", "must be in (0, 100]")
        if self.cone not in ("elliptic", "pyramidal"):
            bad("cone", "must be elliptic or pyramidal")
        if not (isinstance(self.iterations, int) and 1 <= self.iterations <= 10000):
            bad("iterations", "must be an integer in [1, 10000]")
        if not 0.0 < self.tolerance <= 1e-3:
            bad("tolerance", "must be in (0, 0.001]")
        if not (self.control_rate > 0 and _steps(1.0 / self.control_rate, dt) >= 1):
            bad("control_rate", f"must divide the timestep rate {1 / dt:g} Hz a whole number of times")
        if not (self.push_off_pulse > 0 and _steps(self.push_off_pulse, dt) >= 1):
            bad("push_off_pulse", f"must be a positive whole number of timesteps ({dt:g} s)")
        if not (self.torque_off >= 0 and math.isfinite(_steps(self.torque_off, dt))):
            bad("torque_off", f"must be zero or a whole number of timesteps ({dt:g} s)")
        if not 0.0 < self.max_slip <= 1.0:
            bad("max_slip", "must be in (0, 1] m")
        if not 0.0 < self.lift_off <= 0.1:
            bad("lift_off", "must be in (0, 0.1] m")
        if not 0.0 < self.foot_radius <= 0.05:
            bad("foot_radius", "must be in (0, 0.05] m")
        if not 0.0 < self.push_pulse <= 1.0:
            bad("push_pulse", "must be in (0, 1] s")
        if not self.torque_off <= self.impact_window <= 0.5:
            bad("impact_window", f"must be in [torque_off = {self.torque_off:g}, 0.5] s")
        return self


__all__ = ["MujocoSettings"]
