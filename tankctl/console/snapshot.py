"""What the console shows, copied from the runtime in one go off the loop thread.

``take`` reads plain attributes the loop replaces (never mutates): the newest
sample tuple, the latest stats, the mode, the setpoint. The layout renders only
from a ``Snapshot``, so a test can render fixed data and the renderer can never
reach into the loop's state.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from tankctl.console.trend import TrendBuffer
from tankctl.core.names import LAWS
from tankctl.laws.base import NO_TERMS, TERM_FIELDS
from tankctl.log.schema import SAMPLE_INDEX, Event, Stats

if TYPE_CHECKING:
    from tankctl.config import GainSet
    from tankctl.runtime.loop import Runtime

_I = SAMPLE_INDEX
_T, _SP, _LEVEL, _U, _U_RAW, _S, _E, _STATUS = (
    _I["t_s"],
    _I["setpoint_pct"],
    _I["level_pct"],
    _I["u_v"],
    _I["u_unclamped_v"],
    _I["s"],
    _I["e_v"],
    _I["status"],
)
_TERMS = tuple(_I[name] for name in TERM_FIELDS)
EVENTS_SHOWN = 30


@dataclass(frozen=True)
class Static:
    """What does not change during a run."""

    backend: str
    """'sim' or 'daqmx'."""
    description: str
    """The rig's banner, e.g. 'SIMULATED TANK (fopdt)' or 'HARDWARE Dev1 (PCI-6024E)'."""
    gains_name: str
    log_path: str
    period_s: float
    speed: float
    setpoint_max_pct: float
    """The H alarm: setpoints above it are refused."""
    u_min_v: float
    u_max_v: float
    laws: tuple[str, ...]
    """Laws the gain set has parameters for (the ones a switch can go to)."""
    notes: tuple[str, ...] = ()
    """Extra lines for the loop-health panel, e.g. where Foxglove can connect."""
    alarm_levels: tuple[tuple[str, float], ...] = ()
    """(name, level %) of the level alarms, drawn as lines on the level trend."""


@dataclass(frozen=True)
class Snapshot:
    static: Static
    t_s: float
    started: bool
    """A first sample exists (before it, the rig is being opened)."""
    mode: str
    controller: str
    gains: dict[str, Any]
    setpoint_pct: float
    """The operator's target (the law may see a ramped/filtered path: ``path_pct``)."""
    path_pct: float
    level_pct: float
    u_v: float
    u_unclamped_v: float
    e_v: float
    s: float
    status: str
    manual_u_v: float
    alarms: tuple[str, ...]
    events: tuple[Event, ...]
    """Newest first."""
    stats: Stats | None
    misses: int
    dropped: int
    log_bytes: int
    trend: TrendBuffer
    prompt: str = ""
    """The input line being typed, e.g. 'setpoint % > 45_'."""
    notice: str = ""
    render_ms: float = math.nan
    """What the previous frame cost the render thread, ms."""
    keys: bool = True
    """Keys are read (False when stdin is not a terminal)."""
    details: bool = False
    """The details view (key d): loop health and the law's gains in full."""
    heartbeat_relay: str = "off"
    """The heartbeat watchdog relay: off, held, toggling or dropped (``hal.relay``)."""
    terms: tuple[float, ...] = NO_TERMS
    """The law's terms of the newest sample (``LawTerms`` order; NaN: none)."""
    alarm_history: tuple[tuple[str, bool], ...] = ()
    """(alarm, active) of the latest alarm event of each alarm in the recent events (the
    200 the publisher keeps, more than the events shown): cleared ones stay listed."""

    @property
    def clamped(self) -> bool:
        """The law asked for more than the output can give."""
        raw = self.u_unclamped_v
        return math.isfinite(raw) and abs(raw - self.u_v) > 1e-9

    def with_view(self, **changes: Any) -> Snapshot:
        return dataclasses.replace(self, **changes)


def _f(x: Any) -> float:
    return float(x) if isinstance(x, int | float) else math.nan


def static_from(
    runtime: Runtime, gains_name: str, log_path: str, speed: float, notes: tuple[str, ...] = ()
) -> Static:
    st = runtime.status()
    laws = tuple(n for n in LAWS if getattr(st.gains, n, None))
    return Static(
        backend=st.backend,
        description=st.description,
        gains_name=gains_name,
        log_path=log_path,
        period_s=st.period_s,
        speed=speed,
        setpoint_max_pct=st.setpoint_max_pct,
        u_min_v=st.u_min_v,
        u_max_v=st.u_max_v,
        laws=laws,
        notes=notes,
        alarm_levels=tuple(
            (name, float(getattr(runtime.safety.alarms_cfg, f"{name.lower()}_pct")))
            for name in ("HH", "H", "L", "LL")
        ),
    )


def gains_of(gains: GainSet, law: str) -> dict[str, Any]:
    if law not in LAWS:
        return {}  # a user's law (MODULE:CLASS) carries its parameters itself
    params = gains.for_law(law)
    if dataclasses.is_dataclass(params) and not isinstance(params, type):
        return dataclasses.asdict(params)
    return {}


