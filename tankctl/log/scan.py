"""One pass over an MCAP file that survives damage: the records of every good chunk.

Every log command (analyze, compare, plot, replay, identify, ``log recover``) reads
through here. It walks the top-level records itself (the ``mcap`` package's record
classes parse each one), so that:

- a chunk whose CRC does not match, whose compression is broken or whose records
  do not parse is skipped and counted, and reading goes on with the next record;
- a record whose length field is damaged is skipped by looking for the next chunk
  (its ``zstd`` compression string is a fixed pattern 37 bytes into the record);
- no chunk inflates past ``MAX_CHUNK_BYTES`` (a 36 KB file that declares or
  inflates to 1 GiB is refused before or while decompressing), no record is read
  past ``MAX_RECORD_BYTES``, and all chunks together past ``MAX_TOTAL_BYTES``;
- the end tells a finished file (footer and closing magic) from one whose writer
  stopped mid-write: a finished file with a bad chunk is *damaged*, not killed;
- a file whose start is zeros (truncated, ``: > run.mcap``, while its writer went on
  writing at its offset: the hole reads as zeros) is *headless*: its header, schemas,
  channels, metadata and attachment are gone, and reading starts at the first chunk
  after the hole. Readers then use tankctl's fixed channel layout
  (``log.schema.LOG_CHANNELS``) for the messages.
"""

from __future__ import annotations

import io
import os
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import IO, Any

MAGIC = b"\x89MCAP0\r\n"
MAX_CHUNK_BYTES = 64 << 20
"""Largest chunk once decompressed (tankctl writes ≤ ~1 MiB)."""
MAX_RECORD_BYTES = 64 << 20
"""Largest record read from the file (chunk, attachment, metadata)."""
MAX_TOTAL_BYTES = 8 << 30
"""All chunks of one file, decompressed (streamed, not kept: ~20 M samples)."""

_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 1, 2, 3, 4, 5, 6
_OP_ATTACHMENT, _OP_METADATA, _OP_DATA_END = 9, 12, 15
_MAX_OPCODE = 15
_CHUNK_FIXED = struct.Struct("<QQQI")  # start, end, uncompressed size, uncompressed crc
_RECORD = struct.Struct("<BQ")
_MESSAGE = struct.Struct("<HIQQ")
_ZSTD_MARK = b"\x04\x00\x00\x00zstd"
_MARK_AT = 1 + 8 + _CHUNK_FIXED.size  # opcode, length, fixed chunk fields


class NotMcap(ValueError):
    """The file does not start with the MCAP magic."""


@dataclass
class Damage:
    """What a scan skipped, and how the file ended."""

    size_bytes: int = 0
    chunks: int = 0
    """Good chunks read."""
    bad_chunks: int = 0
    bad_records: int = 0
    """Other records (outside chunks) that did not parse."""
    skipped_bytes: int = 0
    problems: list[str] = field(default_factory=list)
    """The first few problems, one short line each."""
    finished: bool = False
    """The file ends with a footer and the closing magic (its writer finished it)."""
    tail: str | None = None
    """Why reading stopped before the footer (an incomplete last record), or None."""
    good_bytes: int = 0
    """End of the last record read whole."""
    headless: bool = False
    """The file's start is zeros (truncated while written): read from the first chunk."""

    @property
    def damaged(self) -> bool:
        return bool(self.bad_chunks or self.bad_records or self.headless)

    def note(self, problem: str) -> None:
        if len(self.problems) < 5:
            self.problems.append(problem)

    def describe(self) -> str:
        """One clause: 'damaged: 1 chunk skipped (CRC mismatch at byte 1234)', or ''."""
        parts = []
        if self.headless:
            parts.append(
                "its start is missing (the file was truncated while it was written; "
                "`tankctl log recover` rescues the chunks after it)"
            )
        if self.bad_chunks:
            parts.append(f"{self.bad_chunks} damaged chunk{'s' * (self.bad_chunks != 1)} skipped")
        if self.bad_records:
            parts.append(f"{self.bad_records} damaged record(s) skipped")
        if not parts:
            return ""
        first = f" ({self.problems[0]})" if self.problems else ""
        state = "a finished file, damaged later" if self.finished else "an unfinished file"
        return f"{state}: {', '.join(parts)}{first}"


