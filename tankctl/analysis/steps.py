"""All the metrics of one run: which setpoint steps and disturbances it had, the
window each is judged on, and the chattering window.

A step's window runs from the step to the next step or disturbance (or the end
of the run); a disturbance's from its start to the next step or disturbance.
The chattering window is the last ``steady_window_s`` of the first step's window
(for the paper protocol: 500–600 s, the steady state at 40 %).
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from tankctl.analysis.metrics import (
    HOLD_S,
    SETTLING_BAND,
    Chattering,
    DisturbanceMetrics,
    ErrorIndices,
    LoopTiming,
    StepMetrics,
    chattering,
    disturbance_metrics,
    error_indices,
    loop_timing,
    step_metrics,
)
from tankctl.core.units import SPAN_V

if TYPE_CHECKING:
    from tankctl.log.read import RunData


@dataclass(frozen=True)
class Options:
    band_frac: float = SETTLING_BAND
    hold_s: float = HOLD_S
    smooth_s: float = 1.0
    """Centred moving average of the level for the step and disturbance metrics (0: raw)."""
    steady_window_s: float = 100.0
    """Chattering amplitude: the last this-many seconds of the first step's window; also the
    window before a disturbance its ``before_pct`` is taken on."""
    min_step_pct: float = 0.5
    """Setpoint changes smaller than this (from the level at the step) are not steps."""

    def describe(self) -> str:
        smooth = f"level smoothed over {self.smooth_s:g} s" if self.smooth_s > 0 else "raw level"
        return (
            f"rise 10→90 % of the step; settling into ±{self.band_frac * 100:g} % of the step "
            f"size, held ≥ {self.hold_s:g} s; {smooth} for step metrics"
        )


@dataclass(frozen=True)
class RunInfo:
    label: str = ""
    controller: str = ""
    gains: str = ""
    plant: str = ""
    profile: str = ""
    backend: str = ""
    period_s: float = math.nan


@dataclass(frozen=True)
class RunMetrics:
    info: RunInfo
    options: Options
    steps: tuple[StepMetrics, ...]
    disturbances: tuple[DisturbanceMetrics, ...]
    errors: ErrorIndices
    """Against the operator's target (the setpoint schedule and commands): the headline."""
    chattering: Chattering
    timing: LoopTiming
    notes: tuple[str, ...] = field(default=())
    path_errors: ErrorIndices | None = None
    """Against the setpoint path the law sees (after a setpoint ramp or filter); the same
    as ``errors`` for plain steps."""

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def step(self, n: int) -> StepMetrics | None:
        return self.steps[n] if n < len(self.steps) else None

    def disturbance(self, n: int) -> DisturbanceMetrics | None:
        return self.disturbances[n] if n < len(self.disturbances) else None


def steps_from_events(events: Sequence[dict[str, Any]]) -> list[tuple[float, float]]:
    """(t_s, target %) of every setpoint the runtime applied, repeats dropped."""
    out: list[tuple[float, float]] = []
    for ev in events:
        if ev.get("kind") != "setpoint":
            continue
        new = (ev.get("details") or {}).get("new")
        if isinstance(new, int | float) and (not out or out[-1][1] != new):
            out.append((float(ev["t_s"]), float(new)))
    return out


def steps_from_column(t: np.ndarray, setpoint_pct: np.ndarray) -> list[tuple[float, float]]:
    """Fallback without events: every change of the logged setpoint (steps, not ramps)."""
    if not len(t):
        return []
    change = np.flatnonzero(np.diff(setpoint_pct) != 0.0) + 1
    return [(float(t[0]), float(setpoint_pct[0]))] + [
        (float(t[i]), float(setpoint_pct[i])) for i in change
    ]


def disturbances_from_config(config: dict[str, Any] | None) -> list[tuple[float, float]]:
    """(t_s, duration_s) of the disturbances a sim run had (profile and --fault): the
    measurement offsets (``disturbances``) and the pump-side loads."""
    if not config:
        return []
    found: list[tuple[float, float]] = []
    profile = config.get("profile") or {}
    for d in profile.get("disturbances") or ():
        found.append((float(d["t_s"]), float(d.get("duration_s") or 0.0)))
    for d in profile.get("loads") or ():
        found.append((float(d["t_s"]), float(d.get("duration_s") or math.inf)))
    for f in (config.get("effective") or {}).get("faults") or ():
        if f.get("kind") in ("disturbance", "load"):
            found.append((float(f["t_s"]), float(f.get("duration_s") or math.inf)))
    return sorted(set(found))


