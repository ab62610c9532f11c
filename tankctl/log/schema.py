"""Message types of the run log and their JSON Schemas (docs/log-format.md).

Messages are JSON objects with a ``jsonschema`` schema per channel, so Foxglove
and any MCAP reader open them without tankctl. The schemas follow the rules of
the JSON Schema parser in Foxglove and Lichtblick (docs/viewers.md): one type per
field (never ``["number", "null"]``), every object with ``properties``.

Non-finite numbers: JSON has no NaN, and a ``null`` would need a second type.
A field typed ``float | None`` is optional in the schema and *absent* from a
message when its value is NaN, ±inf or None (a sensor fault, a read error, a
law that has no surface); readers treat a missing field as NaN. ``MessageEncoder``
does that omission; every message written (log and live stream) goes through it.
"""

from __future__ import annotations

import functools
import json
import math
import types
import typing
from typing import Any, get_args, get_type_hints

import msgspec

SAMPLE_TOPIC = "/tank/sample"
EVENT_TOPIC = "/tank/event"
STATS_TOPIC = "/tank/stats"
STATE_TOPIC = "/tank/state"

EVENT_KINDS = (
    "run",
    "mode",
    "setpoint",
    "controller",
    "alarm",
    "fault",
    "operator",
    "overrun",
    "dropped",
    "foxglove",
)


class Sample(msgspec.Struct):
    """One control cycle. Field order = the tuple the loop publishes."""

    t_s: float
    k: int
    setpoint_pct: float
    level_pct: float | None
    level_v: float | None
    ai_raw_v: float | None
    u_v: float
    u_unclamped_v: float | None
    s: float | None
    e_v: float | None
    mode: str
    controller: str
    status: str
    lateness_us: float
    cycle_us: float
    read_us: float
    law_us: float
    write_us: float
    publish_us: float
    """Time the previous cycle spent handing its sample to the log queue."""
    # The law's terms (tankctl.laws.base.LawTerms, docs/log-format.md): absent when the
    # law has no such term, in MANUAL and after a trip. Same order as LawTerms.
    u_ff_v: float | None = None
    u_eq_v: float | None = None
    u_sw_v: float | None = None
    r_ref_v: float | None = None
    u_p_v: float | None = None
    u_i_v: float | None = None
    u_d_v: float | None = None


SAMPLE_FIELDS: tuple[str, ...] = Sample.__struct_fields__
SAMPLE_INDEX: dict[str, int] = {name: i for i, name in enumerate(SAMPLE_FIELDS)}
"""Position of each field in the tuple the loop publishes (the loop builds a plain tuple:
no object per sample on its thread). Readers index by name through this, never by number."""


class Event(msgspec.Struct):
    t_s: float
    kind: str
    message: str
    details: dict[str, Any] = {}
    """Free-form per kind (e.g. setpoint: source, old, new); an object with no declared
    properties in the schema: its keys change type between kinds (``new`` is a number
    for a setpoint, a string for a mode)."""


class State(msgspec.Struct):
    """What the run is doing now: live stream only, sent on change and to each new
    subscriber (a viewer that connects mid-run sees it at once; the log has the same
    facts as events)."""

    t_s: float
    mode: str
    setpoint_pct: float
    """The operator's target, percent of span."""
    law: str
    gains: str
    """Name of the gain set (the config's ``gains`` entry)."""
    alarms: list[str]
    """Alarms active now (empty: none)."""
    latched: bool
    """A trip is latched: the operator must acknowledge before AUTO/MANUAL."""
    backend: str
    """'sim' or 'daqmx'."""
    description: str
    """The rig's banner, e.g. 'SIMULATED TANK (fopdt)'."""
    heartbeat_relay: str
    """The heartbeat watchdog relay in the pump's enable: 'off' (none on this rig), 'held',
    'toggling' (driven, not read back) or 'dropped' (the pump has no power)."""


class Percentiles(msgspec.Struct):
    p50: float | None
    p99: float | None
    max: float | None


class Stats(msgspec.Struct):
    t_s: float
    window_s: float
    samples: int
    lateness_us: Percentiles
    read_us: Percentiles
    law_us: Percentiles
    write_us: Percentiles
    cycle_us: Percentiles
    publish_us: Percentiles
    misses: int
    """Deadlines missed since the start of the run."""
    dropped: int
    """Samples dropped from the log queue since the start (must stay 0)."""
    queue_depth: int


LOG_CHANNELS: tuple[tuple[str, type[msgspec.Struct]], ...] = (
    (SAMPLE_TOPIC, Sample),
    (EVENT_TOPIC, Event),
    (STATS_TOPIC, Stats),
)
"""The log's channels in the order ``log.writer.RunLog`` registers them: schema and
channel ids 1, 2, 3. A reader of a file whose start is gone (``log.scan``) uses it."""

