"""PID baseline: parallel form on e, derivative on the filtered measurement.

u = kp·e + I − kd·θ̇,   I ← I + ki·e·dt

Anti-windup by conditional integration: I does not move while the output is
clamped and e pushes further into the clamp. Or, with ``tracking_s`` = T_t > 0,
back-calculation: I ← I + ki·e·dt + (dt/T_t)·(u − u_raw), the textbook PI's
anti-windup (Åström & Hägglund). Derivative on the measurement means setpoint
steps do not kick.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from tankctl.core.bounds import NONNEGATIVE, POSITIVE
from tankctl.core.units import clamp
from tankctl.laws import arrays
from tankctl.laws.arrays import Array, Params
from tankctl.laws.base import LawInput, LawModel, LawOutput, LawTerms, OutputLimits, finite_or

_NAN = float("nan")


@dataclass(frozen=True)
class PidGains:
    """Parallel PID on e, derivative on the filtered measurement."""

    kp: float = field(default=1.0, metadata=NONNEGATIVE)
    ki: float = field(default=0.05, metadata=NONNEGATIVE)
    """Integral gain, volts per (volt·second)."""
    kd: float = field(default=0.0, metadata=NONNEGATIVE)
    """Derivative gain, volts per (volt/second)."""
    derivative_tau_s: float | None = field(default=None, metadata=POSITIVE)
    """This law's derivative filter τ; None: the gain set's ``derivative_tau_s``."""
    tracking_s: float = field(default=0.0, metadata=NONNEGATIVE)
    """Back-calculation anti-windup time constant T_t: I also moves by (dt/T_t)·(u − u_raw)
    (the textbook PI's anti-windup); 0: conditional integration (the freeze rule)."""


class Pid:
    """Parallel PID on e with the derivative on the filtered measurement, conditional
    integration (no integration while clamped and pushing further) and a bumpless start.

    :param gains: this law's parameters (``PidGains``).
    :param model: the law model θ̈ = −Aθ̇ − Bθ + Cu the equations use.
    :param limits: the output clamp.
    """

    name = "pid"

    def __init__(self, gains: PidGains, model: LawModel, limits: OutputLimits):
        self.gains = gains
        self.model = model  # unused by PID; kept so every law is built the same way
        self.u_min_v = limits.u_min_v
        self.u_max_v = limits.u_max_v
        self.integral = 0.0
        self._x: LawInput | None = None
        self._i = _NAN

    def reset(self) -> None:
        self.integral = 0.0

    def update(self, x: LawInput) -> LawOutput:
        g = self.gains
        e = x.r_v - x.theta_v
        u_raw = g.kp * e + self.integral - g.kd * x.theta_dot
        self._x = x  # the terms are recomputed from these on demand
        self._i = self.integral
        u = clamp(u_raw, self.u_min_v, self.u_max_v)
        if g.tracking_s > 0.0:
            frac = min(1.0, x.dt_s / g.tracking_s)
            moved = self.integral + g.ki * e * x.dt_s + frac * (u - u_raw)
            self.integral = finite_or(moved, self.integral)
        elif not ((u_raw > self.u_max_v and e > 0.0) or (u_raw < self.u_min_v and e < 0.0)):
            self.integral = finite_or(self.integral + g.ki * e * x.dt_s, self.integral)
        return LawOutput(u, u_raw, e)

    def terms(self) -> tuple[float, ...]:
        """The last update's ``LawTerms`` (as a plain tuple: the loop logs it)."""
        x, g = self._x, self.gains
        if x is None:
            return (_NAN,) * 7
        return (_NAN, _NAN, _NAN, _NAN, g.kp * (x.r_v - x.theta_v), self._i, -g.kd * x.theta_dot)

    @property
    def components(self) -> LawTerms:
        return LawTerms(*self.terms())

    def initialize(self, u_v: float, x: LawInput) -> None:
        e = x.r_v - x.theta_v
        start = u_v - self.gains.kp * e + self.gains.kd * x.theta_dot
        self.integral = finite_or(start, 0.0)


class PidArray:
    """``Pid`` over arrays of runs, expression for expression (tankctl/laws/arrays.py)."""

    def __init__(self, gains: Sequence[PidGains], models: Sequence[LawModel], limits: OutputLimits):
        self.p = Params(gains)
        self.lo, self.hi = limits.u_min_v, limits.u_max_v
        self.integral = np.zeros(len(gains))

    def update(
        self, r: Array, r_dot: Array, r_ddot: Array, theta: Array, theta_dot: Array, dt: float
    ) -> tuple[Array, Array, Array]:
        p, keep = self.p, arrays.keep_finite
        e = r - theta
        u_raw = p.kp * e + self.integral - p.kd * theta_dot
        u = arrays.clamp(u_raw, self.lo, self.hi)
        freeze = ((u_raw > self.hi) & (e > 0.0)) | ((u_raw < self.lo) & (e < 0.0))
        plain = np.where(freeze, self.integral, keep(self.integral + p.ki * e * dt, self.integral))
        track = p.tracking_s > 0.0
        if track.any():
            with np.errstate(divide="ignore", invalid="ignore"):
                frac = np.minimum(1.0, dt / p.tracking_s)
                moved = self.integral + p.ki * e * dt + frac * (u - u_raw)
            plain = np.where(track, keep(moved, self.integral), plain)
        self.integral = plain
        return u, u_raw, e
