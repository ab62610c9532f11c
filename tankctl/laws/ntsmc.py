"""Non-singular terminal sliding-mode control (paper §3.3, errata per docs/laws.md).

g = h1 |e|^α sgn(e) + h2 e + h3 e³ + h4 |ė|^β sgn(ė)
s = ė + I,   I = ∫ g dt
u = (1/C)[r̈ + Aθ̇ + Bθ + g + K tanh(s/Ω)]

I integrates after the output is computed, and freezes while the output is
clamped and g pushes further into the clamp (without that I reaches ~220
during the first saturation and s never comes back to zero).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from tankctl.core.bounds import NONNEGATIVE, POSITIVE
from tankctl.core.units import clamp
from tankctl.laws.base import LawInput, LawModel, LawOutput, OutputLimits, finite_or, sig


@dataclass(frozen=True)
class NtsmcGains:
    alpha: float = field(default=0.1, metadata={"gt": 0.0, "lt": 1.0})
    beta: float = field(default=0.35, metadata={"gt": 0.0, "lt": 1.0})
    h1: float = field(default=3.8, metadata=NONNEGATIVE)
    h2: float = field(default=2.068, metadata=NONNEGATIVE)
    h3: float = field(default=0.5, metadata=NONNEGATIVE)
    h4: float = field(default=2.75, metadata=NONNEGATIVE)
    k: float = field(default=1.5, metadata=NONNEGATIVE)
    omega: float = field(default=0.035, metadata=POSITIVE)
    derivative_tau_s: float | None = field(default=None, metadata=POSITIVE)
    """This law's derivative filter τ; None: the gain set's ``derivative_tau_s``."""


class Ntsmc:
    """Non-singular terminal sliding mode (the paper's NTSMC, docs/laws.md).

    s = ė + I, I = ∫ g, g = h₁|e|^α sgn e + h₂e + h₃e³ + h₄|ė|^β sgn ė;
    u = (1/C)[r̈ + Aθ̇ + Bθ + g + K tanh(s/Ω)], clamped. The integral is frozen while the
    output is clamped and g pushes further into the clamp (anti-windup).

    :param gains: this law's parameters (``NtsmcGains``).
    :param model: the law model θ̈ = −Aθ̇ − Bθ + Cu the equations use.
    :param limits: the output clamp.
    """

    name = "ntsmc"

    def __init__(self, gains: NtsmcGains, model: LawModel, limits: OutputLimits):
        self.gains = gains
        self.model = model
        self.u_min_v = limits.u_min_v
        self.u_max_v = limits.u_max_v
        self.integral = 0.0

    def reset(self) -> None:
        self.integral = 0.0

    def _terms(self, x: LawInput) -> tuple[float, float, float]:
        """(g, ė, the part of C·u that does not depend on I)."""
        g, m = self.gains, self.model
        e = x.r_v - x.theta_v
        e_dot = x.r_dot - x.theta_dot
        g_term = g.h1 * sig(e, g.alpha) + g.h2 * e + g.h3 * e * e * e + g.h4 * sig(e_dot, g.beta)
        base = x.r_ddot + m.a * x.theta_dot + m.b * x.theta_v + g_term
        return g_term, e_dot, base

    def update(self, x: LawInput) -> LawOutput:
        g_term, e_dot, base = self._terms(x)
        s = e_dot + self.integral
        u_raw = (base + self.gains.k * math.tanh(s / self.gains.omega)) / self.model.c
        if not ((u_raw > self.u_max_v and g_term > 0.0) or (u_raw < self.u_min_v and g_term < 0.0)):
            self.integral = finite_or(self.integral + x.dt_s * g_term, self.integral)
        return LawOutput(clamp(u_raw, self.u_min_v, self.u_max_v), u_raw, s)

    def initialize(self, u_v: float, x: LawInput) -> None:
        # Solve C·u = base + K·tanh((ė + I)/Ω) for I; if u is out of the law's reach
        # (|tanh| would have to be >= 1) take the nearest reachable I.
        _, e_dot, base = self._terms(x)
        k = self.gains.k
        if k == 0.0:
            return
        z = (self.model.c * u_v - base) / k
        z = min(max(z, -0.999999), 0.999999)
        target = finite_or(self.gains.omega * math.atanh(z) - e_dot, 0.0)
        self.integral = self._nearest_to_zero(target, e_dot, base)

    def _nearest_to_zero(self, target: float, e_dot: float, base: float) -> float:
        """Where the clamp gives the same output over a range of I (the last output is
        out of the law's reach, or at a limit), the I of that range nearest 0: parking I
        deep in tanh's saturation (|I| ~ 7·Ω) can take minutes of ∫g to undo."""
        g, c = self.gains, self.model.c
        u = clamp(
            (base + g.k * math.tanh((e_dot + target) / g.omega)) / c, self.u_min_v, self.u_max_v
        )
        if u >= self.u_max_v:
            z_edge = (c * self.u_max_v - base) / g.k  # tanh must be at least this
            if z_edge <= -1.0:
                return 0.0
            edge = g.omega * math.atanh(min(z_edge, 0.999999)) - e_dot
            return finite_or(max(0.0, edge) if edge <= target else target, target)
        if u <= self.u_min_v:
            z_edge = (c * self.u_min_v - base) / g.k  # tanh must be at most this
            if z_edge >= 1.0:
                return 0.0
            edge = g.omega * math.atanh(max(z_edge, -0.999999)) - e_dot
            return finite_or(min(0.0, edge) if edge >= target else target, target)
        return target
