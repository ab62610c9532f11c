"""Keys → operator commands: a small state machine with an input line.

Pure: ``KeyHandler.feed(key, current)`` returns the ``Command``s to put into the
runtime's inbox; it never touches the runtime. Keys are names from
``tankctl.console.terminal`` ('up', 'pgdn', 'enter', 'esc', 'backspace') or
single characters.

Step keys (setpoint ±1/±5 %, output ±0.1 V) clamp to the allowed range and say
so; a typed value goes to the runtime as typed, and the runtime refuses it (an
event, shown in the event list) when it is out of range.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from tankctl.runtime.loop import Command

SOURCE = "console"
SETPOINT_STEPS = {"up": 1.0, "+": 1.0, "=": 1.0, "down": -1.0, "-": -1.0}
SETPOINT_BIG_STEPS = {"pgup": 5.0, ">": 5.0, "pgdn": -5.0, "<": -5.0}
OUTPUT_STEPS = {"right": 0.1, "left": -0.1}
PENDING_S = 1.0
"""A step is taken from the value asked for last (not the one shown) for this long:
a held key repeats faster than the loop applies commands."""

LEGEND = (
    ("↑/↓ +/-", "setpoint ±1 %"),
    ("PgUp/PgDn </>", "±5 %"),
    ("s", "type setpoint"),
    ("m", "MANUAL"),
    ("a", "AUTO"),
    ("←/→", "output ±0.1 V"),
    ("o", "type output"),
    ("c", "controller"),
    ("k", "acknowledge"),
    ("d", "details"),
    ("q", "stop"),
)


@dataclass(frozen=True)
class Current:
    """What the handler needs to know about the run, from the latest snapshot."""

    setpoint_pct: float
    manual_u_v: float
    mode: str


@dataclass(frozen=True)
class Limits:
    setpoint_min_pct: float
    setpoint_max_pct: float
    u_min_v: float
    u_max_v: float
    laws: tuple[str, ...]

    @classmethod
    def of(cls, static: Any) -> Limits:
        """A console's ``Static`` (``console.snapshot``): what the keys may ask for."""
        return cls(
            setpoint_min_pct=0.0,
            setpoint_max_pct=static.setpoint_max_pct,
            u_min_v=static.u_min_v,
            u_max_v=static.u_max_v,
            laws=static.laws,
        )


@dataclass
class _Prompt:
    kind: str
    """'setpoint', 'output', 'controller' or 'stop'."""
    text: str = ""


