"""Learning from the robot's own steps: an online correction of the fitted map (``controller.adapt``).

The fitted map ``F_bar`` (eq. 11) was learnt on the model. On a plant that differs from it, the
one-step deadbeat controller keeps a steady error: every step it asks ``F_bar`` for controls that
the plant answers slightly differently. :class:`AdaptiveStepMap` adds a Gaussian-process
correction ``c(x)`` of the map's error at the steps the robot actually took,

    F_plant(x) ~ F_bar(x) + c(x),   c ~ GP(0, sigma^2 k(x, x')) + noise,

with the fitted GP's kernel shape (length scales in the training box, Matern 5/2 or RBF) and its
own amplitude ``sigma`` and noise. After each step ``(x = (s, a, p), next speed)`` the correction
is conditioned on the last ``window`` steps (bounded memory; the Cholesky factor of at most
``window`` rows is rebuilt, so the time per update is bounded too). The correction enters the
controller's refinement (eqs. 14-15) through ``mean``; the affine terms that seed it (eqs. 12-13)
are the model's.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from .gp import Box, StepMapModel


def _kernel_shape(model: StepMapModel) -> tuple[np.ndarray, bool]:
    """The fitted GP's length scales (unit box) and whether it is RBF (else Matern 5/2)."""
    if model._fast is None:
        return np.full(3, 0.3), False
    return model._fast.ls, model._fast.rbf


class AdaptiveStepMap:
    """``F_bar + c``: the fitted map plus an online GP correction from observed steps.

    Satisfies ``control.deadbeat.StepMap``; :meth:`observe` adds a step. ``sigma`` and ``noise``
    are the correction's prior standard deviation and observation noise (rad/s).
    """

    def __init__(self, model: StepMapModel, *, window: int = 30, sigma: float = 0.05,
                 noise: float = 1e-4):
        if window < 1 or not (sigma > 0 and noise > 0):
            raise ValueError("window >= 1, sigma > 0 and noise > 0 are needed")
        self.model = model
        self.box: Box = model.box
        self.window = window
        self.sigma2 = sigma * sigma
        self.noise2 = noise * noise
        self.ls, self.rbf = _kernel_shape(model)
        self._span = self.box.high - self.box.low
        self._X: deque[np.ndarray] = deque(maxlen=window)
        self._r: deque[float] = deque(maxlen=window)
        self._Z = np.zeros((0, 3))
        self._alpha = np.zeros(0)

    # -- the StepMap interface: affine terms from the model, the mean corrected
    def f(self, s: float) -> float:
        return self.model.f(s)

    def g1(self, s: float) -> float:
        return self.model.g1(s)

    def g2(self, s: float) -> float:
        return self.model.g2(s)

    def mean(self, s: float, a: float, p: float) -> float:
        return self.model.mean(s, a, p) + self.correction(np.array([s, a, p]))

    # -- the correction
    def _z(self, X: np.ndarray) -> np.ndarray:
        return (np.atleast_2d(X) - self.box.low) / self._span / self.ls

    def _k(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        r = np.sqrt(np.maximum(((A[:, None, :] - B[None, :, :]) ** 2).sum(-1), 0.0))
        if self.rbf:
            return self.sigma2 * np.exp(-0.5 * r * r)
        q = math.sqrt(5.0) * r
        return self.sigma2 * (1.0 + q + q * q / 3.0) * np.exp(-q)

    def correction(self, x: np.ndarray) -> float:
        """Posterior mean of the map's error at ``x = (s, a, p)`` (0 before any step)."""
        if not len(self._alpha):
            return 0.0
        return float(self._k(self._z(x), self._Z)[0] @ self._alpha)

    @property
    def observed(self) -> int:
        return len(self._r)

    def observe(self, x: np.ndarray, next_speed: float) -> None:
        """Condition the correction on one step the plant took (``next_speed`` NaN: ignored)."""
        if not math.isfinite(next_speed):
            return
        x = np.asarray(x, dtype=float)
        self._X.append(x)
        self._r.append(float(next_speed) - self.model.mean(*x))
        self._Z = self._z(np.array(self._X))
        K = self._k(self._Z, self._Z) + self.noise2 * np.eye(len(self._Z))
        self._alpha = cho_solve(cho_factor(K, lower=True), np.array(self._r))
