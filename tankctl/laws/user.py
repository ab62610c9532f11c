"""Control laws from outside the package: ``--controller my_module:MyLaw`` or an
installed ``tankctl.laws`` entry point (docs/laws-custom.md).

A user law is a class following the ``Law`` protocol (``tankctl.laws.base``) built
as ``MyLaw(limits)``; ``reset`` and ``initialize`` are optional, and ``update`` may
return a ``LawOutput`` or just the volts. ``UserLaw`` adapts it to the protocol the
loop runs: the loop then clamps, checks for non-finite output and trips on an
exception exactly as for a built-in law.

User code that tries to end the process while it is imported or built —
``sys.exit``, ``os._exit``, any ``BaseException`` but Ctrl-C — is one
``ConfigError`` line (exit 2) instead: ``os._exit`` is swapped for a function that
raises for just that long (``_exits_refused``). In ``update`` the loop turns such an
exception into a stop at 0 V, and a non-number output into a trip.
"""

from __future__ import annotations

import importlib
import math
import numbers
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, NoReturn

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
            with _exits_refused():
                module = importlib.import_module(module_name)
        except ImportError as exc:
            raise ConfigError(f"controller {name!r}: cannot import {module_name}: {exc}") from None
        except KeyboardInterrupt:
            raise
        except BaseException as exc:  # fails or exits on import: one line, not a trace
            raise ConfigError(
                f"controller {name!r}: importing {module_name} failed: {_what(exc)}"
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
            with _exits_refused():
                cls = found[0].load()
        except KeyboardInterrupt:
            raise
        except BaseException as exc:
            raise ConfigError(
                f"controller {name!r}: loading entry point {found[0].value} failed: {_what(exc)}"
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
            with _exits_refused():
                self.inner = cls(limits)
        except KeyboardInterrupt:
            raise
        except BaseException as exc:
            raise ConfigError(
                f"controller {name!r}: {cls.__name__}(limits) failed: {_what(exc)}"
            ) from None

    def update(self, x: LawInput) -> LawOutput:
        out = self.inner.update(x)
        # A float (the usual answer) skips the call: the check costs ~30 ns a cycle.
        if type(out) is float:
            u_raw, s = out, math.nan
        elif isinstance(out, tuple):
            u_raw, s = _volts(out[1], self.name), _volts(out[2], self.name)
        else:
            u_raw, s = _volts(out, self.name), math.nan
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


def _volts(value: Any, law: str) -> float:
    """A law's output as a float; a TypeError (the loop trips, 0 V) for anything that is
    not a real number: "4.5", None, True. A float takes the first test (~60 ns); numpy's
    float32 and integers are ``numbers.Real`` (its bool is not)."""
    if type(value) is float:
        return value
    if isinstance(value, bool):
        pass  # a bool is an int, but True is not 1 V
    elif isinstance(value, numbers.Real):
        return float(value)
    raise TypeError(f"{law} returned {value!r} ({type(value).__name__}), not a number")


class _ProcessExitRefused(BaseException):
    def __init__(self, code: object) -> None:
        super().__init__(code)
        self.code = code


def _refuse_exit(code: object = 0) -> NoReturn:
    raise _ProcessExitRefused(code)


@contextmanager
def _exits_refused() -> Iterator[None]:
    """While user code is imported or built (planning, before any rig is opened):
    ``os._exit`` raises instead of ending the process silently. ``sys.exit`` raises
    SystemExit anyway; both become one ConfigError line."""
    real = os._exit
    os._exit = _refuse_exit  # type: ignore[assignment]
    try:
        yield
    finally:
        os._exit = real


def _what(exc: BaseException) -> str:
    """An exception user code raised, in words: exiting is named as such."""
    if isinstance(exc, SystemExit):
        return f"it called sys.exit({exc.code!r}) (a law must not end the process)"
    if isinstance(exc, _ProcessExitRefused):
        return f"it called os._exit({exc.code!r}) (a law must not end the process)"
    return f"{type(exc).__name__}: {exc}"
