"""Classical sliding-mode control (paper §3.1, signs as corrected in docs/laws.md).

s = ė + γ e
u = (1/C)[r̈ + Aθ̇ + Bθ + γ ė + ρ sgn(s)]   (sat(s/φ) with a boundary layer φ > 0)
"""

from __future__ import annotations

from tankctl.config import LawModel, OutputLimits, SmcGains
from tankctl.laws.base import LawInput, LawOutput, clamp, sat, sgn


class Smc:
    name = "smc"

    def __init__(self, gains: SmcGains, model: LawModel, limits: OutputLimits):
        self.gains = gains
        self.model = model
        self.u_min_v = limits.u_min_v
        self.u_max_v = limits.u_max_v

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
        return LawOutput(clamp(u_raw, self.u_min_v, self.u_max_v), u_raw, s)
