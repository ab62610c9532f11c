"""Classical sliding-mode control (paper §3.1, signs as corrected in docs/laws.md).

s = ė + γ e
u = (1/C)[r̈ + Aθ̇ + Bθ + γ ė + ρ sgn(s)]   (sat(s/φ) with a boundary layer φ > 0)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from tankctl.core.bounds import NONNEGATIVE, POSITIVE
from tankctl.core.units import clamp
from tankctl.laws import arrays
from tankctl.laws.arrays import Array, Params
from tankctl.laws.base import (
    LawInput,
    LawModel,
    LawOutput,
    LawTerms,
    OutputLimits,
    sat,
    sgn,
)

_NAN = float("nan")


@dataclass(frozen=True)
class SmcGains:
    gamma: float = field(default=0.2, metadata=POSITIVE)
    rho: float = field(default=3.2, metadata=NONNEGATIVE)
    phi: float = field(default=0.0, metadata=NONNEGATIVE)
    """Boundary layer: sat(s/phi) instead of sgn(s); 0 keeps the paper's sgn."""
    derivative_tau_s: float | None = field(default=None, metadata=POSITIVE)
    """This law's derivative filter τ; None: the gain set's ``derivative_tau_s``."""


class Smc:
    """Conventional sliding mode (the paper's SMC, docs/laws.md).

    s = ė + γe; u = (1/C)[r̈ + Aθ̇ + Bθ + γė + ρ sgn(s)] (sat(s/φ) with a boundary
    layer φ > 0), clamped.

    :param gains: this law's parameters (``SmcGains``).
    :param model: the law model θ̈ = −Aθ̇ − Bθ + Cu the equations use.
    :param limits: the output clamp.
    """

    name = "smc"

    def __init__(self, gains: SmcGains, model: LawModel, limits: OutputLimits):
        self.gains = gains
        self.model = model
        self.u_min_v = limits.u_min_v
        self.u_max_v = limits.u_max_v
        self._x: LawInput | None = None

    def reset(self) -> None:
        pass  # stateless

    def initialize(self, u_v: float, x: LawInput) -> None:
        pass  # no integral: a switch to SMC may jump, and the jump is logged

    def update(self, x: LawInput) -> LawOutput:
        g, m = self.gains, self.model
        e = x.r_v - x.theta_v
        e_dot = x.r_dot - x.theta_dot
        s = e_dot + g.gamma * e
        switch = sgn(s) if g.phi == 0.0 else sat(s / g.phi)
        u_raw = (
            x.r_ddot + m.a * x.theta_dot + m.b * x.theta_v + g.gamma * e_dot + g.rho * switch
        ) / m.c
        self._x = x  # the terms are recomputed from it on demand: no cost per update
        return LawOutput(clamp(u_raw, self.u_min_v, self.u_max_v), u_raw, s)

    def terms(self) -> tuple[float, ...]:
        """The last update's ``LawTerms`` (as a plain tuple: the loop logs it)."""
        x = self._x
        if x is None:
            return (_NAN,) * 7
        g, m = self.gains, self.model
        e_dot = x.r_dot - x.theta_dot
        s = e_dot + g.gamma * (x.r_v - x.theta_v)
        switch = sgn(s) if g.phi == 0.0 else sat(s / g.phi)
        eq = x.r_ddot + m.a * x.theta_dot + m.b * x.theta_v + g.gamma * e_dot
        return (_NAN, eq / m.c, g.rho * switch / m.c, _NAN, _NAN, _NAN, _NAN)

    @property
    def components(self) -> LawTerms:
        return LawTerms(*self.terms())


class SmcArray:
    """``Smc`` over arrays of runs, expression for expression (tankctl/laws/arrays.py)."""

    def __init__(self, gains: Sequence[SmcGains], models: Sequence[LawModel], limits: OutputLimits):
        self.p, self.m = Params(gains), Params(models)
        self.lo, self.hi = limits.u_min_v, limits.u_max_v

    def update(
        self, r: Array, r_dot: Array, r_ddot: Array, theta: Array, theta_dot: Array, dt: float
    ) -> tuple[Array, Array, Array]:
        p, m = self.p, self.m
        e = r - theta
        e_dot = r_dot - theta_dot
        s = e_dot + p.gamma * e
        with np.errstate(divide="ignore", invalid="ignore"):
            switch = np.where(p.phi == 0.0, arrays.sgn(s), arrays.sat(s / p.phi))
        u_raw = (r_ddot + m.a * theta_dot + m.b * theta + p.gamma * e_dot + p.rho * switch) / m.c
        return arrays.clamp(u_raw, self.lo, self.hi), u_raw, s
