"""The control laws, one file each, and the one place that builds them by name."""

from __future__ import annotations

from tankctl.config import LAWS, GainSet, OutputLimits
from tankctl.core.errors import ConfigError
from tankctl.laws.base import Law, LawInput, LawOutput, clamp
from tankctl.laws.ntsmc import Ntsmc
from tankctl.laws.pid import Pid
from tankctl.laws.smc import Smc
from tankctl.laws.smcr import Smcr
from tankctl.laws.tsmc import Tsmc

__all__ = ["LAWS", "Law", "LawInput", "LawOutput", "clamp", "make_law"]

_CLASSES = {"ntsmc": Ntsmc, "tsmc": Tsmc, "smc": Smc, "pid": Pid, "smcr": Smcr}


def make_law(name: str, gains: GainSet, limits: OutputLimits) -> Law:
    if name not in _CLASSES:
        raise ConfigError(f"unknown controller {name!r} (choose from {', '.join(LAWS)})")
    cls = _CLASSES[name]
    law: Law = cls(gains.for_law(name), gains.model, limits)
    return law
