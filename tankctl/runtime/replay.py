"""Replay a logged run open-loop through the control code as it is now.

The recorded readings go through the same ``SafetyMonitor`` (which decides
whether the law is fed), the same ``Controller`` (derivative filter, setpoint
path, bumpless switching) and the same law, cycle by cycle, in the order the
runtime uses:

    setpoint events of the cycle → law switch → MANUAL → AUTO (bumpless) →
    safety check → filter and setpoint path → law (AUTO only)

dt comes from the gaps in the cycle index k, the last applied output from the
log. The replayed u (before and after the clamp) and s are compared with the
recorded ones on every cycle the law ran. A sim log replays exactly (floats are
logged with full precision); a hardware log replays to the same precision if
it was produced by this code with these gains.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from tankctl.config import (
    LAWS,
    Alarms,
    GainSet,
    OutputLimits,
    RigConfig,
    RunConfig,
    Validation,
    typedload,
)
from tankctl.core.errors import ConfigError, TankctlError, UsageError
from tankctl.core.units import pct_to_v
from tankctl.hal import Reading, Status
from tankctl.log.read import RunData
from tankctl.runtime.controller import Controller
from tankctl.runtime.safety import SafetyMonitor, Verdict


@dataclass(frozen=True)
class Difference:
    max_abs: float
    rms: float
    t_max_s: float | None
    """When the largest difference occurred."""


@dataclass
class ReplayResult:
    controller: str
    """The law replayed ('recorded' laws follow the log's switches)."""
    gains: str
    compared: int
    """Cycles on which the law ran in the log and in the replay."""
    cycles: int
    u_v: Difference
    u_unclamped_v: Difference
    s: Difference
    replayed: dict[str, np.ndarray]
    """u_v, u_unclamped_v, s of the replay (NaN where the law did not run)."""
    notes: list[str]

    def to_dict(self) -> dict[str, Any]:
        return {
            "controller": self.controller,
            "gains": self.gains,
            "compared": self.compared,
            "cycles": self.cycles,
            "u_v": self.u_v.__dict__,
            "u_unclamped_v": self.u_unclamped_v.__dict__,
            "s": self.s.__dict__,
            "notes": self.notes,
        }


def _strip_file(section: Any) -> dict[str, Any]:
    return {k: v for k, v in (section or {}).items() if k != "file"}


def logged_config(data: RunData) -> tuple[GainSet, RigConfig, RunConfig]:
    """The gain set, the rig's safety parts and the run config recorded in the log."""
    cfg = data.config
    if not cfg:
        raise TankctlError(f"{data.path}: the log has no resolved config attachment")
    src = f"{data.path} (config.yaml)"
    gains = typedload.load(GainSet, _strip_file(cfg.get("gains")), file=src, prefix="gains")
    rig_doc = cfg.get("rig") or {}
    # Only what the controller and the safety checks use: a rig file's hardware section
    # may name a backend this installation does not have.
    rig = RigConfig(
        name=str(rig_doc.get("name", "")),
        output=typedload.load(OutputLimits, rig_doc.get("output"), file=src, prefix="rig.output"),
        alarms=typedload.load(Alarms, rig_doc.get("alarms"), file=src, prefix="rig.alarms"),
        validation=typedload.load(
            Validation, rig_doc.get("validation"), file=src, prefix="rig.validation"
        ),
    )
    run = typedload.load(RunConfig, cfg.get("run"), file=src, prefix="run")
    return gains, rig, run


def _difference(t: np.ndarray, a: np.ndarray, b: np.ndarray, mask: np.ndarray) -> Difference:
    both = mask & np.isfinite(a) & np.isfinite(b)
    # Non-finite on one side only is a difference that counts as infinite.
    lone = mask & (np.isfinite(a) != np.isfinite(b))
    if lone.any():
        i = int(np.flatnonzero(lone)[0])
        return Difference(math.inf, math.inf, float(t[i]))
    if not both.any():
        return Difference(0.0, 0.0, None)
    d = np.abs(a[both] - b[both])
    i = int(np.argmax(d))
    return Difference(float(d[i]), float(np.sqrt(np.mean(d * d))), float(t[both][i]))


def replay(
    data: RunData, *, controller: str | None = None, gains: GainSet | None = None
) -> ReplayResult:
    """Feed the log's measurements through the controller; ``controller`` None follows
    the law the log recorded on each cycle (including switches)."""
    logged_gains, rig, run = logged_config(data)
    gain_set = gains or logged_gains
    s = data.samples
    n = len(s["t_s"])
    if n == 0:
        raise TankctlError(f"{data.path}: the log has no samples")
    if controller is not None and controller not in LAWS and ":" not in controller:
        from tankctl.laws.user import user_law_names

        if controller not in user_law_names():
            raise TankctlError(
                f"unknown controller {controller!r} (choose from {', '.join(LAWS)}, "
                "or MODULE:CLASS)"
            )
    t, k, mode, law_col = s["t_s"], s["k"], s["mode"], s["controller"]
    period_s = run.period_s
    first_law = controller or str(law_col[0])
    try:
        if first_law in LAWS:
            gain_set.for_law(first_law)
        else:
            from tankctl.laws.user import load_law_class

            load_law_class(first_law)  # a user law: importable here too
    except ConfigError as exc:
        raise UsageError(exc.detail) from None
    ctl = Controller(
        gain_set,
        rig.output,
        first_law,
        setpoint_tau_s=run.setpoint_filter_tau_s,
        setpoint_ramp_v_per_s=pct_to_v(run.setpoint_ramp_pct_per_s),
    )
    safety = SafetyMonitor(rig)
    setpoints = sorted(
        (float(ev["t_s"]), float(ev["details"]["new"]))
        for ev in data.events
        if ev.get("kind") == "setpoint"
        and isinstance((ev.get("details") or {}).get("new"), int | float)
    )
    notes: list[str] = []
    if setpoints:
        ctl.path.set_target(pct_to_v(setpoints[0][1]))
    else:
        ctl.path.set_target(pct_to_v(float(s["setpoint_pct"][0])))
        notes.append("no setpoint events in the log: the logged setpoint column is the target")
    out_u = np.full(n, np.nan)
    out_raw = np.full(n, np.nan)
    out_s = np.full(n, np.nan)
    ran = np.zeros(n, dtype=bool)
    next_sp = 0
    statuses = {st.name: st for st in Status}
    u_applied = 0.0  # what the pump holds before the first cycle (opened at 0 V)
    for i in range(n):
        t_i = float(t[i])
        dt_s = (int(k[i]) - int(k[i - 1])) * period_s if i else period_s
        while next_sp < len(setpoints) and setpoints[next_sp][0] <= t_i + 1e-9:
            ctl.path.set_target(pct_to_v(setpoints[next_sp][1]))
            next_sp += 1
        if controller is None and i and law_col[i] != law_col[i - 1]:
            try:
                ctl.switch(str(law_col[i]))
            except ConfigError as exc:
                raise UsageError(
                    f"the log switches to {law_col[i]} at {t_i:g} s: {exc.detail}"
                ) from None
        if i and mode[i] == "AUTO" and mode[i - 1] == "MANUAL":
            ctl.request_bumpless()
        reading = Reading(
            float(s["ai_raw_v"][i]), float(s["level_v"][i]), statuses[str(s["status"][i])]
        )
        verdict, _ = safety.check(reading, t_i)
        safety.events.clear()
        x = None
        if verdict in (Verdict.OK, Verdict.TRIP) and math.isfinite(reading.level_v):
            x = ctl.inputs(reading.level_v, dt_s)
        if mode[i] == "AUTO" and x is not None:
            out = ctl.update(x, u_applied)
            out_u[i], out_raw[i], out_s[i] = out.u_v, out.u_raw_v, out.s
            ran[i] = True
        u_applied = float(s["u_v"][i])
    recorded_ran = np.isfinite(s["u_unclamped_v"])
    if controller is not None and controller != str(law_col[0]):
        notes.append(f"replayed {controller} over a log recorded with {law_col[0]}")
    mismatch = int(np.sum(ran != recorded_ran))
    if mismatch:
        notes.append(f"{mismatch} cycle(s) where only one of log and replay ran the law")
    both = ran & recorded_ran
    return ReplayResult(
        controller=controller or "recorded",
        gains=gain_set.name,
        compared=int(both.sum()),
        cycles=n,
        u_v=_difference(t, out_u, s["u_v"], both),
        u_unclamped_v=_difference(t, out_raw, s["u_unclamped_v"], both),
        s=_difference(t, out_s, s["s"], both),
        replayed={"u_v": out_u, "u_unclamped_v": out_raw, "s": out_s},
        notes=notes,
    )
