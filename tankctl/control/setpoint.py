"""The setpoint path: r, ṙ, r̈ from the operator's target as a step, a ramp, or a
first-order filter (docs/laws.md). A filtered or ramped path starts at the measured
level of its first cycle.
"""

from __future__ import annotations

import math

import numpy as np

Array = np.ndarray


class SetpointPath:
    """The scalar form (the runtime's ``Controller``)."""

    def __init__(self, *, tau_s: float = 0.0, ramp_v_per_s: float = 0.0):
        self.tau_s = tau_s
        self.ramp_v_per_s = ramp_v_per_s
        self.target_v = 0.0
        self.r_v: float | None = None

    def set_target(self, target_v: float) -> None:
        self.target_v = target_v

    def start_at(self, r_v: float) -> None:
        """Where a filtered or ramped path begins (the measured level at the start)."""
        if self.r_v is None:
            self.r_v = r_v

    def update(self, dt_s: float) -> tuple[float, float, float]:
        target = self.target_v
        r = self.r_v
        if r is None or (self.tau_s == 0.0 and self.ramp_v_per_s == 0.0):
            self.r_v = target
            return target, 0.0, 0.0
        if self.tau_s > 0.0:
            r = target + (r - target) * math.exp(-dt_s / self.tau_s)
            self.r_v = r
            r_dot = (target - r) / self.tau_s
            return r, r_dot, -r_dot / self.tau_s
        step = self.ramp_v_per_s * dt_s
        if abs(target - r) <= step:
            self.r_v = target
            return target, 0.0, 0.0
        rate = math.copysign(self.ramp_v_per_s, target - r)
        self.r_v = r + math.copysign(step, target - r)
        return self.r_v, rate, 0.0


class SetpointArray:
    """The array form (fixed dt): each run its own filter τ (0: none); one ramp rate for
    all runs, used where no run has a filter (as the batch simulator's runs are built)."""

    def __init__(self, tau_s: Array, ramp_v_per_s: float, dt_s: float):
        self.filtered = tau_s > 0.0
        self.any_filtered = bool(self.filtered.any())
        self.tau_s = np.where(self.filtered, tau_s, 1.0)
        self.decay = np.where(self.filtered, np.exp(-dt_s / self.tau_s), 0.0)
        self.ramp_v_per_s = ramp_v_per_s
        self.ramp_step = ramp_v_per_s * dt_s
        self.zeros = np.zeros(tau_s.shape)
        self.r_v: Array | None = None

    def update(self, target_v: float, theta_v: Array) -> tuple[Array, Array, Array]:
        """(r, ṙ, r̈) this cycle; ``theta_v`` starts a filtered or ramped path."""
        tgt = target_v
        if self.any_filtered:
            if self.r_v is None:
                self.r_v = theta_v.copy()
            self.r_v = np.where(self.filtered, tgt + (self.r_v - tgt) * self.decay, tgt)
            r = self.r_v
            r_dot = np.where(self.filtered, (tgt - r) / self.tau_s, 0.0)
            return r, r_dot, np.where(self.filtered, -r_dot / self.tau_s, 0.0)
        if self.ramp_v_per_s > 0.0:
            if self.r_v is None:
                self.r_v = theta_v.copy()
            gap = tgt - self.r_v
            arrived = np.abs(gap) <= self.ramp_step
            r_dot = np.where(arrived, 0.0, np.copysign(self.ramp_v_per_s, gap))
            self.r_v = np.where(arrived, tgt, self.r_v + np.copysign(self.ramp_step, gap))
            return self.r_v, r_dot, self.zeros
        return np.full(self.zeros.shape, tgt), self.zeros, self.zeros
