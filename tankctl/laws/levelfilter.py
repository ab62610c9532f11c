"""A first-order filter on what a law measures: the level and its derivative.

Sensor noise reaching u through the proportional and derivative terms is most of
a law's pump wiggle (total variation of u): 2 mV rms at 100 ms through Kc ≈ 3 V/V
alone is ~0.07 V/s. A low-pass of τ on θ (and, the filters being linear, the same
low-pass on the runtime's θ̇, which equals the derivative of the filtered θ) cuts
that about τ/dt-fold, at the price of τ more lag in the loop. With a reference
model the reference goes through the same filter, so on the model the filtered
error stays zero through a step (a filtered θ against an unfiltered y_ref would
lag it by τ and read as error). Added to the paper's laws (docs/control.md).

    y ← y + (1 − e^(−dt/τ))·(x − y),   starting at the first sample.
"""

from __future__ import annotations

import math

import numpy as np

from tankctl.laws.arrays import Array


class LevelFilter:
    """Filters (θ, θ̇, r, ṙ) together; ``peek`` is pure, ``commit`` keeps its result."""

    def __init__(self, tau_s: float):
        self.tau_s = tau_s
        self._dt_s, self._a = 0.0, 0.0
        self.reset()

    def reset(self) -> None:
        self._state: tuple[float, float, float, float] | None = None
        self._next: tuple[float, float, float, float] | None = None

    def peek(
        self, theta_v: float, theta_dot: float, r_v: float, r_dot: float, dt_s: float
    ) -> tuple[float, float, float, float]:
        """This cycle's filtered (θ, θ̇, r, ṙ), without moving the filter."""
        raw = (theta_v, theta_dot, r_v, r_dot)
        old = self._state
        if old is None:
            self._next = raw
            return raw
        if dt_s != self._dt_s:  # one exp per period, not per cycle
            self._dt_s, self._a = dt_s, 1.0 - math.exp(-dt_s / self.tau_s)
        a = self._a
        new = (
            old[0] + a * (raw[0] - old[0]),
            old[1] + a * (raw[1] - old[1]),
            old[2] + a * (raw[2] - old[2]),
            old[3] + a * (raw[3] - old[3]),
        )
        self._next = new
        return new

    def commit(self) -> None:
        if self._next is not None:
            self._state, self._next = self._next, None


class LevelFilterArray:
    """``LevelFilter`` over arrays of runs (fixed dt); runs with τ = 0 pass unfiltered."""

    def __init__(self, tau_s: Array):
        self.on = tau_s > 0.0
        self.tau_s = np.where(self.on, tau_s, 1.0)
        self.state: list[Array] | None = None

    def update(self, xs: list[Array], dt_s: float) -> list[Array]:
        """This cycle's filtered (θ, θ̇, r, ṙ), the state moved on (peek + commit)."""
        if self.state is None:
            self.state = [x.copy() for x in xs]
            self.a = 1.0 - np.exp(-dt_s / self.tau_s)  # the batch's dt is fixed
            return xs
        a = self.a
        self.state = [old + a * (x - old) for old, x in zip(self.state, xs, strict=True)]
        return [np.where(self.on, f, x) for f, x in zip(self.state, xs, strict=True)]
