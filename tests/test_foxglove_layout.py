"""docs/foxglove-layout.json opens on tankctl's topics: every panel of the layout tree
is configured, and every path it plots names a field the schema has, of the type the
panel needs (numbers for plots)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from foxglove_rules import datatypes

from tankctl.log.schema import (
    EVENT_TOPIC,
    SAMPLE_TOPIC,
    STATE_TOPIC,
    STATS_TOPIC,
    Event,
    Sample,
    State,
    Stats,
    json_schema,
)

LAYOUT = Path(__file__).resolve().parent.parent / "docs" / "foxglove-layout.json"
TOPICS = {SAMPLE_TOPIC: Sample, EVENT_TOPIC: Event, STATS_TOPIC: Stats, STATE_TOPIC: State}


def _leaves(node: Any) -> list[str]:
    if isinstance(node, str):
        return [node]
    return _leaves(node["first"]) + _leaves(node["second"])


def _field_type(path: str) -> str:
    topic, _, field = path.partition(".")
    cls = TOPICS[topic]
    return datatypes(json_schema(cls), cls.__name__)[cls.__name__][field]


def test_the_layout_plots_level_setpoint_pump_surface_and_shows_the_state() -> None:
    layout = json.loads(LAYOUT.read_text(encoding="utf-8"))
    config = layout["configById"]
    panels = _leaves(layout["layout"])
    assert sorted(panels) == sorted(config)
    plotted = {
        p["value"] for key, c in config.items() if key.startswith("Plot!") for p in c["paths"]
    }
    assert {f"{SAMPLE_TOPIC}.{f}" for f in ("level_pct", "setpoint_pct", "u_v", "s")} <= plotted
    for path in plotted:
        assert _field_type(path) == "float64", path
    states = [
        p["value"] for key, c in config.items() if key.startswith("State") for p in c["paths"]
    ]
    assert f"{STATE_TOPIC}.mode" in states
    for path in states:
        assert _field_type(path) == "string", path
    raw = {c["topicPath"] for key, c in config.items() if key.startswith("RawMessages!")}
    assert STATE_TOPIC in raw and raw <= set(TOPICS)