def _finished(f: IO[bytes], size: int) -> bool:
    """Footer (opcode 2, length 20) right before the closing magic."""
    if size < 2 * len(MAGIC) + 29:
        return False
    f.seek(size - len(MAGIC) - 29)
    tail = f.read(29 + len(MAGIC))
    return tail.endswith(MAGIC) and tail[0] == _OP_FOOTER and tail[1:9] == struct.pack("<Q", 20)


def _resync(f: IO[bytes], start: int, size: int) -> int | None:
    """Offset of the next plausible chunk record after ``start``, or None."""
    window = 1 << 20
    pos = start
    while pos < size:
        f.seek(pos)
        data = f.read(window + len(_ZSTD_MARK))
        i = data.find(_ZSTD_MARK)
        while i >= 0:
            candidate = pos + i - _MARK_AT
            if candidate > start - 1 and candidate + 9 <= size:
                f.seek(candidate)
                head = f.read(9)
                opcode, length = _RECORD.unpack(head)
                if opcode == _OP_CHUNK and candidate + 9 + length <= size:
                    return candidate
            i = data.find(_ZSTD_MARK, i + 1)
        pos += window
    return None


def _zstd_bounded(data: bytes, size: int) -> bytes:
    """zstd, never producing more than ``size`` bytes (+1 to see that it wanted more)."""
    import zstandard

    reader = zstandard.ZstdDecompressor().stream_reader(io.BytesIO(data))
    raw = reader.read(size + 1)
    if len(raw) != size:
        raise ValueError(f"decompresses to {len(raw)} bytes, not the declared {size}")
    return bytes(raw)


def _chunk_records(body: bytes) -> list[Any]:
    """The records inside one chunk body; raises on any damage (the chunk is skipped)."""
    from mcap.data_stream import ReadDataStream
    from mcap.records import Channel, Message, Schema

    _, _, usize, crc = _CHUNK_FIXED.unpack_from(body, 0)
    at = _CHUNK_FIXED.size
    (clen,) = struct.unpack_from("<I", body, at)
    if clen > 16:
        raise ValueError("bad compression name")
    compression = body[at + 4 : at + 4 + clen].decode("ascii")
    at += 4 + clen
    (dlen,) = struct.unpack_from("<Q", body, at)
    at += 8
    if at + dlen > len(body):
        raise ValueError("records run past the chunk")
    if usize > MAX_CHUNK_BYTES:
        raise ValueError(f"declares {usize} bytes uncompressed (limit {MAX_CHUNK_BYTES})")
    data = body[at : at + dlen]
    if compression == "zstd":
        raw = _zstd_bounded(data, usize)
    elif compression == "":
        raw = data
    else:  # lz4 is legal MCAP, but tankctl never writes it
        raise ValueError(f"unsupported compression {compression!r}")
    if crc and zlib.crc32(raw) != crc:
        raise ValueError("CRC mismatch")
    out: list[Any] = []
    pos, n = 0, len(raw)
    while pos < n:
        opcode, length = _RECORD.unpack_from(raw, pos)
        pos += 9
        if pos + length > n:
            raise ValueError("a record runs past the end of its chunk")
        if opcode == _OP_MESSAGE:
            channel_id, sequence, log_time, publish_time = _MESSAGE.unpack_from(raw, pos)
            payload = raw[pos + _MESSAGE.size : pos + length]
            out.append(Message(channel_id, log_time, payload, publish_time, sequence))
        elif opcode in (_OP_SCHEMA, _OP_CHANNEL):
            stream = ReadDataStream(io.BytesIO(raw[pos : pos + length]))
            out.append((Schema if opcode == _OP_SCHEMA else Channel).read(stream))
        pos += length
    return out


