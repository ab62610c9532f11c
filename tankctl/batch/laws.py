"""The batch simulator's laws: the array form of each built-in law (beside its scalar
form in ``tankctl.laws``, e.g. ``SmcArray`` in tankctl/laws/smc.py), the reference
model's array form for the NTSMC, and a user's law stepped per run.

Parameters are arrays over runs, so every run may have its own gains.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from tankctl.config import LawModel, OutputLimits
from tankctl.laws.ntsmc import NtsmcArray
from tankctl.laws.pid import PidArray
from tankctl.laws.smc import SmcArray
from tankctl.laws.smcr import SmcrArray
from tankctl.laws.tsmc import TsmcArray

Array = np.ndarray


def _col(items: Sequence[Any], name: str) -> Array:
    return np.array([float(getattr(item, name)) for item in items])


class BatchReference:
    """``laws.reference.ReferenceModel`` for the runs whose gains have one (fixed dt)."""

    def __init__(self, gains: Sequence[Any], limits: OutputLimits, derivative_tau_s: Array):
        self.on = _col(gains, "reference_gain") > 0.0
        self.gain = np.where(self.on, _col(gains, "reference_gain"), 1.0)
        self.tau = np.where(self.on, _col(gains, "reference_tau_s"), 1.0)
        self.dead = _col(gains, "reference_dead_time_s")
        self.lag = _col(gains, "reference_lag_s")
        self.weight = _col(gains, "reference_weight")
        self.gain_range = _col(gains, "reference_gain_range")
        self.adapt = self.on & (self.gain_range > 1.0)
        self.k = self.gain.copy()
        self.lo = limits.u_min_v
        self.hi = np.maximum(limits.u_min_v, limits.u_max_v - _col(gains, "reference_headroom_v"))
        self.tau_d = derivative_tau_s
        self.buf: Array | None = None

    def now(self, r: Array, theta: Array, dt: float) -> tuple[Array, Array, Array]:
        """(u_ff, y_ref, D(y_ref)); every run not using the model gets (0, r, r_dot)."""
        n = r.size
        if self.buf is None:
            self.delay = np.maximum(0, np.round(self.dead / dt)).astype(int)
            self.size = int(self.delay.max()) + 1
            self.buf = np.repeat(theta[:, None], self.size, axis=1)
            self.pos = 0  # column of y_m(k)
            self.rows = np.arange(n)
            self.d = np.zeros(n)
            self.y_ref_last = theta.copy()
            self.decay = np.exp(-dt / self.tau)
            self.u_avg = np.full(n, np.nan)
            self.level_avg = np.zeros(n)
            self.r_last = np.full(n, np.nan)
            self.steady_s = np.zeros(n)
            y_ref = theta.copy()
        else:
            y_ref = self.buf[self.rows, (self.pos - self.delay) % self.size]
            self.d = (self.tau_d * self.d + y_ref - self.y_ref_last) / (self.tau_d + dt)
        self.y_ref_last = y_ref
        if self.adapt.any():
            self._adapt(r, dt)
        y_m = self.buf[:, self.pos]
        u_m = (r + (self.tau / self.lag) * (r - y_m)) / self.k
        u_m = np.minimum(np.maximum(u_m, self.lo), self.hi)
        self.u_m = u_m
        return np.where(self.on, self.weight * u_m, 0.0), y_ref, self.d

    def _adapt(self, r: Array, dt: float) -> None:
        """``ReferenceModel._adapt``: K := mean level / mean output at a step."""
        first = np.isnan(self.r_last)
        changed = ~first & (r != self.r_last)
        self.r_last = r.copy()
        if not changed.any():
            self.steady_s = self.steady_s + dt
            return
        with np.errstate(divide="ignore", invalid="ignore"):
            k = np.clip(
                self.level_avg / self.u_avg,
                self.gain / self.gain_range,
                self.gain * self.gain_range,
            )
        use = (
            self.adapt & changed & (self.steady_s >= self.tau) & ~np.isnan(self.u_avg)
            & (self.u_avg > 0.1)
        )  # fmt: skip
        self.k = np.where(use, k, self.k)
        self.steady_s = np.where(changed, 0.0, self.steady_s + dt)

    def observe(self, u: Array, theta: Array) -> None:
        """``ReferenceModel.observe``: the averages, low-passed with T."""
        if not self.adapt.any():
            return
        a = 1.0 - self.decay
        start = np.isnan(self.u_avg)
        self.u_avg = np.where(start, u, self.u_avg + a * (u - self.u_avg))
        self.level_avg = np.where(start, theta, self.level_avg + a * (theta - self.level_avg))

    def advance(self) -> None:
        assert self.buf is not None
        y_ss = self.k * self.u_m
        y_m = y_ss + (self.buf[:, self.pos] - y_ss) * self.decay
        self.pos = (self.pos + 1) % self.size
        self.buf[:, self.pos] = y_m


def ntsmc_array(
    gains: Sequence[Any],
    models: Sequence[LawModel],
    limits: OutputLimits,
    derivative_tau_s: Array | None = None,
) -> NtsmcArray:
    """The NTSMC's array form, with the reference model's for the runs that have one
    (its y_ref filtered with the runs' derivative τ, as the scalar law's)."""
    reference = None
    if any(g.reference_gain > 0.0 for g in gains):
        if derivative_tau_s is None:  # as the scalar law built without the gain set
            derivative_tau_s = np.array([g.derivative_tau_s or 1.0 for g in gains])
        reference = BatchReference(gains, limits, derivative_tau_s)
    return NtsmcArray(gains, models, limits, reference)


BatchLaw = SmcArray | TsmcArray | NtsmcArray | PidArray | SmcrArray

BATCH_LAWS: dict[str, type[BatchLaw]] = {
    "smc": SmcArray,
    "tsmc": TsmcArray,
    "ntsmc": NtsmcArray,
    "pid": PidArray,
    "smcr": SmcrArray,
}


class ScalarLaws:
    """The batch form of a law without a vectorised one (a user's law): one scalar law
    per run, stepped in a Python loop. Slower, the same numbers as the runtime's. A law
    that raises gives NaN for that run, which the batch loop trips (0 V) as the runtime
    does."""

    def __init__(self, law: str, gains: Sequence[Any], limits: OutputLimits):
        from tankctl.laws import LawInput, make_law

        self._input = LawInput
        self.laws = [make_law(law, g, limits) for g in gains]

    def update(
        self, r: Array, r_dot: Array, r_ddot: Array, theta: Array, theta_dot: Array, dt: float
    ) -> tuple[Array, Array, Array]:
        n = len(self.laws)
        u, u_raw, s = np.empty(n), np.empty(n), np.empty(n)
        make = self._input
        for i, law in enumerate(self.laws):
            try:
                out = law.update(
                    make(
                        float(r[i]),
                        float(r_dot[i]),
                        float(r_ddot[i]),
                        float(theta[i]),
                        float(theta_dot[i]),
                        dt,
                    )
                )
                u[i], u_raw[i], s[i] = out
            except Exception:
                u[i], u_raw[i], s[i] = 0.0, np.nan, np.nan
        return u, u_raw, s
