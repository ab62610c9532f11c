"""Message types of the run log and their JSON Schemas (docs/log-format.md).

Messages are JSON objects with a ``jsonschema`` schema per channel, so Foxglove
and any MCAP reader open them without tankctl. Non-finite numbers are written
as ``null`` (JSON has no NaN); the schemas allow null where that can happen.
"""

from __future__ import annotations

import json
import types
import typing
from typing import Any, get_args, get_type_hints

import msgspec

SAMPLE_TOPIC = "/tank/sample"
EVENT_TOPIC = "/tank/event"
STATS_TOPIC = "/tank/stats"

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


SAMPLE_FIELDS: tuple[str, ...] = Sample.__struct_fields__
SAMPLE_INDEX: dict[str, int] = {name: i for i, name in enumerate(SAMPLE_FIELDS)}
"""Position of each field in the tuple the loop publishes (the loop builds a plain tuple:
no object per sample on its thread). Readers index by name through this, never by number."""


class Event(msgspec.Struct):
    t_s: float
    kind: str
    message: str
    details: dict[str, Any] = {}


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


DESCRIPTIONS = {
    "t_s": "seconds since the start of the run (the cycle's deadline)",
    "k": "cycle index: deadline = start + k·period; a gap means missed deadlines",
    "setpoint_pct": "setpoint r the law sees, percent of span",
    "level_pct": "measured level, percent",
    "level_v": "measured level, volts of the 0–5 V span",
    "ai_raw_v": "analog input volts as read",
    "u_v": "pump output applied, volts",
    "u_unclamped_v": "law output before the clamp, volts",
    "s": "sliding surface (PID: error)",
    "e_v": "error r − θ, volts",
    "mode": "AUTO, MANUAL, TRIPPED or STOPPED",
    "status": "reading status: OK, SENSOR_FAULT or READ_ERROR",
    "lateness_us": "wake-up time minus deadline, µs",
    "cycle_us": "wake-up to end of write, µs",
}


def _json_type(tp: Any) -> dict[str, Any]:
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        inner = [a for a in get_args(tp) if a is not type(None)]
        schema = _json_type(inner[0])
        return {**schema, "type": [schema["type"], "null"]}
    if tp is float:
        return {"type": "number"}
    if tp is int:
        return {"type": "integer"}
    if tp is str:
        return {"type": "string"}
    if typing.get_origin(tp) is dict:
        return {"type": "object"}
    if isinstance(tp, type) and issubclass(tp, msgspec.Struct):
        return json_schema(tp)
    raise TypeError(tp)


def json_schema(cls: type[msgspec.Struct]) -> dict[str, Any]:
    hints = get_type_hints(cls)
    props = {}
    for name in cls.__struct_fields__:
        prop = _json_type(hints[name])
        if name in DESCRIPTIONS and cls is Sample:
            prop["description"] = DESCRIPTIONS[name]
        props[name] = prop
    required = [
        n
        for n, d in zip(cls.__struct_fields__, _defaults(cls), strict=True)
        if d is msgspec.NODEFAULT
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
