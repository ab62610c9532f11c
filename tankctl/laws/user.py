"""Control laws from outside the package: ``--controller my_module:MyLaw`` or an
installed ``tankctl.laws`` entry point (docs/laws-custom.md).

A user law is a class following the ``Law`` protocol (``tankctl.laws.base``) built
as ``MyLaw(limits)``; ``reset`` and ``initialize`` are optional, and ``update`` may
return a ``LawOutput`` or just the volts. ``UserLaw`` adapts it to the protocol the
loop runs: the loop then clamps, checks for non-finite output and trips on an
exception exactly as for a built-in law.
"""

from __future__ import annotations

import importlib
import math
import os
import sys
from typing import Any

from tankctl.core.errors import ConfigError
from tankctl.core.names import LAWS
from tankctl.core.units import clamp
from tankctl.laws.base import LawInput, LawOutput, OutputLimits

__all__ = ["ENTRY_POINT_GROUP", "UserLaw", "is_user_law", "load_law_class", "user_law_names"]

ENTRY_POINT_GROUP = "tankctl.laws"


def is_user_law(name: str) -> bool:
    """Not a built-in: a ``module:Class`` name or an entry point's name."""
    return name not in LAWS


def user_law_names() -> list[str]:
    """The laws installed packages offer under the ``tankctl.laws`` entry-point group."""
    from importlib.metadata import entry_points

    return sorted(ep.name for ep in entry_points(group=ENTRY_POINT_GROUP))


def load_law_class(name: str) -> type[Any]:
    """The class ``name`` refers to; one ConfigError line naming what is wrong."""
    if ":" in name:
        module_name, _, attr = name.partition(":")
        if not module_name or not attr:
            raise ConfigError(f"controller {name!r}: expected MODULE:CLASS")
        # `tankctl run` is a console script: its sys.path lacks the working directory
        # that `python -m` would have, where a student's my_law.py sits.
        cwd = os.getcwd()
        if cwd not in sys.path:
            sys.path.insert(0, cwd)
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:
            raise ConfigError(f"controller {name!r}: cannot import {module_name}: {exc}") from None
        except Exception as exc:  # a user module that fails on import: one line, not a trace
            raise ConfigError(
                f"controller {name!r}: importing {module_name} failed: {type(exc).__name__}: {exc}"
            ) from None
        cls: Any = module
        for part in attr.split("."):
            cls = getattr(cls, part, None)
            if cls is None:
                raise ConfigError(f"controller {name!r}: {module_name} has no {attr!r}")
    else:
        from importlib.metadata import entry_points

        found = [ep for ep in entry_points(group=ENTRY_POINT_GROUP) if ep.name == name]
        if not found:
            extra = user_law_names()
            known = ", ".join([*LAWS, *extra])
            raise ConfigError(f"unknown controller {name!r} (choose from {known}, or MODULE:CLASS)")
        try:
            cls = found[0].load()
        except Exception as exc:
            raise ConfigError(
                f"controller {name!r}: loading entry point {found[0].value} failed: "
                f"{type(exc).__name__}: {exc}"
            ) from None
    if not isinstance(cls, type) or not callable(getattr(cls, "update", None)):
        raise ConfigError(f"controller {name!r}: not a class with an update(x) method")
    return cls


class UserLaw:
    """A user's law behind the ``Law`` protocol: the name it was loaded by, the limits,
    and defaults for what the class leaves out."""

    def __init__(self, name: str, cls: type[Any], limits: OutputLimits):
        self.name = name
        self.u_min_v = limits.u_min_v
        self.u_max_v = limits.u_max_v
        try:
            self.inner = cls(limits)
        except Exception as exc:
            raise ConfigError(
                f"controller {name!r}: {cls.__name__}(limits) failed: {type(exc).__name__}: {exc}"
            ) from None

    def update(self, x: LawInput) -> LawOutput:
        out = self.inner.update(x)
        if isinstance(out, tuple):
            u_raw, s = float(out[1]), float(out[2])
        else:
            u_raw, s = float(out), math.nan
        # The clamp is the loop's as for every law; a NaN stays in u_raw, where the loop
        # sees it and trips.
        return LawOutput(clamp(u_raw, self.u_min_v, self.u_max_v), u_raw, s)

    def reset(self) -> None:
        reset = getattr(self.inner, "reset", None)
        if reset is not None:
            reset()

    def initialize(self, u_v: float, x: LawInput) -> None:
        initialize = getattr(self.inner, "initialize", None)
        if initialize is not None:
            initialize(u_v, x)
