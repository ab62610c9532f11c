"""The gain set (``config/gains/NAME.yaml``): the law model and each law's parameters.

Each law's gains dataclass lives beside its equations in ``tankctl/laws/``."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from tankctl.core.bounds import DEAD, GAIN, NONNEGATIVE, TAU
from tankctl.core.errors import ConfigError
from tankctl.laws import LawModel, NtsmcGains, PidGains, SmcGains, SmcrGains, TsmcGains

__all__ = ["GainSet", "PredictorModel"]


@dataclass(frozen=True)
class PredictorModel:
    """The FOPDT model a Smith predictor runs: gain·e^(−dead_time·s)/(tau·s + 1)."""

    gain: float = field(default=0.64, metadata=GAIN)
    tau_s: float = field(default=35.0, metadata=TAU)
    dead_time_s: float = field(default=4.0, metadata=DEAD)


@dataclass(frozen=True)
class GainSet:
    name: str = ""
    description: str = ""
    provenance: dict[str, Any] = field(default_factory=dict)
    model: LawModel = field(default_factory=LawModel)
    derivative_tau_s: float = field(default=1.0, metadata=NONNEGATIVE)
    ntsmc: NtsmcGains | None = None
    tsmc: TsmcGains | None = None
    smc: SmcGains | None = None
    pid: PidGains | None = None
    smcr: SmcrGains | None = None

    def derivative_tau_for(self, law: str) -> float:
        """The derivative filter τ the law runs with: its own, else the gain set's."""
        own = getattr(getattr(self, law, None), "derivative_tau_s", None)
        return self.derivative_tau_s if own is None else float(own)

    def setpoint_tau_for(self, law: str) -> float:
        """The law's own setpoint filter τ from this gain set (0: none)."""
        return float(getattr(getattr(self, law, None), "setpoint_tau_s", 0.0) or 0.0)

    def for_law(self, law: str) -> Any:
        gains = getattr(self, law, None)
        if gains is None:
            raise ConfigError(f"gain set {self.name!r} has no {law!r} section", key=law)
        return gains
