"""Finish a log whose writer was killed (docs/log-format.md, "Recovering a killed log").

A killed writer leaves the header, the metadata, the attachment and every chunk
it flushed, then possibly a partial chunk, and no summary: the seeking reader
fails, the non-seeking reader returns the complete chunks and then raises.
``salvage`` reads records in one pass (``tankctl.log.scan``: CRCs checked, a
damaged chunk skipped and reading goes on with the next, bounded decompression);
``recover`` copies what it got into a new, finished, indexed file and can add
events (the supervisor's note of what it did).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from tankctl.core.errors import LogError, UsageError
from tankctl.log.scan import Damage, NotMcap, scan
from tankctl.log.schema import (
    EVENT_TOPIC,
    LOG_CHANNELS,
    SAMPLE_TOPIC,
    Event,
    MessageEncoder,
    schema_bytes,
)


class RecoverError(LogError):
    """Nothing could be recovered (exit 1)."""


@dataclass
class Salvage:
    """What one pass over a (possibly broken) log found."""

    total_bytes: int = 0
    good_bytes: int = 0
    """End of the last complete record (for a message: of its chunk)."""
    records: int = 0
    messages: int = 0
    samples: int = 0
    first_t_s: float | None = None
    last_t_s: float | None = None
    wall0_ns: int | None = None
    """The run's start on the wall clock: first sample's log_time − its t_s."""
    finished: bool = False
    """A footer was found: the file was not broken."""
    stopped: str | None = None
    """Why reading stopped early, or None at a clean end."""
    damage: Damage = field(default_factory=Damage)
    """Damaged chunks and records skipped on the way (``tankctl.log.scan``)."""

    def describe(self) -> str:
        span = (
            f", t = {self.first_t_s:.1f} … {self.last_t_s:.1f} s"
            if self.first_t_s is not None and self.last_t_s is not None
            else ""
        )
        states = [self.damage.describe()] if self.damage.damaged else []
        if self.finished and not self.damage.damaged:
            states.append("the file was already finished")
        elif self.stopped and not self.finished:
            states.append(self.stopped)
        return f"{self.messages} messages ({self.samples} samples{span}); " + "; ".join(states)


def salvage(f: IO[bytes], report: Salvage) -> Iterator[Any]:
    """Every readable record of the stream, in order (damaged chunks skipped, see
    ``tankctl.log.scan``); fills ``report`` as it goes."""
    from mcap.records import Channel, Message

    damage = report.damage
    sample_channels: set[int] = set()
    last_sample: bytes | None = None  # decoded once at the end, not per message
    try:
        try:
            records = scan(f, damage)
            for record in records:
                if damage.headless and not sample_channels:
                    sample_channels.add(1)  # tankctl's layout (LOG_CHANNELS): samples first
                report.records += 1
                if isinstance(record, Message):
                    report.messages += 1
                    if record.channel_id in sample_channels:
                        report.samples += 1
                        last_sample = record.data
                        if report.first_t_s is None:
                            report.first_t_s = _t_s(record.data)
                            if report.first_t_s is not None:
                                first_ns = round(report.first_t_s * 1e9)
                                report.wall0_ns = record.log_time - first_ns
                elif isinstance(record, Channel) and record.topic == SAMPLE_TOPIC:
                    sample_channels.add(record.id)
                yield record
        except NotMcap:
            name = getattr(f, "name", "input")
            raise UsageError(f"{name}: not an MCAP file") from None
    finally:
        report.total_bytes = damage.size_bytes
        report.good_bytes = damage.good_bytes
        report.finished = damage.finished
        report.stopped = damage.tail
        if last_sample is not None:
            report.last_t_s = _t_s(last_sample)


def _t_s(data: bytes) -> float | None:
    try:
        value = json.loads(data).get("t_s")
    except (ValueError, AttributeError, RecursionError):  # hostile JSON: no time from it
        return None
    return float(value) if isinstance(value, int | float) else None


@dataclass
class Note:
    """An event to add to the recovered log at wall-clock time ``wall_ns``."""

    wall_ns: int
    kind: str
    message: str
    details: dict[str, Any] = field(default_factory=dict)


def recover(
    src: Path, dst: Path, notes: Sequence[Note] = (), samples: Sequence[tuple[int, bytes]] = ()
) -> Salvage:
    """Write every complete record of ``src`` (and ``notes``) to a finished ``dst``.
    ``samples``: (log time, JSON) of samples that never reached ``src`` (the ring of a
    dead writer), added after its own."""
    if not src.is_file():
        raise UsageError(f"{src}: no such file")
    if dst.exists():
        raise UsageError(f"{dst}: already exists (refusing to overwrite)")
    if dst.resolve() == src.resolve():
        raise UsageError("the output must be a new file, not the input")
    partial = dst.with_name(dst.name + ".partial")
    report = Salvage()
    try:
        with open(src, "rb") as f, open(partial, "wb") as out:
            _copy(f, out, report, notes, samples)
            out.flush()
            os.fsync(out.fileno())
        os.replace(partial, dst)
    except BaseException:
        partial.unlink(missing_ok=True)
        raise
    return report


def _copy(
    f: IO[bytes],
    out: IO[bytes],
    report: Salvage,
    notes: Sequence[Note],
    samples: Sequence[tuple[int, bytes]] = (),
) -> None:
    from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema
    from mcap.writer import CompressionType, Writer

    writer = Writer(out, compression=CompressionType.ZSTD)
    started = False
    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    event_channel: int | None = None
    sample_channel: int | None = None
    last_ns = 0  # the latest log time copied: notes go after it

    def start(profile: str = "", library: str = "") -> None:
        nonlocal started
        if not started:
            writer.start(profile=profile, library=library)
            started = True

    for record in salvage(f, report):
        if isinstance(record, Header):
            start(record.profile, record.library)
            continue
        if not started and report.damage.headless:
            # Its header, schemas and channels were in the lost start: tankctl's layout.
            start(library="tankctl (recovered: the start of the file was lost)")
            for i, (topic, cls) in enumerate(LOG_CHANNELS, 1):
                schemas[i] = writer.register_schema(
                    name=f"tankctl.{cls.__name__}", encoding="jsonschema", data=schema_bytes(cls)
                )
                channels[i] = writer.register_channel(
                    topic=topic, message_encoding="json", schema_id=schemas[i]
                )
                if topic == EVENT_TOPIC:
                    event_channel = channels[i]
                elif topic == SAMPLE_TOPIC:
                    sample_channel = channels[i]
        start()
        if isinstance(record, Schema):
            # a finished file repeats schemas and channels in its summary: register once
            if record.id not in schemas:
                schemas[record.id] = writer.register_schema(
                    name=record.name, encoding=record.encoding, data=record.data
                )
        elif isinstance(record, Channel):
            if record.id not in channels:
                channels[record.id] = writer.register_channel(
                    topic=record.topic,
                    message_encoding=record.message_encoding,
                    schema_id=schemas.get(record.schema_id, 0),
                    metadata=dict(record.metadata),
                )
                if record.topic == EVENT_TOPIC:
                    event_channel = channels[record.id]
                elif record.topic == SAMPLE_TOPIC:
                    sample_channel = channels[record.id]
        elif isinstance(record, Message):
            if record.channel_id in channels:
                last_ns = max(last_ns, record.log_time)
                writer.add_message(
                    channel_id=channels[record.channel_id],
                    log_time=record.log_time,
                    data=record.data,
                    publish_time=record.publish_time,
                    sequence=record.sequence,
                )
        elif isinstance(record, Metadata):
            writer.add_metadata(record.name, dict(record.metadata))
        elif isinstance(record, Attachment):
            writer.add_attachment(
                create_time=record.create_time,
                log_time=record.log_time,
                name=record.name,
                media_type=record.media_type,
                data=record.data,
            )
    if report.records == 0:
        raise RecoverError(f"nothing to recover: {report.stopped or 'empty file'}")
    start()
    if samples and sample_channel is not None:
        for log_ns, data in samples:
            writer.add_message(
                channel_id=sample_channel, log_time=log_ns, data=data, publish_time=log_ns
            )
            last_ns = max(last_ns, log_ns)
        report.samples += len(samples)
        report.messages += len(samples)
    if notes:
        if event_channel is None:
            schema_id = writer.register_schema(
                name="tankctl.Event", encoding="jsonschema", data=schema_bytes(Event)
            )
            event_channel = writer.register_channel(
                topic=EVENT_TOPIC, message_encoding="json", schema_id=schema_id
            )
        enc = MessageEncoder()
        wall0 = report.wall0_ns if report.wall0_ns is not None else notes[0].wall_ns
        at_ns = last_ns
        for note in notes:
            # A note tells what happened after everything in the file: never before its
            # last message (at --speed > 1 the log's time runs ahead of the wall clock).
            at_ns = max(note.wall_ns, at_ns + 1)
            event = Event((at_ns - wall0) / 1e9, note.kind, note.message, note.details)
            writer.add_message(
                channel_id=event_channel,
                log_time=at_ns,
                data=enc.encode(event),
                publish_time=note.wall_ns,
            )
    writer.finish()  # type: ignore[no-untyped-call]


def recover_in_place(
    path: Path, notes: Sequence[Note] = (), samples: Sequence[tuple[int, bytes]] = ()
) -> tuple[Salvage, Path]:
    """Recover ``path`` to a finished file at the same path; the raw file is kept
    beside it as ``<name>.broken``. Returns the report and the raw file's new path."""
    fixed = path.with_name(path.name + ".recovered")
    report = recover(path, fixed, notes, samples)
    broken = path.with_name(path.name + ".broken")
    os.replace(path, broken)
    os.replace(fixed, path)
    return report, broken


def samples_in(path: Path) -> int:
    """How many samples a log holds (read in one pass, damaged chunks skipped)."""
    report = Salvage()
    with open(path, "rb") as f:
        for _ in salvage(f, report):
            pass
    return report.samples