def take(runtime: Runtime, static: Static, trend: TrendBuffer) -> Snapshot:
    """Copy what is shown. Runs on the render thread; reads, never writes, the runtime."""
    st = runtime.status()
    pub = runtime.publisher
    log = pub.log
    return compose(
        static,
        trend,
        sample=st.sample,
        mode=st.mode,
        gains=st.gains,
        setpoint_pct=st.setpoint_pct,
        manual_u_v=st.manual_u_v,
        alarms=st.alarms,
        recent_events=pub.recent_events,
        stats=st.stats,
        misses=st.misses,
        dropped=st.dropped,
        log_bytes=log.size_bytes() if log is not None else 0,
        controller=st.controller,
        heartbeat_relay=st.heartbeat_relay,
    )


def compose(
    static: Static,
    trend: TrendBuffer,
    *,
    sample: Sequence[Any] | None,
    mode: str,
    controller: str,
    gains: GainSet,
    setpoint_pct: float,
    manual_u_v: float,
    alarms: tuple[str, ...],
    recent_events: Any,
    stats: Stats | None,
    misses: int,
    dropped: int,
    log_bytes: int,
    heartbeat_relay: str | None = None,
) -> Snapshot:
    """A snapshot from its parts: the runtime's (``take``), or what the log writer process
    drained (``console.writerconsole``). ``recent_events``: oldest first. Without
    ``heartbeat_relay`` the relay's state is the newest event that tells it."""
    events = _recent(recent_events)
    history = _alarm_history(recent_events)
    if heartbeat_relay is None:
        heartbeat_relay = relay_state(recent_events)
    law = controller
    if sample is None:
        values = dict.fromkeys(("t", "sp", "lvl", "u", "raw", "s", "e"), math.nan)
        status = "—"
    else:
        values = {
            "t": _f(sample[_T]),
            "sp": _f(sample[_SP]),
            "lvl": _f(sample[_LEVEL]),
            "u": _f(sample[_U]),
            "raw": _f(sample[_U_RAW]),
            "s": _f(sample[_S]),
            "e": _f(sample[_E]),
        }
        status = str(sample[_STATUS])
    terms = NO_TERMS if sample is None else tuple(_f(sample[i]) for i in _TERMS)
    return Snapshot(
        static=static,
        t_s=values["t"] if sample is not None else 0.0,
        started=sample is not None,
        mode=mode,
        controller=law,
        gains=gains_of(gains, law),
        setpoint_pct=setpoint_pct,
        path_pct=values["sp"],
        level_pct=values["lvl"],
        u_v=values["u"],
        u_unclamped_v=values["raw"],
        e_v=values["e"],
        s=values["s"],
        status=status,
        manual_u_v=manual_u_v,
        alarms=alarms,
        alarm_history=history,
        heartbeat_relay=heartbeat_relay,
        events=events,
        stats=stats,
        misses=misses,
        dropped=dropped,
        log_bytes=log_bytes,
        trend=trend,
        terms=terms,
    )


def _recent(events: Any) -> tuple[Event, ...]:
    # The loop appends while we copy; list(deque) runs in C under the GIL, so it
    # cannot see a half-done append, but retry rather than trust that forever.
    for _ in range(3):
        try:
            items = list(events)
            break
        except RuntimeError:
            continue
    else:
        return ()
    return tuple(reversed(items[-EVENTS_SHOWN:]))


def _alarm_history(events: Any) -> tuple[tuple[str, bool], ...]:
    latest: dict[str, bool] = {}
    for ev in _recent_all(events):
        if ev.kind == "alarm" and isinstance(ev.details, dict):
            name = ev.details.get("alarm")
            if isinstance(name, str):
                latest[name] = bool(ev.details.get("active"))
    return tuple(latest.items())


def relay_state(events: Any) -> str:
    """The relay's state from the events (the loop logs it when the rig opens, on a drop
    and on a re-arm); 'off' if none says."""
    for ev in reversed(_recent_all(events)):
        if isinstance(ev.details, dict):
            state = ev.details.get("relay")
            if isinstance(state, str):
                return state
    return "off"


def _recent_all(events: Any) -> list[Event]:
    for _ in range(3):  # as _recent: the loop may append while we copy
        try:
            return list(events)
        except RuntimeError:
            continue
    return []


def trend_point(sample: Sequence[Any]) -> tuple[float, float, float, float]:
    """(t_s, level %, setpoint %, u V) of a sample tuple: what the trends plot."""
    return _f(sample[_T]), _f(sample[_LEVEL]), _f(sample[_SP]), _f(sample[_U])


def observe(trend: TrendBuffer, runtime: Runtime) -> None:
    """Add the newest sample to the trend (called ~20 times a second of wall time)."""
    sample = runtime.publisher.latest
    if sample is not None:
        t_s, *values = trend_point(sample)
        trend.add(t_s, values)