DESCRIPTIONS = {
    "t_s": "seconds since the start of the run (the cycle's deadline)",
    "k": "cycle index: deadline = start + k·period; a gap means missed deadlines",
    "setpoint_pct": "setpoint r the law sees, percent of span",
    "level_pct": "measured level, percent",
    "level_v": "measured level, volts of the 0–5 V span",
    "ai_raw_v": "analog input volts as read",
    "u_v": "pump output applied, volts",
    "u_unclamped_v": "law output before the clamp, volts",
    "s": "sliding surface of the active law (PID: error), in the law's own units",
    "e_v": "error r − θ, volts",
    "mode": "AUTO, MANUAL, TRIPPED or STOPPED",
    "status": "reading status: OK, SENSOR_FAULT or READ_ERROR",
    "lateness_us": "wake-up time minus deadline, µs of run time (×speed of wall time)",
    "cycle_us": "wake-up to end of write, µs",
}


_ABSENT = "absent when not finite (NaN, ±inf)"


@functools.cache
def optional_fields(cls: type[msgspec.Struct]) -> tuple[str, ...]:
    """Fields typed ``X | None``: optional in the schema, omitted when not finite."""
    hints = get_type_hints(cls)
    return tuple(n for n in cls.__struct_fields__ if _is_optional(hints[n]))


def reading_type(cls: type[msgspec.Struct]) -> type[msgspec.Struct]:
    """``cls`` as a reader decodes it: the writer leaves optional fields out when they are
    not finite (``MessageEncoder``), so they may be absent and then read as None. Nested
    message types get the same treatment; a field that is not optional is still required."""
    hints = get_type_hints(cls)
    optional = set(optional_fields(cls))
    fields: list[Any] = []
    for name in cls.__struct_fields__:
        tp = hints[name]
        if isinstance(tp, type) and issubclass(tp, msgspec.Struct):
            tp = reading_type(tp)
        fields.append((name, tp, None) if name in optional else (name, tp))
    return msgspec.defstruct(f"{cls.__name__}Read", fields, kw_only=True)


def _is_optional(tp: Any) -> bool:
    return typing.get_origin(tp) in (typing.Union, types.UnionType) and type(None) in get_args(tp)


def _json_type(tp: Any) -> dict[str, Any]:
    if _is_optional(tp):
        inner = [a for a in get_args(tp) if a is not type(None)]
        if len(inner) != 1:
            raise TypeError(tp)
        return _json_type(inner[0])  # one type: absence, not null, says "no value"
    if tp is bool:
        return {"type": "boolean"}
    if tp is float:
        return {"type": "number"}
    if tp is int:
        return {"type": "integer"}
    if tp is str:
        return {"type": "string"}
    if typing.get_origin(tp) is dict:
        return {"type": "object", "properties": {}, "additionalProperties": True}
    if typing.get_origin(tp) is list:
        (item,) = get_args(tp)
        return {"type": "array", "items": _json_type(item)}
    if isinstance(tp, type) and issubclass(tp, msgspec.Struct):
        return json_schema(tp)
    raise TypeError(tp)


def json_schema(cls: type[msgspec.Struct]) -> dict[str, Any]:
    hints = get_type_hints(cls)
    props = {}
    optional = optional_fields(cls)
    for name in cls.__struct_fields__:
        prop = _json_type(hints[name])
        text = DESCRIPTIONS.get(name) if cls is Sample else None
        if name in optional:
            text = f"{text}; {_ABSENT}" if text else _ABSENT
        if text:
            prop["description"] = text
        props[name] = prop
    required = [
        n
        for n, d in zip(cls.__struct_fields__, _defaults(cls), strict=True)
        if d is msgspec.NODEFAULT and n not in optional
    ]
    return {
        "title": f"tankctl.{cls.__name__}",
        "type": "object",
        "properties": props,
        "required": required,
    }


def _defaults(cls: type[msgspec.Struct]) -> list[Any]:
    fields = cls.__struct_fields__
    defaults = list(cls.__struct_defaults__)
    return [msgspec.NODEFAULT] * (len(fields) - len(defaults)) + defaults


def schema_bytes(cls: type[msgspec.Struct]) -> bytes:
    return json.dumps(json_schema(cls), ensure_ascii=False).encode()


def to_message(msg: msgspec.Struct) -> dict[str, Any]:
    """The JSON object of ``msg``: optional fields that are None or not finite left out
    (nested structs too), so the message validates against ``json_schema``."""
    optional = optional_fields(type(msg))
    out: dict[str, Any] = {}
    for name in msg.__struct_fields__:
        value = getattr(msg, name)
        if isinstance(value, msgspec.Struct):
            value = to_message(value)
        elif name in optional and (
            value is None or (isinstance(value, float) and not math.isfinite(value))
        ):
            continue
        out[name] = value
    return out


class MessageEncoder:
    """JSON bytes of a message, non-finite optional fields omitted (see the module doc)."""

    def __init__(self) -> None:
        self._enc = msgspec.json.Encoder()

    def encode(self, msg: msgspec.Struct) -> bytes:
        data = self._enc.encode(msg)
        # msgspec writes NaN, ±inf and None as null. No null: nothing to leave out, and
        # this (the usual case, ~1 µs) is all it costs; else the slower dict route.
        if b"null" not in data:
            return data
        return self._enc.encode(to_message(msg))
