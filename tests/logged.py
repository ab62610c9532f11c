"""Lock-step runs written to an MCAP log, for the analysis tests."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tankctl.runtime.assembly import build_runtime
from tankctl.runtime.clock import VirtualClock
from tankctl.runtime.lockstep import sim_plan
from tankctl.runtime.loop import Command, RunResult
from tankctl.runtime.scripted import ScheduledCommands


def run_logged(
    path: Path, schedule: Sequence[tuple[float, Command]] = (), **plan_args: Any
) -> tuple[Path, RunResult]:
    """``sim_plan(**plan_args)`` run lock-step with operator commands at given times."""
    plan = sim_plan(**plan_args)
    plan.log_path = path
    commands = ScheduledCommands(schedule)
    runtime, _ = build_runtime(plan, clock=VirtualClock(), commands=commands)
    commands.bind(lambda: runtime.t_s)
    return path, runtime.run()
