"""Faults injected into the virtual tank at given times (docs/safety.md).

From a profile's ``faults``, ``disturbances`` (measurement offsets) and ``loads`` or
``--fault KIND@TIME[:DURATION][=VALUE]``.
A fault without a duration lasts to the end of the run.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from dataclasses import dataclass

from tankctl.config import Disturbance, FaultSpec, LoadStep, typedload
from tankctl.core.errors import ConfigError, UsageError
from tankctl.core.names import FAULT_KINDS, FAULT_VALUES


@dataclass(frozen=True, slots=True)
class _Window:
    kind: str
    start_s: float
    end_s: float
    value: float


class FaultSet:
    """The faults of one run; ``active(kind, t_s)`` gives the value of a live fault or None."""

    def __init__(
        self,
        specs: Iterable[FaultSpec] = (),
        disturbances: Iterable[Disturbance] = (),
        loads: Iterable[LoadStep] = (),
    ):
        windows = [
            _Window(
                s.kind,
                s.t_s,
                math.inf if s.duration_s is None else s.t_s + s.duration_s,
                s.value if s.value is not None else FAULT_VALUES.get(s.kind, (0.0,))[0],
            )
            for s in specs
        ]
        windows += [
            _Window("disturbance", d.t_s, d.t_s + d.duration_s, d.level_pct) for d in disturbances
        ]
        windows += [
            _Window(
                "load", d.t_s, math.inf if d.duration_s is None else d.t_s + d.duration_s, d.u_v
            )
            for d in loads
        ]
        self.windows = tuple(windows)
        self.kinds = frozenset(w.kind for w in windows)

    def __bool__(self) -> bool:
        return bool(self.windows)

    def active(self, kind: str, t_s: float) -> float | None:
        if kind not in self.kinds:
            return None
        total = None
        for w in self.windows:
            if w.kind == kind and w.start_s <= t_s < w.end_s:
                total = w.value if total is None else total + w.value
        return total

    def quiet_until(self, t_s: float) -> float:
        """``t_s`` if a fault is live at ``t_s``; else when the next one starts (inf: never)."""
        next_s = math.inf
        for w in self.windows:
            if w.start_s <= t_s < w.end_s:
                return t_s
            if t_s < w.start_s < next_s:
                next_s = w.start_s
        return next_s


_FAULT_RE = re.compile(r"^(?P<kind>[a-z_]+)@(?P<t>[^:=]+)(?::(?P<d>[^=]+))?(?:=(?P<v>.+))?$")


def parse_fault(text: str) -> FaultSpec:
    """KIND@TIME[:DURATION][=VALUE], times in seconds, e.g. ``open_wire@120:10``."""
    m = _FAULT_RE.match(text.strip())
    if not m:
        raise UsageError(f"--fault {text!r}: expected KIND@TIME[:DURATION][=VALUE]")
    kind = m["kind"]
    if kind not in FAULT_KINDS:
        raise UsageError(
            f"--fault {text!r}: unknown kind {kind!r} (kinds: {', '.join(FAULT_KINDS)})"
        )

    def number(part: str, what: str, positive: bool) -> float:
        try:
            if not part.isascii():
                raise ValueError
            value = float(part)
        except ValueError:
            raise UsageError(f"--fault {text!r}: {what} must be a number, got {part!r}") from None
        if not math.isfinite(value) or value < 0 or (positive and value == 0):
            raise UsageError(f"--fault {text!r}: {what} must be a finite number >= 0")
        return value

    t_s = number(m["t"], "time", False)
    duration = number(m["d"], "duration", True) if m["d"] else None
    value = None
    if m["v"]:
        try:
            if not m["v"].isascii():
                raise ValueError
            value = float(m["v"])
        except ValueError:
            raise UsageError(f"--fault {text!r}: value must be a number") from None
    # Through the loader: the field bounds (times up to MAX_RUN_S) and check() apply.
    data = {"kind": kind, "t_s": t_s, "duration_s": duration, "value": value}
    try:
        return typedload.load(FaultSpec, data)
    except ConfigError as exc:
        raise UsageError(f"--fault {text!r}: {exc}") from None
