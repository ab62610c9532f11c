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
    """Build a control law by name: the one place every law is built.

    :param name: one of ``LAWS`` (``ntsmc``, ``tsmc``, ``smc``, ``pid``, ``smcr``), or a
        user's law: ``MODULE:CLASS`` or a ``tankctl.laws`` entry point (tankctl.laws.user).
    :param gains: a gain set (``tankctl.config.GainSet``): the law model and the law's own
        section (``gains.for_law(name)``); a user's law takes its parameters itself.
    :param limits: the output clamp (``u_min_v``..``u_max_v``) the law saturates to.
    :returns: a fresh law with zeroed state; call ``update(LawInput)`` once a cycle.
    :raises ConfigError: for an unknown name, a user law that cannot be loaded, or a gain
        set without that law's section.
    """
    if name not in _CLASSES:
        if not name:
            raise ConfigError(f"unknown controller {name!r} (choose from {', '.join(LAWS)})")
        from tankctl.laws.user import UserLaw, load_law_class

        return UserLaw(name, load_law_class(name), limits)
    if name == "ntsmc":  # its reference model filters y_ref as the runtime filters θ
        return Ntsmc(
            gains.for_law(name),
            gains.model,
            limits,
            derivative_tau_s=gains.derivative_tau_for(name),
        )
    cls = _CLASSES[name]
    law: Law = cls(gains.for_law(name), gains.model, limits)
    return law
