"""Reading a run log back with the standard ``mcap`` reader.

``read_run`` gives the samples as numpy columns, the events, the stats, the
``run`` metadata and the resolved config. A file whose writer was killed has no
summary section: it is read with the non-seeking reader, which returns every
complete chunk.
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tankctl.core.errors import TankctlError
from tankctl.log.schema import EVENT_TOPIC, SAMPLE_FIELDS, SAMPLE_TOPIC, STATS_TOPIC

_TEXT_FIELDS = ("mode", "controller", "status")


@dataclass
class RunData:
    path: Path
    samples: dict[str, np.ndarray]
    """Sample columns by field name; text fields are object arrays; null -> NaN."""
    events: list[dict[str, Any]]
    stats: list[dict[str, Any]]
    metadata: dict[str, dict[str, str]]
    config: dict[str, Any] | None
    log_times_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    complete: bool = True
    """False when the file had no summary (killed writer) and was read chunk by chunk."""

    @property
    def run(self) -> dict[str, str]:
        return self.metadata.get("run", {})

    @property
    def period_s(self) -> float:
        return float(self.run.get("period_s", "0.1"))

    def __len__(self) -> int:
        return len(self.samples.get("t_s", ()))


def sample_columns(rows: list[dict[str, Any]]) -> dict[str, np.ndarray]:
    cols: dict[str, np.ndarray] = {}
    for name in SAMPLE_FIELDS:
        values = [r.get(name) for r in rows]
        if name in _TEXT_FIELDS:
            cols[name] = np.array(values, dtype=object)
        elif name == "k":
            cols[name] = np.array(values, dtype=np.int64)
        else:
            cols[name] = np.array([np.nan if v is None else v for v in values], dtype=float)
    return cols


def read_run(path: str | Path) -> RunData:
    """Read a run log (finished, or left by a killed writer) into numpy columns.

    :param path: an MCAP file written by ``tankctl run``.
    :returns: the ``/tank/sample`` fields as arrays, the events, the ``run`` metadata and
        the attached resolved config.
    :raises TankctlError: when the file is missing or holds no readable run.
    """
    from mcap.exceptions import McapError
    from mcap.reader import SeekingReader

    path = Path(path)
    if not path.is_file():
        raise TankctlError(f"no such log: {path}")
    try:
        with open(path, "rb") as f:
            reader = SeekingReader(f)
            if reader.get_summary() is not None:
                return _read(reader, path)
    except (McapError, OSError, ValueError, struct.error):
        pass
    # No summary (the writer was killed): stream it, keeping every complete record.
    try:
        with open(path, "rb") as f:
            data = _read_stream(f, path)
    except (McapError, OSError, ValueError, struct.error) as exc:
        raise TankctlError(f"{path}: not a readable MCAP log ({exc})") from None
    data.complete = False
    return data


class _Collector:
    """Messages by topic as they come, then one RunData."""

    def __init__(self) -> None:
        self.rows: list[dict[str, Any]] = []
        self.times: list[int] = []
        self.events: list[dict[str, Any]] = []
        self.stats: list[dict[str, Any]] = []
        self.metadata: dict[str, dict[str, str]] = {}
        self.config: Any = None

    def message(self, topic: str | None, message: Any) -> None:
        if topic == SAMPLE_TOPIC:
            self.rows.append(json.loads(message.data))
            self.times.append(message.log_time)
        elif topic == EVENT_TOPIC:
            self.events.append(json.loads(message.data))
        elif topic == STATS_TOPIC:
            self.stats.append(json.loads(message.data))

    def attachment(self, name: str, data: bytes) -> None:
        if name == "config.yaml":
            import yaml

            self.config = yaml.safe_load(data)

    def result(self, path: Path) -> RunData:
        return RunData(
            path=path,
            samples=sample_columns(self.rows),
            events=self.events,
            stats=self.stats,
            metadata=self.metadata,
            config=self.config,
            log_times_ns=np.array(self.times, dtype=np.int64),
        )


def _read_stream(f: Any, path: Path) -> RunData:
    """Every complete record of a file cut short, in file order (``log recover``'s salvage:
    mcap's stream reader, CRCs checked, stopping quietly at the first broken record)."""
    from mcap.records import Attachment, Channel, Message, Metadata

    from tankctl.core.errors import UsageError
    from tankctl.log.recover import Salvage, salvage

    out = _Collector()
    channels: dict[int, str] = {}
    try:
        for record in salvage(f, Salvage()):
            if isinstance(record, Channel):
                channels[record.id] = record.topic
            elif isinstance(record, Message):
                out.message(channels.get(record.channel_id), record)
            elif isinstance(record, Metadata):
                out.metadata[record.name] = dict(record.metadata)
            elif isinstance(record, Attachment):
                out.attachment(record.name, record.data)
    except UsageError:
        raise TankctlError(f"{path}: not a readable MCAP log (not an MCAP file)") from None
    return out.result(path)


def _read(reader: Any, path: Path) -> RunData:
    out = _Collector()
    for _schema, channel, message in reader.iter_messages():
        out.message(channel.topic, message)
    for record in reader.iter_metadata():
        out.metadata[record.name] = dict(record.metadata)
    for attachment in reader.iter_attachments():
        out.attachment(attachment.name, attachment.data)
    return out.result(path)