def target_pct(
    t: np.ndarray, path_pct: np.ndarray, steps: Sequence[tuple[float, float]]
) -> np.ndarray:
    """The operator's target per sample: the last setpoint applied at or before it (the
    logged ``setpoint_pct`` is the ramp/filter path the law sees; before the first
    setpoint, the path)."""
    out = np.asarray(path_pct, dtype=float).copy()
    t = np.asarray(t, dtype=float)
    for t_step, pct in sorted(steps):
        out[t >= t_step - 1e-9] = pct
    return out


def limits_from_config(config: dict[str, Any] | None) -> tuple[float, float]:
    out = ((config or {}).get("rig") or {}).get("output") or {}
    return float(out.get("u_min_v", 0.0)), float(out.get("u_max_v", 5.0))


def analyze(
    samples: dict[str, np.ndarray],
    *,
    steps: Sequence[tuple[float, float]],
    disturbances: Sequence[tuple[float, float]] = (),
    limits: tuple[float, float] = (0.0, 5.0),
    options: Options | None = None,
    info: RunInfo | None = None,
    dropped: int | None = None,
    misses: int | None = None,
    lost: int | None = None,
) -> RunMetrics:
    """``misses``, ``dropped``, ``lost``: the three counts a log keeps apart (its overrun
    events, its stats, a dead writer's fault event); None: not known."""
    opts = options or Options()
    t = samples["t_s"]
    if len(t) < 2:
        raise ValueError("the run has fewer than two samples")
    level = samples["level_pct"]
    e_v = samples["e_v"]
    notes: list[str] = []
    status = samples.get("status")
    if status is not None:
        # A reading the safety checks rejected (NE43, NaN) is not the level: left out.
        bad = status != "OK"
        if bad.any():
            level = np.where(bad, np.nan, level)
            e_v = np.where(bad, np.nan, e_v)
            notes.append(
                f"{int(bad.sum())} sample(s) with a sensor fault left out of the step "
                "metrics and error indices"
            )
    # e against the target: the logged e_v is r − θ on the path, so shift it by the
    # target − path difference (NaN where e_v is: the same samples left out).
    path_pct = samples["setpoint_pct"]
    e_target_v = e_v + (target_pct(t, path_pct, steps) - path_pct) * (SPAN_V / 100.0)
    period = float(np.median(np.diff(t)))
    t_after = float(t[-1]) + period
    events = sorted(
        [(ts, "step") for ts, _ in steps] + [(ts, "disturbance") for ts, _ in disturbances]
    )

    def window_end(start_s: float) -> float:
        later = [ts for ts, _ in events if ts > start_s + 1e-9]
        return min(later) if later else t_after

    def window_start(end_s: float) -> float:
        earlier = [ts for ts, _ in events if ts < end_s - 1e-9]
        return max([end_s - opts.steady_window_s, *earlier[-1:]])

    step_results: list[StepMetrics] = []
    for t_step, target in steps:
        if t_step > t[-1]:
            continue
        try:
            m = step_metrics(
                t,
                level,
                t_step_s=t_step,
                target_pct=target,
                end_s=window_end(t_step),
                band_frac=opts.band_frac,
                hold_s=opts.hold_s,
                smooth_s=opts.smooth_s,
            )
        except ValueError as exc:
            notes.append(str(exc))
            continue
        if abs(m.size_pct) < opts.min_step_pct:
            notes.append(f"setpoint {target:g} % at {t_step:g} s: change too small to be a step")
            continue
        step_results.append(m)

    dist_results = [
        disturbance_metrics(
            t,
            level,
            samples["setpoint_pct"],
            t_start_s=ts,
            duration_s=d,
            end_s=window_end(ts),
            before_from_s=window_start(ts),
            smooth_s=opts.smooth_s,
        )
        for ts, d in disturbances
        if ts <= t[-1]
    ]

    first_end = window_end(step_results[0].t_step_s) if step_results else t_after
    first_start = step_results[0].t_step_s if step_results else float(t[0])
    chat_window = (max(first_start, first_end - opts.steady_window_s), first_end)
    return RunMetrics(
        info=info or RunInfo(period_s=period),
        options=opts,
        steps=tuple(step_results),
        disturbances=tuple(dist_results),
        errors=error_indices(t, e_target_v),
        chattering=chattering(
            t, samples["u_v"], window_s=chat_window, u_min_v=limits[0], u_max_v=limits[1]
        ),
        timing=loop_timing(
            samples["k"],
            samples["lateness_us"],
            samples["cycle_us"],
            samples["law_us"],
            dropped=dropped,
            misses=misses,
            lost=lost,
        ),
        notes=tuple(notes),
        path_errors=error_indices(t, e_v),
    )


