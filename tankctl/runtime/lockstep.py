"""Lock-step runs of the full runtime from Python, without a log file.

The same Runtime, rig, safety checks and laws as ``tankctl run --speed max``;
the samples come back as numpy columns. For studies, tuning and tests.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from tankctl.config import (
    FaultSpec,
    GainSet,
    Plant,
    Profile,
    RigConfig,
    RunConfig,
    heartbeat_period_refusal,
    load_gains,
    load_profile,
    load_rig,
)
from tankctl.core.errors import ConfigError, UsageError
from tankctl.log.read import sample_columns
from tankctl.log.schema import SAMPLE_FIELDS
from tankctl.runtime.assembly import build_runtime
from tankctl.runtime.clock import VirtualClock
from tankctl.runtime.loop import Commands, RunResult, Runtime
from tankctl.runtime.plan import RunPlan, setpoint_schedule


@dataclass
class SimRun:
    samples: dict[str, np.ndarray]
    events: list[dict[str, Any]]
    result: RunResult
    runtime: Runtime


def sim_plan(
    *,
    controller: str = "ntsmc",
    gains: GainSet | str = "tuned-robust",
    rig: RigConfig | str = "sim",
    profile: Profile | str | None = None,
    setpoint_pct: float | None = None,
    duration_s: float | None = None,
    period_s: float = 0.1,
    seed: int | None = None,
    plant: Plant | None = None,
    faults: Sequence[FaultSpec] = (),
    run: RunConfig | None = None,
) -> RunPlan:
    gain_set = load_gains(gains)[0] if isinstance(gains, str) else gains
    rig_cfg = load_rig(rig)[0] if isinstance(rig, str) else rig
    prof = load_profile(profile)[0] if isinstance(profile, str) else profile
    setpoints = setpoint_schedule(setpoint_pct, prof)
    duration = duration_s if duration_s is not None else (prof.duration_s if prof else None)
    if duration is None:
        raise UsageError("a lock-step run needs a duration")
    refusal = heartbeat_period_refusal(rig_cfg.hardware.heartbeat, period_s)
    if refusal is not None:
        raise ConfigError(refusal, file=rig if isinstance(rig, str) else None)
    base = run or RunConfig()
    from tankctl.config import typedload

    run_cfg = typedload.replace(
        base, {"controller": controller, "period_s": period_s, "speed": "max"}, source="simulate"
    )
    if prof is not None:
        run_cfg = prof.setpoint_path(run_cfg)
    return RunPlan(
        run=run_cfg,
        rig=rig_cfg,
        rig_path=None,
        gains=gain_set,
        gains_path=None,
        profile=prof,
        profile_path=None,
        speed=float("inf"),
        setpoints=setpoints,
        duration_s=duration,
        faults=tuple(prof.faults if prof else ()) + tuple(faults),
        plant=plant or (prof.plant if prof else None),
        seed=seed,
        log_path=None,
    )


def simulate(plan: RunPlan, commands: Commands | None = None) -> SimRun:
    """Run a plan lock-step on the virtual clock, in this process, keeping every sample.

    :param plan: a validated run plan (``sim_plan(...)`` or ``plan_run(...)``) on the virtual
        tank; bit-identical results for the same plan and seed.
    :param commands: operator actions to feed the loop (e.g. ``scripted`` ones).
    :returns: the samples as numpy columns by field name, the events and the run result.
    """
    runtime, _ = build_runtime(plan, clock=VirtualClock(), commands=commands)
    runtime.publisher.kept = []
    result = runtime.run()
    kept = runtime.publisher.kept or []
    rows = [dict(zip(SAMPLE_FIELDS, item, strict=True)) for item in kept]
    events = [
        {"t_s": e.t_s, "kind": e.kind, "message": e.message, "details": e.details}
        for e in runtime.publisher.recent_events
    ]
    return SimRun(samples=sample_columns(rows), events=events, result=result, runtime=runtime)
