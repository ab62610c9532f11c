"""The control laws, one file each, and the one place that builds them by name."""

from __future__ import annotations

from tankctl.core.errors import ConfigError
from tankctl.core.names import LAWS
from tankctl.core.units import clamp
from tankctl.laws.base import GainSource, Law, LawInput, LawModel, LawOutput, OutputLimits
from tankctl.laws.ntsmc import Ntsmc, NtsmcGains
from tankctl.laws.pid import Pid, PidGains
from tankctl.laws.smc import Smc, SmcGains
from tankctl.laws.smcr import Smcr, SmcrGains
from tankctl.laws.tsmc import Tsmc, TsmcGains

__all__ = [
    "LAWS",
    "GainSource",
    "Law",
    "LawInput",
    "LawModel",
    "LawOutput",
    "NtsmcGains",
    "OutputLimits",
    "PidGains",
    "SmcGains",
    "SmcrGains",
    "TsmcGains",
    "clamp",
    "make_law",
]

_CLASSES = {"ntsmc": Ntsmc, "tsmc": Tsmc, "smc": Smc, "pid": Pid, "smcr": Smcr}


def make_law(name: str, gains: GainSource, limits: OutputLimits) -> Law:
    """Build a control law by name.

    :param name: one of ``LAWS`` (``ntsmc``, ``tsmc``, ``smc``, ``pid``, ``smcr``).
    :param gains: a gain set (``tankctl.config.GainSet``): the law model and the law's own
        section (``gains.for_law(name)``).
    :param limits: the output clamp (``u_min_v``..``u_max_v``) the law saturates to.
    :returns: a fresh law with zeroed state; call ``update(LawInput)`` once a cycle.
    :raises ConfigError: for an unknown name or a gain set without that law's section.
    """
    if name not in _CLASSES:
        raise ConfigError(f"unknown controller {name!r} (choose from {', '.join(LAWS)})")
    cls = _CLASSES[name]
    law: Law = cls(gains.for_law(name), gains.model, limits)
    return law
