"""Every schema tankctl writes (log and live stream) passes the Foxglove/Lichtblick
parser rules, and real messages, NaN and ±inf included, validate against it."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import jsonschema
import pytest
from foxglove_rules import FoxgloveSchemaError, datatypes
from mcap.reader import make_reader

from tankctl.config import FaultSpec
from tankctl.log.read import read_run
from tankctl.log.schema import (
    SAMPLE_FIELDS,
    Event,
    MessageEncoder,
    Percentiles,
    Sample,
    State,
    Stats,
    json_schema,
    optional_fields,
)
from tankctl.runtime.assembly import build_runtime
from tankctl.runtime.clock import VirtualClock
from tankctl.runtime.lockstep import sim_plan

ALL = (Sample, Event, Stats, State)


@pytest.mark.parametrize(
    "bad",
    [
        {"type": "object", "properties": {"x": {"type": ["number", "null"]}}},
        {"type": "object", "properties": {"d": {"type": "object"}}},
        {"type": "object", "properties": {"x": {"type": "null"}}},
        {"type": "object", "properties": {"a": {"type": "array", "items": {"type": "null"}}}},
        {"type": "object"},
        {"type": ["object"], "properties": {}},
    ],
)
def test_the_checker_rejects_what_the_viewers_reject(bad: dict[str, Any]) -> None:
    with pytest.raises(FoxgloveSchemaError):
        datatypes(bad)


@pytest.mark.parametrize("cls", ALL, ids=lambda c: c.__name__)
def test_each_schema_follows_the_foxglove_rules(cls: type) -> None:
    schema = json_schema(cls)
    jsonschema.Draft202012Validator.check_schema(schema)
    types = datatypes(schema, cls.__name__)
    if cls is Sample:  # the plotted fields are numbers for the viewer
        for name in ("level_pct", "setpoint_pct", "u_v", "s", "e_v", "t_s"):
            assert types["Sample"][name] == "float64"


def _sample(**values: Any) -> Sample:
    base: dict[str, Any] = dict.fromkeys(SAMPLE_FIELDS, 1.0)
    base.update(k=3, mode="AUTO", controller="smc", status="OK")
    base.update(values)
    return Sample(*(base[f] for f in SAMPLE_FIELDS))


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, None])
def test_non_finite_values_are_left_out_and_still_validate(bad: float | None) -> None:
    optional = optional_fields(Sample)
    assert {"level_pct", "level_v", "ai_raw_v", "u_unclamped_v", "s", "e_v"} <= set(optional)
    sample = _sample(**dict.fromkeys(optional, bad))
    doc = json.loads(MessageEncoder().encode(sample))
    jsonschema.validate(doc, json_schema(Sample))
    assert not set(optional) & set(doc)
    assert doc["u_v"] == 1.0 and doc["k"] == 3
    stats = Stats(
        0.0, 1.0, 0, *[Percentiles(bad, bad, bad)] * 6, misses=0, dropped=0, queue_depth=0
    )
    doc = json.loads(MessageEncoder().encode(stats))
    jsonschema.validate(doc, json_schema(Stats))
    assert doc["lateness_us"] == {}


def test_a_null_would_not_validate() -> None:
    """The schema is strict: the old encoding (null for NaN) is refused, so the omission
    is what makes the NaN messages valid, not a lax schema."""
    doc = json.loads(MessageEncoder().encode(_sample()))
    doc["level_pct"] = None
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(doc, json_schema(Sample))


def test_a_log_with_a_nan_fault_passes_the_rules_and_reads_back_as_nan(tmp_path: Path) -> None:
    plan = sim_plan(
        setpoint_pct=40.0, duration_s=20.0, faults=[FaultSpec(kind="nan", t_s=5.0, duration_s=2.0)]
    )
    log = plan.log_path = tmp_path / "nan.mcap"
    runtime, _ = build_runtime(plan, clock=VirtualClock())
    runtime.run()
    absent = 0
    with open(log, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        assert {c.topic for c in summary.channels.values()} >= {"/tank/sample", "/tank/event"}
        for schema in summary.schemas.values():
            datatypes(json.loads(schema.data), schema.name)
        validators: dict[int, Any] = {}
        for schema, channel, message in reader.iter_messages():
            assert schema is not None
            v = validators.setdefault(
                schema.id, jsonschema.Draft202012Validator(json.loads(schema.data))
            )
            doc = json.loads(message.data)
            v.validate(doc)
            if channel.topic == "/tank/sample" and "level_pct" not in doc:
                absent += 1
    assert absent > 0, "the NaN fault produced no sample without a level"
    data = read_run(log)
    level = data.samples["level_pct"]
    assert int(sum(math.isnan(x) for x in level)) == absent


def test_finite_messages_are_msgspecs_own_encoding_and_text_null_is_kept() -> None:
    import msgspec

    sample = _sample(level_pct=40.0, level_v=2.0, ai_raw_v=2.0, u_unclamped_v=3.0, s=0.1)
    assert MessageEncoder().encode(sample) == msgspec.json.encode(sample)
    event = Event(1.0, "fault", "read returned null", {"value": None, "source": "console"})
    doc = json.loads(MessageEncoder().encode(event))
    jsonschema.validate(doc, json_schema(Event))
    assert doc["message"] == "read returned null" and doc["details"]["value"] is None
