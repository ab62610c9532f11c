"""A small MCAP writer with a fast per-message path.

``mcap.writer.Writer`` spends ~5 µs per ``add_message`` (a dataclass per
message, several small stream writes, index and statistics updates); at 100 Hz
lock-step that is most of the run's time. This writer produces the same
records — chunked, zstd, message indexes, and a summary with schemas, channels,
statistics, chunk/attachment/metadata indexes and summary offsets — using the
``mcap`` package's own record classes for everything except the message
record, which is one ``struct.pack`` into the chunk buffer (~0.5 µs).

One difference on purpose: schema and channel records are written at the top of
the data section as soon as they are registered (the spec allows them outside
chunks), so a killed process leaves a file whose channels are known.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Sequence
from typing import IO, Any

import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

MAGIC = b"\x89MCAP0\r\n"
_MESSAGE = struct.Struct("<BQHIQQ")  # opcode, record length, channel, sequence, log, publish
_MESSAGE_FIXED = 2 + 4 + 8 + 8


class McapWriter:
    def __init__(self, stream: IO[bytes], *, chunk_size: int = 1024 * 1024):
        self._out = stream
        self._chunk_size = chunk_size
        self._builder = RecordBuilder()
        self._zstd = zstandard.ZstdCompressor()
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._chunk_indexes: list[ChunkIndex] = []
        self._attachment_indexes: list[AttachmentIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._counts: dict[int, int] = {}
        self._message_count = 0
        self._start_ns = 0
        self._end_ns = 0
        self._offset = 0
        self._chunk = bytearray()
        self._chunk_index: dict[int, list[tuple[int, int]]] = {}
        self._chunk_start_ns = 0
        self._chunk_end_ns = 0

    _LOCAL = ("_out", "_builder", "_zstd")
    """What stays with the process (the stream, the record builder, the compressor)."""

    def state(self) -> dict[str, Any]:
        """Everything another process needs to go on writing this file (``resumed``), taken
        between chunks (after ``flush``)."""
        if self._chunk:
            raise ValueError("flush the chunk before handing the writer over")
        return {k: v for k, v in vars(self).items() if k not in self._LOCAL}

    @classmethod
    def resumed(cls, stream: IO[bytes], state: dict[str, Any]) -> McapWriter:
        """Go on writing a file another process started, at its end (``stream``)."""
        self = cls(stream, chunk_size=state["_chunk_size"])
        vars(self).update(state)
        return self

    # --- low level ---------------------------------------------------------------------------

    def _emit(self, data: bytes) -> None:
        self._out.write(data)
        self._offset += len(data)

    def _emit_builder(self) -> int:
        data: bytes = self._builder.end()  # type: ignore[no-untyped-call]
        self._emit(data)
        return len(data)

    # --- records -----------------------------------------------------------------------------

    def start(self, profile: str = "", library: str = "") -> None:
        self._emit(MAGIC)
        Header(profile=profile, library=library).write(self._builder)
        self._emit_builder()

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=data)
        self._schemas.append(schema)
        schema.write(self._builder)
        self._emit_builder()
        return schema.id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int) -> int:
        channel = Channel(
            id=len(self._channels) + 1,
            topic=topic,
            message_encoding=message_encoding,
            schema_id=schema_id,
            metadata={},
        )
        self._channels.append(channel)
        self._counts[channel.id] = 0
        channel.write(self._builder)
        self._emit_builder()
        return channel.id

    def add_message(
        self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int = 0
    ) -> None:
        chunk = self._chunk
        if not chunk:
            self._chunk_start_ns = self._chunk_end_ns = log_time
        elif log_time < self._chunk_start_ns:
            self._chunk_start_ns = log_time
        elif log_time > self._chunk_end_ns:
            self._chunk_end_ns = log_time
        index = self._chunk_index.get(channel_id)
        if index is None:
            index = self._chunk_index[channel_id] = []
        index.append((log_time, len(chunk)))
        chunk += _MESSAGE.pack(
            Opcode.MESSAGE, _MESSAGE_FIXED + len(data), channel_id, sequence, log_time, publish_time
        )
        chunk += data
        self._counts[channel_id] += 1
        self._message_count += 1
        if len(chunk) > self._chunk_size:
            self.flush_chunk()

    def flush_chunk(self) -> None:
        """Close the chunk in progress (if any) and write it with its message indexes."""
        raw = bytes(self._chunk)
        if not raw:
            return
        compressed = self._zstd.compress(raw)
        chunk_start = self._offset
        Chunk(
            compression="zstd",
            data=compressed,
            message_start_time=self._chunk_start_ns,
            message_end_time=self._chunk_end_ns,
            uncompressed_crc=zlib.crc32(raw),
            uncompressed_size=len(raw),
        ).write(self._builder)
        chunk_length = self._emit_builder()
        index_start = self._offset
        offsets = {}
        for channel_id, records in self._chunk_index.items():
            offsets[channel_id] = index_start + self._builder.count
            MessageIndex(channel_id=channel_id, records=records).write(self._builder)
        index_length = self._emit_builder()
        self._chunk_indexes.append(
            ChunkIndex(
                message_start_time=self._chunk_start_ns,
                message_end_time=self._chunk_end_ns,
                chunk_start_offset=chunk_start,
                chunk_length=chunk_length,
                message_index_offsets=offsets,
                message_index_length=index_length,
                compression="zstd",
                compressed_size=len(compressed),
                uncompressed_size=len(raw),
            )
        )
        if not self._start_ns or self._chunk_start_ns < self._start_ns:
            self._start_ns = self._chunk_start_ns
        self._end_ns = max(self._end_ns, self._chunk_end_ns)
        self._chunk = bytearray()
        self._chunk_index = {}

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        offset = self._offset
        Metadata(name=name, metadata=data).write(self._builder)
        length = self._emit_builder()
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=length, name=name))

    def add_attachment(
        self, create_time: int, log_time: int, name: str, media_type: str, data: bytes
    ) -> None:
        offset = self._offset
        Attachment(
            create_time=create_time, log_time=log_time, name=name, media_type=media_type, data=data
        ).write(self._builder)
        length = self._emit_builder()
        self._attachment_indexes.append(
            AttachmentIndex(
                offset=offset,
                length=length,
                create_time=create_time,
                log_time=log_time,
                data_size=len(data),
                name=name,
                media_type=media_type,
            )
        )

    def flush(self) -> None:
        """Close the chunk in progress and push everything to the file."""
        self.flush_chunk()
        self._out.flush()

    def finish(self) -> None:
        """Write the summary and footer (the file is then complete and indexed)."""
        self.flush_chunk()
        DataEnd(data_section_crc=0).write(self._builder)
        self._emit_builder()
        summary_start = self._offset
        b = self._builder
        groups: list[SummaryOffset] = []

        def group(opcode: int, records: Sequence[Any]) -> None:
            if not records:
                return
            start = b.count
            for record in records:
                record.write(b)
            groups.append(SummaryOffset(opcode, summary_start + start, b.count - start))

        group(Opcode.SCHEMA, self._schemas)
        group(Opcode.CHANNEL, self._channels)
        stats = Statistics(
            message_count=self._message_count,
            schema_count=len(self._schemas),
            channel_count=len(self._channels),
            attachment_count=len(self._attachment_indexes),
            metadata_count=len(self._metadata_indexes),
            chunk_count=len(self._chunk_indexes),
            message_start_time=self._start_ns,
            message_end_time=self._end_ns,
            channel_message_counts=dict(self._counts),
        )
        group(Opcode.STATISTICS, [stats])
        group(Opcode.CHUNK_INDEX, self._chunk_indexes)
        group(Opcode.ATTACHMENT_INDEX, self._attachment_indexes)
        group(Opcode.METADATA_INDEX, self._metadata_indexes)
        offsets_start = summary_start + b.count
        for offset in groups:
            offset.write(b)
        summary: bytes = b.end()  # type: ignore[no-untyped-call]
        crc = zlib.crc32(summary)
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, offsets_start), crc)
        self._emit(summary)
        Footer(
            summary_start=summary_start, summary_offset_start=offsets_start, summary_crc=crc
        ).write(self._builder)
        self._emit_builder()
        self._emit(MAGIC)
        self._out.flush()