def _record(opcode: int, body: bytes) -> Any:
    from mcap.data_stream import ReadDataStream
    from mcap.records import (
        Attachment,
        Channel,
        DataEnd,
        Footer,
        Header,
        Metadata,
        Schema,
    )

    classes: dict[int, Any] = {
        _OP_HEADER: Header,
        _OP_FOOTER: Footer,
        _OP_SCHEMA: Schema,
        _OP_CHANNEL: Channel,
        _OP_ATTACHMENT: Attachment,
        _OP_METADATA: Metadata,
        _OP_DATA_END: DataEnd,
    }
    cls = classes.get(opcode)
    if cls is None:
        return None  # indexes, statistics, summary offsets: rebuilt by writers, not needed
    return cls.read(ReadDataStream(io.BytesIO(body)))


def scan(f: IO[bytes], damage: Damage, start: int | None = None) -> Iterator[Any]:
    """Every readable record of ``f`` in file order (chunks opened into their records);
    fills ``damage``. Raises ``NotMcap`` if the file is not an MCAP file at all.

    ``start``: resume at this offset, the ``damage.good_bytes`` of an earlier scan of the
    same file (a log read as it grows, ``tankctl.log.tail``): an incomplete last record
    is left for the next scan, which finds it whole."""
    f.seek(0, os.SEEK_END)
    size = damage.size_bytes = f.tell()
    f.seek(0)
    magic = f.read(len(MAGIC))
    pos = len(MAGIC)
    if magic != MAGIC:
        nxt = _resync(f, 0, size) if len(magic) == len(MAGIC) and not magic.strip(b"\0") else None
        if nxt is None:
            raise NotMcap("not an MCAP file")
        damage.headless = True
        damage.skipped_bytes += nxt
        damage.note(f"the first {nxt} bytes are zeros")
        pos = nxt
    damage.finished = _finished(f, size)
    pos = damage.good_bytes = pos if start is None else max(start, pos)
    total = 0
    while pos < size:
        f.seek(pos)
        head = f.read(9)
        if len(head) < 9:
            damage.tail = f"the last {size - pos} bytes are an incomplete record"
            return
        opcode, length = _RECORD.unpack(head)
        end = pos + 9 + length
        plausible = 0 < opcode <= _MAX_OPCODE and length <= MAX_RECORD_BYTES
        if plausible and end > size and _resync(f, pos + 1, size) is None:
            # the writer stopped inside this record (a killed file's usual end)
            damage.tail = f"the last {size - pos} bytes are an incomplete record"
            return
        if not plausible or end > size:
            nxt = _resync(f, pos + 1, size)
            damage.bad_records += 1
            damage.note(f"unreadable record at byte {pos}")
            if nxt is None:
                damage.skipped_bytes += size - pos
                return
            damage.skipped_bytes += nxt - pos
            pos = nxt
            continue
        body = f.read(length)
        if opcode == _OP_CHUNK:
            try:
                records = _chunk_records(body)
                total += _CHUNK_FIXED.unpack_from(body, 0)[2]
                if total > MAX_TOTAL_BYTES:
                    damage.note(f"more than {MAX_TOTAL_BYTES} bytes of chunks: the rest not read")
                    damage.bad_chunks += 1
                    return
            except Exception as exc:  # any damage inside a chunk: skip it, go on
                damage.bad_chunks += 1
                damage.skipped_bytes += 9 + length
                damage.note(f"chunk at byte {pos}: {str(exc)[:80] or type(exc).__name__}")
                pos = end
                continue
            damage.chunks += 1
            pos = damage.good_bytes = end
            yield from records
            continue
        try:
            record = _record(opcode, body)
        except Exception as exc:
            damage.bad_records += 1
            damage.skipped_bytes += 9 + length
            damage.note(f"record at byte {pos}: {str(exc)[:80] or type(exc).__name__}")
            pos = end
            continue
        pos = damage.good_bytes = end
        if record is not None:
            yield record
        if opcode == _OP_FOOTER:
            return
    if not damage.finished:
        damage.tail = "the file ends without a summary (the writer did not finish)"
