"""The staircase step test of ``tankctl identify --run``: open-loop output steps across
the operating range, each held until the level has settled or for a bounded time.

``StaircaseCommands`` is the experiment script: MANUAL at 0 V, then each output level
in turn. A step ends when the level has settled (the means of the two halves of the
last ``window_s`` differ by at most ``band_pct``, after ``min_hold_s``) or after
``max_hold_s``; after the last step the run stops (the stop drives the pump to 0 V).
The test reads the level the loop last measured (``runtime.level_pct``): in lock-step
on the virtual tank the whole test is deterministic.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from tankctl.core.errors import UsageError
from tankctl.runtime.loop import Command, Commands, RunResult
from tankctl.runtime.steptest import default_log_path

DEFAULT_FRACTIONS = (0.4, 0.55, 0.75, 0.9, 0.65)
"""The default output levels as fractions of the output range: four steps up, one down
(on the shipped virtual tanks about 25-60 % level (FOPDT) and 7-71 % (√h, dead zone))."""

LEAD_S = 5.0
"""MANUAL at 0 V this long before the first step (the log holds the level before it)."""


@dataclass(frozen=True)
class Staircase:
    outputs_v: tuple[float, ...]
    min_hold_s: float = 60.0
    max_hold_s: float = 400.0
    window_s: float = 60.0
    band_pct: float = 0.1

    @property
    def max_duration_s(self) -> float:
        return LEAD_S + len(self.outputs_v) * self.max_hold_s + 1.0


def default_outputs(u_min_v: float, u_max_v: float) -> tuple[float, ...]:
    return tuple(round(u_min_v + f * (u_max_v - u_min_v), 3) for f in DEFAULT_FRACTIONS)


def check_staircase(stairs: Staircase, u_min_v: float, u_max_v: float) -> None:
    """One clear line for a staircase the rig cannot run or the fits cannot use."""
    u = stairs.outputs_v
    if len(u) < 2:
        raise UsageError("--levels: give at least two output levels (V)")
    for value in u:
        if not math.isfinite(value) or not u_min_v <= value <= u_max_v:
            raise UsageError(
                f"--levels {value:g}: outside the output limits {u_min_v:g}..{u_max_v:g} V"
            )
    if any(a == b for a, b in zip((0.0, *u), u, strict=False)):
        raise UsageError("--levels: two successive levels are equal (no step)")
    for flag, value in (("--min-hold", stairs.min_hold_s), ("--max-hold", stairs.max_hold_s)):
        if not math.isfinite(value) or value < 10.0:
            raise UsageError(f"{flag}: expected a number of seconds >= 10, got {value:g}")
    if stairs.min_hold_s > stairs.max_hold_s:
        raise UsageError("--min-hold is longer than --max-hold")


class StaircaseCommands(Commands):
    """MANUAL at 0 V, then the staircase's output levels, then stop (module docstring)."""

    def __init__(self, stairs: Staircase):
        super().__init__()
        self.stairs = stairs
        self.now_s: Callable[[], float] = lambda: 0.0
        self.level_pct: Callable[[], float] = lambda: math.nan
        self._next = 0  # index of the next output level
        self._t_step_s = -math.inf
        self._levels: deque[tuple[float, float]] = deque()
        self._started = False
        self._pending_now: list[Command] = []
        self.settled: list[bool] = []
        """Per step: ended because the level settled (False: at max_hold_s)."""

    def bind(self, now_s: Callable[[], float], level_pct: Callable[[], float]) -> None:
        self.now_s, self.level_pct = now_s, level_pct

    def _due(self) -> list[Command]:
        t = self.now_s()
        if not self._started:
            self._started = True
            return [Command("manual", 0.0, "identify")]
        if self._next == 0:
            if t + 1e-9 < LEAD_S:
                return []
            return self._step(t)
        level = self.level_pct()
        if math.isfinite(level):
            self._levels.append((t, level))
        s = self.stairs
        while self._levels and self._levels[0][0] < t - s.window_s:
            self._levels.popleft()
        held = t - self._t_step_s
        if held + 1e-9 >= s.max_hold_s:
            self.settled.append(False)
            return self._step(t)
        if held >= s.min_hold_s and held >= s.window_s and self._flat(t):
            self.settled.append(True)
            return self._step(t)
        return []

    def _flat(self, t: float) -> bool:
        half = t - 0.5 * self.stairs.window_s
        old = [v for ts, v in self._levels if ts < half]
        new = [v for ts, v in self._levels if ts >= half]
        if not old or not new:
            return False
        return abs(sum(new) / len(new) - sum(old) / len(old)) <= self.stairs.band_pct

    def _step(self, t: float) -> list[Command]:
        self._levels.clear()
        self._t_step_s = t
        if self._next >= len(self.stairs.outputs_v):
            self._next += 1
            last = self._next == len(self.stairs.outputs_v) + 1
            return [Command("stop", None, "identify")] if last else []
        u = self.stairs.outputs_v[self._next]
        self._next += 1
        return [Command("output", u, "identify")]

    def empty(self) -> bool:
        if not self._pending_now:  # the loop asks once a cycle; a second ask changes nothing
            self._pending_now = self._due()
        return not self._pending_now and super().empty()

    def drain(self, limit: int | None = None) -> list[Command]:
        due, self._pending_now = self._pending_now, []
        return due + super().drain(None if limit is None else max(0, limit - len(due)))


def run_staircase(
    *,
    rig: str | None,
    profile: str | None,
    stairs: Staircase,
    log: str | None,
    seed: int | None = None,
) -> tuple[Path, RunResult, list[bool]]:
    """Run the staircase (lock-step on the virtual tank, real time on a rig), every
    safety check active; (log path, result, per step whether it settled)."""
    from tankctl.config import SimHardware, load_rig
    from tankctl.runtime.assembly import build_runtime, install_signals, plan_run

    rig_name = rig or "sim"
    rig_cfg, _ = load_rig(rig_name)
    check_staircase(stairs, rig_cfg.output.u_min_v, rig_cfg.output.u_max_v)
    sim = isinstance(rig_cfg.hardware, SimHardware)
    plan = plan_run(
        rig=rig_name,
        profile=profile,
        setpoint_pct=0.0,  # MANUAL throughout: no law drives the pump
        duration_s=stairs.max_duration_s,
        speed="max" if sim else "1",
        log=log or str(default_log_path()),
        seed=seed,
    )
    commands = StaircaseCommands(stairs)
    runtime, _ = build_runtime(plan, commands=commands)
    commands.bind(lambda: runtime.t_s, lambda: runtime.level_pct)
    restore = install_signals(runtime)
    try:
        result = runtime.run()
    finally:
        restore()
    assert plan.log_path is not None
    return plan.log_path, result, commands.settled
