"""tankctl: real-time control runtime for the level-tank rig.

The Python API (docs/api.md)::

    import tankctl
    result = tankctl.run(controller="ntsmc", setpoint_pct=40, rig="sim", speed="max",
                         duration_s=600)
    with tankctl.open_rig("sim", speed="max") as rig:
        for t in rig.clock(60):
            rig.set_output_v(3.3)

Names load on first use (module ``__getattr__``): ``import tankctl`` and
``tankctl --help`` stay fast.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

from tankctl.core.provenance import __version__

if TYPE_CHECKING:
    from tankctl.api import (
        Follow,
        LivePlot,
        LogBatch,
        RigSession,
        Run,
        export_run,
        follow,
        live_plot,
        open_rig,
        read_run,
        run,
    )
    from tankctl.laws.base import Law, LawInput, LawModel, LawOutput, OutputLimits

__all__ = [
    "Follow",
    "Law",
    "LawInput",
    "LawModel",
    "LawOutput",
    "LivePlot",
    "LogBatch",
    "OutputLimits",
    "RigSession",
    "Run",
    "__version__",
    "export_run",
    "follow",
    "live_plot",
    "open_rig",
    "read_run",
    "run",
]

_LAZY = {
    "Follow": "tankctl.api",
    "LivePlot": "tankctl.api",
    "LogBatch": "tankctl.api",
    "follow": "tankctl.api",
    "live_plot": "tankctl.api",
    "RigSession": "tankctl.api",
    "Run": "tankctl.api",
    "export_run": "tankctl.api",
    "open_rig": "tankctl.api",
    "read_run": "tankctl.api",
    "run": "tankctl.api",
    "Law": "tankctl.laws.base",
    "LawInput": "tankctl.laws.base",
    "LawModel": "tankctl.laws.base",
    "LawOutput": "tankctl.laws.base",
    "OutputLimits": "tankctl.laws.base",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'tankctl' has no attribute {name!r}")
    value = getattr(import_module(module), name)
    globals()[name] = value  # once: later lookups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