class KeyHandler:
    def __init__(self, limits: Limits, *, now: Callable[[], float] = time.monotonic):
        self.limits = limits
        self.now = now
        self.prompt: _Prompt | None = None
        self.notice = ""
        self.details = False
        """The console shows its details view (loop health, gains): key d."""
        self._sp: tuple[float, float] | None = None  # (value asked for, when)
        self._out: tuple[float, float] | None = None

    # --- what the layout shows ---------------------------------------------------------------

    def prompt_line(self) -> str:
        p = self.prompt
        if p is None:
            return ""
        if p.kind == "stop":
            return "Stop the run? The pump goes to 0 V and the log is finished. [y/N]"
        if p.kind == "controller":
            choices = "  ".join(f"{i} {n}" for i, n in enumerate(self.limits.laws, 1))
            return f"controller ({choices}; Esc cancels) > {p.text}_"
        lo, hi, unit = self._range(p.kind)
        return f"{p.kind} {unit} ({lo:g}..{hi:g}; Enter sets, Esc cancels) > {p.text}_"

    # --- keys ----------------------------------------------------------------------------------

    def feed(self, key: str, cur: Current) -> list[Command]:
        if self.prompt is not None:
            return self._prompt_key(key)
        self.notice = ""
        if key in SETPOINT_STEPS:
            return self._step_setpoint(SETPOINT_STEPS[key], cur)
        if key in SETPOINT_BIG_STEPS:
            return self._step_setpoint(SETPOINT_BIG_STEPS[key], cur)
        if key in OUTPUT_STEPS:
            return self._step_output(OUTPUT_STEPS[key], cur)
        if key == "s":
            self.prompt = _Prompt("setpoint")
        elif key == "o":
            self.prompt = _Prompt("output")
        elif key == "c":
            self.prompt = _Prompt("controller")
        elif key == "q":
            self.prompt = _Prompt("stop")
        elif key == "m":
            self._out = None
            return [Command("manual", None, SOURCE)]
        elif key == "a":
            return [Command("auto", None, SOURCE)]
        elif key == "k":
            return [Command("ack", None, SOURCE)]
        elif key == "d":
            self.details = not self.details  # a view change only: nothing for the runtime
        elif key == "ctrl-z":
            self.notice = "Ctrl-Z is off while the loop runs: stop with q"
        elif key == "ctrl-\\":
            self.notice = "Ctrl-\\ is off while the loop runs: stop with q or Ctrl-C"
        elif key not in ("esc", "enter"):
            self.notice = f"key {key!r} does nothing (see the legend)"
        return []

    def _prompt_key(self, key: str) -> list[Command]:
        p = self.prompt
        assert p is not None
        if p.kind == "stop":
            self.prompt = None
            if key in ("y", "Y"):
                self.notice = "stopping: pump to 0 V, finishing the log"
                return [Command("stop", None, SOURCE)]
            self.notice = "stop cancelled"
            return []
        if key == "esc":
            self.prompt = None
            self.notice = f"{p.kind} entry cancelled"
            return []
        if key == "backspace":
            p.text = p.text[:-1]
            return []
        if key == "enter":
            self.prompt = None
            return self._submit(p)
        if p.kind == "controller" and key.isdigit() and not p.text:
            i = int(key) - 1
            if 0 <= i < len(self.limits.laws):
                self.prompt = None
                return [Command("controller", self.limits.laws[i], SOURCE)]
        if len(key) == 1 and key.isprintable() and len(p.text) < 12:
            p.text += key
        return []

    def _submit(self, p: _Prompt) -> list[Command]:
        text = p.text.strip()
        if not text:
            self.notice = f"{p.kind} entry empty: nothing sent"
            return []
        if p.kind == "controller":
            return [Command("controller", text.lower(), SOURCE)]
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not math.isfinite(value):
            # Still an operator action: the runtime logs the refusal as an event.
            return [Command("invalid", f"{p.kind} {text!r}: not a number", SOURCE)]
        if p.kind == "setpoint":
            self._sp = (value, self.now())
            return [Command("setpoint", value, SOURCE)]
        self._out = (value, self.now())
        return [Command("output", value, SOURCE)]

    def _range(self, kind: str) -> tuple[float, float, str]:
        lim = self.limits
        if kind == "setpoint":
            return lim.setpoint_min_pct, lim.setpoint_max_pct, "%"
        return lim.u_min_v, lim.u_max_v, "V"

    def _base(self, pending: tuple[float, float] | None, shown: float) -> float:
        if pending is not None and self.now() - pending[1] < PENDING_S:
            return pending[0]
        return shown

    def _step_setpoint(self, step: float, cur: Current) -> list[Command]:
        lo, hi = self.limits.setpoint_min_pct, self.limits.setpoint_max_pct
        base = self._base(self._sp, cur.setpoint_pct)
        target = round(min(max(base + step, lo), hi), 6)
        if target == base:
            side = "upper" if step > 0 else "lower"
            self.notice = f"setpoint already at its {side} limit ({target:g} %)"
            return []
        if target != round(base + step, 6):
            self.notice = f"setpoint limited to {target:g} % (allowed {lo:g}..{hi:g} %)"
        self._sp = (target, self.now())
        return [Command("setpoint", target, SOURCE)]

    def _step_output(self, step: float, cur: Current) -> list[Command]:
        if cur.mode != "MANUAL":
            self.notice = "output keys work in MANUAL (press m)"
            return []
        lo, hi = self.limits.u_min_v, self.limits.u_max_v
        base = self._base(self._out, cur.manual_u_v)
        target = round(min(max(base + step, lo), hi), 6)
        if target == base:
            self.notice = f"output already at {target:g} V"
            return []
        self._out = (target, self.now())
        return [Command("output", target, SOURCE)]
