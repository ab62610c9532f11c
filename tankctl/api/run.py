"""``tankctl.run(...)``: one run from Python, planned and executed as ``tankctl run``
plans and executes it (in this process: no supervisor, no console)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from tankctl.api.result import Run, read_run
from tankctl.config import FaultSpec
from tankctl.runtime.assembly import build_runtime, install_signals
from tankctl.runtime.plan import plan_run

__all__ = ["run"]


def run(
    *,
    controller: str | None = None,
    setpoint_pct: float | None = None,
    rig: str | None = None,
    gains: str | None = None,
    profile: str | None = None,
    duration_s: float | None = None,
    period_s: float | None = None,
    speed: str | float | None = None,
    log: str | Path | None = None,
    log_dir: str | Path | None = None,
    seed: int | None = None,
    faults: Sequence[FaultSpec | str] = (),
    config: str | None = None,
    predictor: str | None = None,
) -> Run:
    """Run the loop and return the run read back from its log. Arguments are the
    ``tankctl run`` flags (None: the run config's default). ``speed`` "max" is
    lock-step (sim only), 1 real time, N N× real time. Bad input raises a
    ``tankctl.core.errors.TankctlError`` before the rig is opened; the pump ends at 0 V
    on every way out, Ctrl-C included."""
    from tankctl.hal.sim.faults import parse_fault

    plan = plan_run(
        config=config,
        controller=controller,
        setpoint_pct=setpoint_pct,
        rig=rig,
        gains=gains,
        profile=profile,
        duration_s=duration_s,
        period_s=period_s,
        speed=None if speed is None else str(speed),
        log=None if log is None else str(log),
        log_dir=None if log_dir is None else str(log_dir),
        seed=seed,
        faults=[parse_fault(f) if isinstance(f, str) else f for f in faults],
        predictor=predictor,
    )
    runtime, _ = build_runtime(plan)
    restore = install_signals(runtime)  # Ctrl-C stops the loop (0 V, log finished)
    try:
        result = runtime.run()
    finally:
        restore()
    assert plan.log_path is not None
    out = read_run(plan.log_path)
    out.exit_code, out.reason = result.exit_code, result.reason
    return out
