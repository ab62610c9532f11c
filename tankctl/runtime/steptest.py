"""Open-loop step tests for identification: find a MANUAL output step in a log, or
run one (MANUAL mode, a given output step, every safety check active).

A run goes through the normal runtime and log, so a step run here and a step
made by an operator on the rig are identified by the same code from the log.
"""

from __future__ import annotations

import datetime as dt
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tankctl.core.errors import TankctlError, UsageError
from tankctl.runtime.loop import Command, RunResult

PRE_STEP_S = 5.0
"""The level before the step is the mean over this long (while u holds u0)."""


@dataclass
class OutputStep:
    t_step_s: float
    u0_v: float
    u1_v: float
    t_end_s: float
    """Last sample of the response (the next output change, the end of MANUAL or the run)."""
    y0_v: float
    """Level before the step: mean over up to PRE_STEP_S while u held u0."""
    ended_by: str
    t_s: np.ndarray
    """Samples from the step to t_end_s."""
    level_v: np.ndarray
    u_v: np.ndarray

    @property
    def du_v(self) -> float:
        return self.u1_v - self.u0_v


def find_output_step(samples: dict[str, np.ndarray], at_s: float | None = None) -> OutputStep:
    """The largest change of the output made in MANUAL (or the first at/after ``at_s``)."""
    t, u, mode, level = samples["t_s"], samples["u_v"], samples["mode"], samples["level_v"]
    manual = mode == "MANUAL"
    changed = np.zeros(len(t), dtype=bool)
    changed[1:] = u[1:] != u[:-1]
    candidates = np.flatnonzero(manual & changed)
    if at_s is not None:
        candidates = candidates[t[candidates] >= at_s - 1e-9]
    if not len(candidates):
        where = f" at or after {at_s:g} s" if at_s is not None else ""
        raise TankctlError(f"no output step in MANUAL mode{where} in this log")
    if at_s is not None:
        i = int(candidates[0])
    else:
        i = int(candidates[np.argmax(np.abs(u[candidates] - u[candidates - 1]))])
    j = i + 1
    while j < len(t) and manual[j] and u[j] == u[i]:
        j += 1
    ended_by = (
        "end of the log"
        if j == len(t)
        else (f"mode {mode[j]}" if not manual[j] else "the next output change")
    )
    k = i  # back over the samples that held u0 (the one at the step was read before it)
    while k > 0 and u[k - 1] == u[i - 1] and t[k - 1] >= t[i] - PRE_STEP_S - 1e-9:
        k -= 1
    pre_levels = level[k : i + 1]
    pre_levels = pre_levels[np.isfinite(pre_levels)]
    y0 = float(np.mean(pre_levels)) if pre_levels.size else float(level[i])
    return OutputStep(
        t_step_s=float(t[i]),
        u0_v=float(u[i - 1]),
        u1_v=float(u[i]),
        t_end_s=float(t[j - 1]),
        y0_v=y0,
        ended_by=ended_by,
        t_s=t[i:j],
        level_v=level[i:j],
        u_v=u[i:j],
    )


def output_steps(samples: dict[str, np.ndarray]) -> list[OutputStep]:
    """Every output step made in MANUAL, in order (a staircase's operating points)."""
    t, u, mode = samples["t_s"], samples["u_v"], samples["mode"]
    changed = np.zeros(len(t), dtype=bool)
    changed[1:] = (u[1:] != u[:-1]) & (mode[1:] == "MANUAL") & (mode[:-1] == "MANUAL")
    return [find_output_step(samples, float(t[i])) for i in np.flatnonzero(changed)]


def default_log_path(log_dir: str = "runs") -> Path:
    stamp = dt.datetime.now(dt.UTC).strftime("%Y%m%dT%H%M%SZ")
    return Path(log_dir) / f"{stamp}-step.mcap"


def run_step_test(
    *,
    rig: str | None,
    profile: str | None,
    u0_v: float,
    u1_v: float,
    t_step_s: float,
    duration_s: float,
    log: str | None,
    seed: int | None = None,
) -> tuple[Path, RunResult]:
    """Hold ``u0_v`` in MANUAL, step to ``u1_v`` at ``t_step_s``, log until ``duration_s``.

    Lock-step on the virtual tank, real time on a rig. The safety monitor runs as in
    any run: an HH alarm or a sensor fault trips the pump to 0 V and ends the test."""
    from tankctl.config import SimHardware, load_rig
    from tankctl.runtime.assembly import build_runtime, install_signals, plan_run
    from tankctl.runtime.scripted import ScheduledCommands

    for name, value in (("--u0", u0_v), ("--u1", u1_v), ("--step-at", t_step_s)):
        if not math.isfinite(value):
            raise UsageError(f"{name}: expected a finite number, got {value}")
    if not 0.0 < t_step_s < duration_s:
        raise UsageError(
            f"--step-at {t_step_s:g}: must be inside the run, after its start "
            f"(0 < t < {duration_s:g} s), so the log holds the level before the step"
        )
    rig_name = rig or "sim"
    rig_cfg, _ = load_rig(rig_name)
    out = rig_cfg.output
    for name, value in (("--u0", u0_v), ("--u1", u1_v)):
        if not out.u_min_v <= value <= out.u_max_v:
            raise UsageError(
                f"{name} {value:g}: outside the output limits {out.u_min_v:g}..{out.u_max_v:g} V"
            )
    if u0_v == u1_v:
        raise UsageError("--u0 and --u1 are equal: no step")
    sim = isinstance(rig_cfg.hardware, SimHardware)
    plan = plan_run(
        rig=rig_name,
        profile=profile,
        setpoint_pct=0.0,  # MANUAL throughout: no law drives the pump
        duration_s=duration_s,
        speed="max" if sim else "1",
        log=log or str(default_log_path()),
        seed=seed,
    )
    commands = ScheduledCommands(
        [
            (0.0, Command("manual", u0_v, "identify")),
            (t_step_s, Command("output", u1_v, "identify")),
        ]
    )
    runtime, _ = build_runtime(plan, commands=commands)
    commands.bind(lambda: runtime.t_s)
    restore = install_signals(runtime)
    try:
        result = runtime.run()
    finally:
        restore()
    assert plan.log_path is not None
    return plan.log_path, result
