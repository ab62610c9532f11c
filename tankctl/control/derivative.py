"""The filtered derivative of the level that every law sees as θ̇ (docs/laws.md).

D_k = (τ·D_{k−1} + θ_k − θ_{k−1}) / (τ + T_s): a first-order filtered difference, never
a raw backward difference of a quantized signal (12-bit steps at 10 ms make ~0.5 V/s
of derivative noise). The first sample only sets θ_{k−1}.
"""

from __future__ import annotations

import numpy as np

Array = np.ndarray


class DerivativeFilter:
    """The scalar form (the runtime's ``Controller``)."""

    def __init__(self, tau_s: float):
        self.tau_s = tau_s
        self.value = 0.0
        self._last: float | None = None

    def update(self, theta_v: float, dt_s: float) -> float:
        last = self._last
        self._last = theta_v
        if last is None:
            return self.value
        self.value = (self.tau_s * self.value + theta_v - last) / (self.tau_s + dt_s)
        return self.value


class DerivativeArray:
    """The array form: one filter per run, each with its own τ."""

    def __init__(self, tau_s: Array):
        self.tau_s = tau_s
        self.value = np.zeros(tau_s.shape)
        self._last: Array | None = None

    def update(self, theta_v: Array, dt_s: float) -> Array:
        last = self._last
        self._last = theta_v
        if last is not None:
            self.value = (self.tau_s * self.value + theta_v - last) / (self.tau_s + dt_s)
        return self.value
