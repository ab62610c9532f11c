"""Terminal sliding-mode control (paper §3.2; surface of its Eq 17, signs per docs/laws.md).

s = ė + β |e|^(q/p) sgn(e)
u = (1/C)[r̈ + Aθ̇ + Bθ + β (q/p) max(|e|, ε)^(q/p − 1) ė + w sat(s/Ω)]

The guard ε keeps the (q/p − 1) < 0 power finite: with 12-bit quantization
e is often exactly 0.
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
    sig,
)

_NAN = float("nan")


@dataclass(frozen=True)
class TsmcGains:
    p: int = field(default=3, metadata={"ge": 1})
    q: int = field(default=1, metadata={"ge": 1})
    beta: float = field(default=0.2, metadata=POSITIVE)
    w: float = field(default=3.2, metadata=NONNEGATIVE)
    omega: float = field(default=0.035, metadata=POSITIVE)
    eps: float = field(default=1e-3, metadata=POSITIVE)
    """Singularity guard on |e| in the (q/p − 1) power (1e-3 V works, 1e-6 does not)."""
    derivative_tau_s: float | None = field(default=None, metadata=POSITIVE)
    """This law's derivative filter τ; None: the gain set's ``derivative_tau_s``."""

    def check(self) -> None:
        if self.q >= self.p:
            raise ValueError("tsmc needs q < p (0 < q/p < 1)")


class Tsmc:
    """Terminal sliding mode (the paper's TSMC, docs/laws.md).

    s = ė + β|e|^(q/p) sgn e; u = (1/C)[r̈ + Aθ̇ + Bθ + β(q/p) max(|e|, ε)^(q/p−1) ė
    + w sat(s/Ω)], clamped. ε guards the singular power at e = 0.

    :param gains: this law's parameters (``TsmcGains``).
    :param model: the law model θ̈ = −Aθ̇ − Bθ + Cu the equations use.
    :param limits: the output clamp.
    """

    name = "tsmc"

    def __init__(self, gains: TsmcGains, model: LawModel, limits: OutputLimits):
        self.gains = gains
        self.model = model
        self.u_min_v = limits.u_min_v
        self.u_max_v = limits.u_max_v
        self._ratio = gains.q / gains.p
        self._x: LawInput | None = None

    def reset(self) -> None:
        pass  # stateless

    def initialize(self, u_v: float, x: LawInput) -> None:
        pass  # no integral: a switch to TSMC may jump, and the jump is logged

    def update(self, x: LawInput) -> LawOutput:
        g, m, ratio = self.gains, self.model, self._ratio
        e = x.r_v - x.theta_v
        e_dot = x.r_dot - x.theta_dot
        s = e_dot + g.beta * sig(e, ratio)
        terminal = g.beta * ratio * max(abs(e), g.eps) ** (ratio - 1.0) * e_dot
        u_raw = (
            x.r_ddot + m.a * x.theta_dot + m.b * x.theta_v + terminal + g.w * sat(s / g.omega)
        ) / m.c
        self._x = x  # the terms are recomputed from it on demand: no cost per update
        return LawOutput(clamp(u_raw, self.u_min_v, self.u_max_v), u_raw, s)

    def terms(self) -> tuple[float, ...]:
        """The last update's ``LawTerms`` (as a plain tuple: the loop logs it)."""
        x = self._x
        if x is None:
            return (_NAN,) * 7
        g, m, ratio = self.gains, self.model, self._ratio
        e = x.r_v - x.theta_v
        e_dot = x.r_dot - x.theta_dot
        s = e_dot + g.beta * sig(e, ratio)
        terminal = g.beta * ratio * max(abs(e), g.eps) ** (ratio - 1.0) * e_dot
        eq = x.r_ddot + m.a * x.theta_dot + m.b * x.theta_v + terminal
        return (_NAN, eq / m.c, g.w * sat(s / g.omega) / m.c, _NAN, _NAN, _NAN, _NAN)

    @property
    def components(self) -> LawTerms:
        return LawTerms(*self.terms())


class TsmcArray:
    """``Tsmc`` over arrays of runs, expression for expression (tankctl/laws/arrays.py)."""

    def __init__(
        self, gains: Sequence[TsmcGains], models: Sequence[LawModel], limits: OutputLimits
    ):
        self.p, self.m = Params(gains), Params(models)
        self.ratio = np.array([g.q / g.p for g in gains])
        self.lo, self.hi = limits.u_min_v, limits.u_max_v

    def update(
        self, r: Array, r_dot: Array, r_ddot: Array, theta: Array, theta_dot: Array, dt: float
    ) -> tuple[Array, Array, Array]:
        p, m, ratio = self.p, self.m, self.ratio
        e = r - theta
        e_dot = r_dot - theta_dot
        s = e_dot + p.beta * arrays.sig(e, ratio)
        terminal = p.beta * ratio * np.maximum(np.abs(e), p.eps) ** (ratio - 1.0) * e_dot
        u_raw = (
            r_ddot + m.a * theta_dot + m.b * theta + terminal + p.w * arrays.sat(s / p.omega)
        ) / m.c
        return arrays.clamp(u_raw, self.lo, self.hi), u_raw, s
