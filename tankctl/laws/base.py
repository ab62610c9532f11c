"""What every control law shares: its inputs and outputs, the clamp, switching functions.

A law is a small class (simple-pid style): frozen parameters given at
construction, explicit state, ``update(inputs) -> LawOutput``. It has no clock,
no I/O and no globals; time comes in as ``dt_s``. Units are the paper's: level
θ and setpoint r in volts of the 0–5 V span, u in pump volts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple, Protocol

from tankctl.core.bounds import NONNEGATIVE, POSITIVE


@dataclass(frozen=True)
class LawModel:
    """θ'' = −a·θ' − b·θ + c·u. Default: the paper's Eq 30 numbers."""

    a: float = field(default=0.2744, metadata=NONNEGATIVE)
    b: float = field(default=0.0061, metadata=NONNEGATIVE)
    c: float = field(default=0.0049, metadata=POSITIVE)


@dataclass(frozen=True)
class OutputLimits:
    u_min_v: float = field(default=0.0, metadata={"ge": 0.0, "le": 5.0})
    u_max_v: float = field(default=5.0, metadata={"ge": 0.0, "le": 5.0})

    def check(self) -> None:
        if self.u_min_v >= self.u_max_v:
            raise ValueError("output.u_min_v must be below output.u_max_v")


class GainSource(Protocol):
    """What a law is built from: a gain set (``tankctl.config.GainSet``) or alike."""

    @property
    def model(self) -> LawModel: ...

    def for_law(self, law: str) -> Any: ...

    def derivative_tau_for(self, law: str) -> float:
        """The τ of the runtime's derivative filter for this law (s)."""
        ...


class LawInput(NamedTuple):
    r_v: float
    """Setpoint r (V)."""
    r_dot: float
    """dr/dt from the setpoint path (V/s); 0 for steps."""
    r_ddot: float
    """d²r/dt² from the setpoint path (V/s²)."""
    theta_v: float
    """Measured level θ (V)."""
    theta_dot: float
    """Filtered derivative of the measured level (V/s)."""
    dt_s: float
    """Time since the previous update (s)."""


class LawOutput(NamedTuple):
    u_v: float
    """Output after the clamp, always inside [u_min, u_max]."""
    u_raw_v: float
    """Output before the clamp (may be outside the limits, or non-finite on a fault)."""
    s: float
    """Sliding surface (for PID: the error)."""


class LawTerms(NamedTuple):
    """What a built-in law's unclamped output is made of (simple-pid's ``components``):
    pump volts that add up to ``u_raw_v``, and the reference output; NaN where the law
    has no such term. Logged as the optional ``/tank/sample`` fields of the same names."""

    u_ff_v: float = math.nan
    """Feedforward: the NTSMC's κ·u_ff from its reference model."""
    u_eq_v: float = math.nan
    """Equivalent control: the model-based part (SMC family: (r̈ + Aθ̇ + Bθ + …)/C with
    the surface's continuous terms; SMCr: θ%/K + its proportional part)."""
    u_sw_v: float = math.nan
    """Switching (reaching) term: K·tanh(s/Ω)/C, ρ·sgn(s)/C, w·sat(s/Ω)/C, K_D·S/(|S|+δ)."""
    r_ref_v: float = math.nan
    """The setpoint the law regulates to: the NTSMC reference model's output y_ref (V)."""
    u_p_v: float = math.nan
    """PID: the proportional term Kp·e."""
    u_i_v: float = math.nan
    """PID: the integral term."""
    u_d_v: float = math.nan
    """PID: the derivative term −Kd·θ̇ (on the measurement)."""


TERM_FIELDS: tuple[str, ...] = LawTerms._fields
NO_TERMS: tuple[float, ...] = tuple(LawTerms())
"""A law without terms (a user's law, MANUAL, a trip): every field absent from the log."""


def law_terms(law: object) -> tuple[float, ...]:
    """The last update's terms of ``law`` in TERM_FIELDS order; NO_TERMS if it has none."""
    terms = getattr(law, "terms", None)
    return terms() if terms is not None else NO_TERMS


class Law(Protocol):
    name: str
    u_min_v: float
    u_max_v: float

    def update(self, x: LawInput) -> LawOutput: ...

    def reset(self) -> None:
        """Forget all internal state."""

    def initialize(self, u_v: float, x: LawInput) -> None:
        """Bumpless start: set the internal state so that ``update(x)`` gives ``u_v``
        where the law has the freedom (its integral); laws without one do nothing."""


def sgn(x: float) -> float:
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


def sat(x: float) -> float:
    """Unit saturation: x clipped to [-1, 1]."""
    return 1.0 if x > 1.0 else (-1.0 if x < -1.0 else x)


def sig(x: float, power: float) -> float:
    """|x|^power · sgn(x): the signed power the terminal laws use."""
    return math.copysign(abs(x) ** power, x) if x != 0.0 else 0.0


def finite_or(value: float, fallback: float) -> float:
    """Keep internal state finite: an overflow leaves the previous value."""
    return value if math.isfinite(value) else fallback