def plant_name(config: dict[str, Any] | None) -> str:
    """A short name of the sim plant from the resolved config ('' for hardware)."""
    if not config:
        return ""
    plant = (config.get("effective") or {}).get("plant")
    if plant is None:
        hw = (config.get("rig") or {}).get("hardware") or {}
        plant = hw.get("plant")
    if not isinstance(plant, dict):
        return ""
    model = plant.get("model", "")
    if model == "fopdt":
        return f"{plant['gain']:g}·e^-{plant['dead_time_s']:g}s/({plant['tau_s']:g}s+1)"
    return str(model)


def info_of(data: RunData) -> RunInfo:
    run = data.run
    backend = run.get("backend", "")
    return RunInfo(
        label=data.path.stem,
        controller=run.get("controller", ""),
        gains=run.get("gains", ""),
        plant=plant_name(data.config) if backend == "sim" else backend,
        profile=run.get("profile", ""),
        backend=backend,
        period_s=data.period_s,
    )


def analyze_run(
    data: RunData,
    options: Options | None = None,
    *,
    disturbances: Sequence[tuple[float, float]] | None = None,
) -> RunMetrics:
    """Metrics of a logged run: steps from the setpoint events (or the setpoint column),
    disturbances from the resolved config unless given."""
    s = data.samples
    steps = steps_from_events(data.events) or steps_from_column(s["t_s"], s["setpoint_pct"])
    dist = disturbances_from_config(data.config) if disturbances is None else list(disturbances)
    dropped = data.stats[-1].get("dropped") if data.stats else None
    misses, lost = loss_counts(data.events)
    metrics = analyze(
        s,
        steps=steps,
        disturbances=dist,
        limits=limits_from_config(data.config),
        options=options,
        info=info_of(data),
        dropped=int(dropped) if isinstance(dropped, int) else None,
        misses=misses,
        lost=lost,
    )
    if not data.complete:
        notes = (*metrics.notes, "log was not finished (killed writer): read chunk by chunk")
        metrics = dataclasses.replace(metrics, notes=notes)
    return metrics


def to_json(metrics: Sequence[RunMetrics], *, single: bool = True) -> str:
    """JSON of the metrics: one object for one run (unless ``single`` is False), else a list."""

    def clean(x: Any) -> Any:
        if isinstance(x, float) and not math.isfinite(x):
            return None
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, list | tuple):
            return [clean(v) for v in x]
        return x

    docs = [clean(m.to_dict()) for m in metrics]
    return json.dumps(docs[0] if single and len(docs) == 1 else docs, indent=2)


def loss_counts(events: Sequence[dict[str, Any]]) -> tuple[int, int | None]:
    """(deadlines the loop missed, samples lost with a dead log writer) from a log's
    events: the overrun events' ``missed`` and the fault events' ``lost`` (None: no
    writer died). Gaps in k are not used: a dropped or lost sample leaves one too."""
    misses = 0
    lost: int | None = None
    for ev in events:
        details = ev.get("details") or {}
        if not isinstance(details, dict):
            continue
        value = details.get("missed") if ev.get("kind") == "overrun" else details.get("lost")
        if isinstance(value, int) and not isinstance(value, bool) and value >= 0:
            if ev.get("kind") == "overrun":
                misses += value
            elif ev.get("kind") == "fault":
                lost = (lost or 0) + value
    return misses, lost
