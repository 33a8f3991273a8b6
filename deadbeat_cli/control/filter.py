"""A Kalman filter on the 1-D step-to-step map: the mid-stance speed the controller decides on.

The state is the mid-stance speed ``s_k``; the process is the fitted map (eq. 11),
``s_{k+1} = F_bar(s_k, a_k, p_k) + w_k``, and the measurement is ``z_k = s_k + v_k``,
``v_k ~ N(0, R)`` with ``R = controller.sensor_noise^2``. One step of the filter (Kalman 1960; the
map linearised at the previous estimate, as the extended Kalman filter does):

- time update: ``m^- = F_bar(m_{k-1}, a, p)``,
  ``P^- = (dF_bar/ds)^2 P_{k-1} + var_GP(m_{k-1}, a, p) + q^2`` (the fitted GP's predictive variance
  and ``q = controller.process_noise`` are the model's uncertainty: pushes, model error);
- measurement update: ``K = P^- / (P^- + R)``, ``m = m^- + K (z - m^-)``, ``P = (1 - K) P^-``.

With no prior (the first step) the estimate is the measurement, with variance ``R``. A validation
gate (Bar-Shalom and Fortmann, *Tracking and Data Association*, 1988): an innovation ``z - m^-``
beyond ``gate`` standard deviations ``sqrt(P^- + R)`` is a disturbance the map did not predict (a
push), so the prediction is dropped and the estimate is the measurement alone. Pure functions
on a small dataclass; the controller that keeps the state is ``scenarios.controllers``'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Estimate:
    """A Gaussian belief about the mid-stance speed: mean (rad/s) and variance ((rad/s)^2)."""

    mean: float
    variance: float


def predict(previous: Estimate, mean: float, slope: float, model_variance: float,
            process_noise: float) -> Estimate:
    """Time update: the map's mean at the previous estimate and the applied controls, and the
    variance ``slope^2 P + var_GP + q^2`` (``slope`` = dF_bar/ds there)."""
    return Estimate(float(mean), slope * slope * previous.variance + model_variance
                    + process_noise * process_noise)


def gain(prior_variance: float, sensor_variance: float) -> float:
    """Kalman gain ``P^- / (P^- + R)``; 1 (the measurement) where both are 0."""
    total = prior_variance + sensor_variance
    return 1.0 if total <= 0.0 else prior_variance / total


def update(prior: Estimate | None, measurement: float, sensor_noise: float,
           gate: float | None = None) -> Estimate:
    """Measurement update of ``prior`` with ``measurement`` of std ``sensor_noise``; without a
    prior (or a non-finite one), or with the innovation beyond ``gate`` standard deviations, the
    measurement itself."""
    r = sensor_noise * sensor_noise
    if prior is None or not (math.isfinite(prior.mean) and math.isfinite(prior.variance)) or r == 0.0:
        return Estimate(float(measurement), r)
    innovation = measurement - prior.mean
    if gate is not None and innovation * innovation > gate * gate * (prior.variance + r):
        return Estimate(float(measurement), r)
    k = gain(prior.variance, r)
    return Estimate(prior.mean + k * (measurement - prior.mean), (1.0 - k) * prior.variance)
