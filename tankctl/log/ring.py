"""Shared-memory rings between the loop and its log writer process.

The design: docs/performance-process-model.md.

One shared mapping holds a header, a ring of fixed-size sample records and a
ring of fixed-size event records. There is one producer (the loop) and one
consumer (the writer); nothing is locked, nothing is woken: the producer stores
a record and then its count, the consumer reads up to the count it sees and
then stores how far it read. A full ring refuses the record (the caller drops
and counts it), so the producer never overwrites a record not yet read.

The sample record's layout is generated from ``log.schema.Sample`` (field order,
types): a schema change flows through. The record holds numbers only, so the
loop's store is one precompiled ``struct.pack_into``: float and ``float | None``
are float64 (None is stored as NaN, which the message encoder leaves out, as it
does NaN), int int64, bool one byte, and a str is an int64 code into a text
table in the header (modes, law names, reading status: a handful of distinct
values a run, each written to the table once, the first time the loop uses it,
before the record that refers to it).

Every record starts and ends with its sequence number (1-based). A reader
accepts a copy only when both equal the number it expects, so a record being
rewritten while it is copied (a reader of the newest sample racing the loop, or
a count seen before its record) is refused, never returned half old, half new.
This relies on stores reaching the other process in program order: true on
x86-64 (TSO); on weakly ordered CPUs the check still refuses most, not all,
torn copies (documented there).
"""

from __future__ import annotations

import mmap
import struct
import types
import typing
from collections.abc import Callable, Sequence
from typing import Any, get_args, get_type_hints

import msgspec

from tankctl.core.sharedmem import SharedBlock
from tankctl.log.schema import SAMPLE_FIELDS, Event, Sample

MAGIC = b"TKRING03"
TEXT_SLOTS = 64
"""Distinct str values the samples of one run may use (modes, laws, statuses: ~15)."""
TEXT_BYTES = 248
"""Longest str value of a sample, UTF-8 (a user law's MODULE:CLASS name)."""
EVENT_BYTES = 2048
"""One event record (its JSON text, truncated details beyond that)."""

_PAYLOAD_HEAD = struct.Struct("<q")
_HEADER = struct.Struct("<8sIII")  # magic, sample capacity, event capacity, record size
_I64 = struct.Struct("<q")
_SEQ = struct.Struct("<q")
_EVENT_HEAD = struct.Struct("<qqI")  # seq, samples stored before it, payload length

# Header counters (int64 each), after _HEADER.
_FIELDS = (
    "sample_w",  # records written (producer)
    "sample_r",  # records read (consumer)
    "sample_dropped",  # refused because the ring was full (producer)
    "event_w",
    "event_r",
    "event_dropped",
    "state",  # WriterState (writer)
    "closing",  # 1: the loop stored its last record (loop)
    "writer_beat",  # drains done (writer): it is alive
    "wall0_ns",  # log_time of k = 0 (loop)
    "phase_origin_ns",  # the loop's start, perf_counter_ns axis (loop)
    "phase_period_ns",
    "stats_seq",  # the latest /tank/stats JSON below (writer; odd while rewritten)
    "stats_len",
    "failure_len",
    "command_w",  # operator commands stored (writer process: the console's keys)
    "command_r",  # commands taken (loop)
    "command2_w",  # operator commands stored (command reader process: the command file)
    "command2_r",
    "texts",  # entries in the text table (loop)
    "op_setpoint_pct",  # the operator state, float bits (loop: RingPublisher.share)
    "op_manual_u_v",
    "op_alarms",  # active level alarms, one bit each (writerprocess.ALARM_NAMES)
    "reader_beat",  # polls done (command reader process): it is alive
)
_AT = {name: _HEADER.size + 8 * i for i, name in enumerate(_FIELDS)}
_FAILURE_AT = _HEADER.size + 8 * len(_FIELDS)
_W_AT, _STATE_AT = _AT["sample_w"], _AT["state"]
_unpack_i64 = _I64.unpack_from
FAILURE_BYTES = 512
_STATS_AT = _FAILURE_AT + FAILURE_BYTES
STATS_BYTES = 2048
_COMMANDS_AT = _STATS_AT + STATS_BYTES
COMMAND_SLOTS = 32
COMMAND_BYTES = 256
"""One operator command (JSON of kind, value, source): a command ring, producer → loop."""
KEYS, FILE = 0, 1
"""The two command rings, one producer each: the console's keys (the writer process) and
the command file (its own reader process, so a stalled writer never holds a command up)."""
_COMMAND_RINGS = ((_AT["command_w"], _AT["command_r"]), (_AT["command2_w"], _AT["command2_r"]))
_COMMAND_HEAD = struct.Struct("<qI")  # seq, payload length
_TEXTS_AT = _COMMANDS_AT + len(_COMMAND_RINGS) * COMMAND_SLOTS * COMMAND_BYTES
_TEXT_SLOT = 8 + TEXT_BYTES  # int64 length, then the UTF-8 bytes
_HEADER_BYTES = _TEXTS_AT + TEXT_SLOTS * _TEXT_SLOT


class WriterState:
    STARTING = 0
    RUNNING = 1
    DONE = 3
    """The writer finished the file."""
    LEFT = 4
    """The loop died: the writer drained and flushed everything, the file is unfinished."""
    FAILED = 5
    """The writer could not write; the message is in the failure area."""


def _code(tp: Any) -> tuple[str, bool]:
    """struct code of a Sample field type, and whether it is a str."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        inner = [a for a in get_args(tp) if a is not type(None)]
        if len(inner) == 1 and inner[0] is float:
            return "d", False
        raise TypeError(f"no ring layout for {tp}")
    if tp is float:
        return "d", False
    if tp is bool:
        return "?", False
    if tp is int:
        return "q", False
    if tp is str:
        return "q", True  # a code into the text table
    raise TypeError(f"no ring layout for {tp}")


class SampleLayout:
    """The record layout of one sample, generated from ``Sample``'s fields."""

    def __init__(self, cls: type[msgspec.Struct] = Sample) -> None:
        hints = get_type_hints(cls)
        fields: Sequence[str] = cls.__struct_fields__
        codes = [_code(hints[name]) for name in fields]
        self.fields = tuple(fields)
        self.str_index = tuple(i for i, (_, is_str) in enumerate(codes) if is_str)
        self.optional_index = tuple(
            i for i, (code, is_str) in enumerate(codes) if code == "d" and not is_str
        )
        self.struct = struct.Struct("<q" + "".join(c for c, _ in codes) + "q")
        self.size = self.struct.size
        self.pack = _make_packer(self)
        """``pack(buf, offset, seq, item, enc)``: one record into ``buf``."""


class _TextCodes(dict[str, int]):
    """str → its code, the producer's side of the text table: a value seen for the first
    time is written to the table (then the count), before any record refers to it."""

    def __init__(self, buf: mmap.mmap | bytearray) -> None:
        super().__init__()
        self._buf = buf

    def __missing__(self, key: str) -> int:
        data = str.encode(key)  # a StrEnum's value, not its repr
        if len(data) > TEXT_BYTES:
            raise ValueError(f"sample text {key!r} is longer than {TEXT_BYTES} bytes")
        code: int = _I64.unpack_from(self._buf, _AT["texts"])[0]
        if code >= TEXT_SLOTS:
            raise ValueError(f"more than {TEXT_SLOTS} distinct sample texts in one run")
        at = _TEXTS_AT + code * _TEXT_SLOT
        self._buf[at + 8 : at + 8 + len(data)] = data
        _I64.pack_into(self._buf, at, len(data))
        _I64.pack_into(self._buf, _AT["texts"], code + 1)  # after the text: its cue
        self[key] = code
        return code


class _TextValues(dict[int, str]):
    """code → str, any reader's side of the text table (entries never change)."""

    def __init__(self, buf: mmap.mmap | bytearray) -> None:
        super().__init__()
        self._buf = buf

    def __missing__(self, code: int) -> str:
        count: int = _I64.unpack_from(self._buf, _AT["texts"])[0]
        if not 0 <= code < count:
            raise ValueError(f"sample text code {code} not in the table ({count} entries)")
        at = _TEXTS_AT + code * _TEXT_SLOT
        (n,) = _I64.unpack_from(self._buf, at)
        text = bytes(self._buf[at + 8 : at + 8 + n]).decode()
        self[code] = text
        return text


def _make_packer(layout: SampleLayout) -> Callable[..., None]:
    """``pack(buf, offset, seq, item, enc)``: one ``pack_into`` with the str fields
    swapped for their codes (one dict lookup each), generated from the layout (a loop
    over the fields in Python would cost a few µs per sample on the loop thread)."""
    args = [f"item[{i}]" for i in range(len(layout.fields))]
    for i in layout.str_index:
        args[i] = f"enc[item[{i}]]"
    src = (
        "def pack(buf, offset, seq, item, enc):\n"
        f"    pack_into(buf, offset, seq, {', '.join(args)}, seq)\n"
    )
    scope: dict[str, Any] = {"pack_into": layout.struct.pack_into}
    exec(compile(src, "<tankctl.log.ring sample packer>", "exec"), scope)
    pack: Callable[..., None] = scope["pack"]
    return pack


_PUSHER = """
def make(buf, pack_into, pack_i64, unpack_i64, struct_error, enc, without_none,
         capacity, samples_at, size, w_at, r_at, w):
    end = samples_at + capacity * size
    nxt = samples_at + (w % capacity) * size
    room = 0

    def push(item):
        nonlocal w, nxt, room
        if room <= 0:
            # Only when the room seen last time is used up: one header read per lap.
            room = capacity - (w - unpack_i64(buf, r_at)[0])
            if room <= 0:
                return False
        n = w + 1
        try:
            pack_into(buf, nxt, n, {args}, n)
        except struct_error:  # None for a nullable number (the loop passes NaN)
            item = without_none(item)
            pack_into(buf, nxt, n, {args}, n)
        pack_i64(buf, w_at, n)  # after the record: the consumer's cue
        w = n
        room -= 1
        nxt += size
        if nxt >= end:
            nxt = samples_at
        return True

    def pushed():
        return w

    return push, pushed
"""


def _make_pusher(rings: Rings) -> tuple[Callable[[Sequence[Any]], bool], Callable[[], int]]:
    """The producer's ``push`` as one generated closure: its state in closure cells and
    the record packed by one ``pack_into`` with the fields unrolled (no attribute look-up,
    no helper call, no per-field Python loop on the loop thread); and ``pushed``, the
    count of records it stored."""
    layout = rings.layout
    args = [f"item[{i}]" for i in range(len(layout.fields))]
    for i in layout.str_index:
        args[i] = f"enc[item[{i}]]"
    scope: dict[str, Any] = {}
    src = _PUSHER.replace("{args}", ", ".join(args))
    exec(compile(src, "<tankctl.log.ring sample push>", "exec"), scope)
    made: tuple[Callable[[Sequence[Any]], bool], Callable[[], int]] = scope["make"](
        rings.buf,
        layout.struct.pack_into,
        _I64.pack_into,
        _I64.unpack_from,
        struct.error,
        rings._enc,
        rings._without_none,
        rings.capacity,
        rings._samples_at,
        layout.size,
        _W_AT,
        _AT["sample_r"],
        _I64.unpack_from(rings.buf, _W_AT)[0],
    )
    return made


SAMPLE_LAYOUT = SampleLayout()
assert SAMPLE_LAYOUT.fields == SAMPLE_FIELDS


class Rings:
    """The header and both rings in one shared mapping.

    ``shared`` makes them in a named block the processes the loop starts attach to
    (``attach``); ``anonymous`` and ``Rings(buffer)`` map a private buffer (tests)."""

    def __init__(self, buf: mmap.mmap | bytearray, *, layout: SampleLayout = SAMPLE_LAYOUT) -> None:
        magic, cap, ecap, size = _HEADER.unpack_from(buf, 0)
        if magic != MAGIC or size != layout.size:
            raise ValueError("not a tankctl ring, or another sample layout")
        self.buf = buf
        self.layout = layout
        self.capacity = cap
        self.event_capacity = ecap
        self._samples_at = _HEADER_BYTES
        self._events_at = _HEADER_BYTES + cap * layout.size
        self._pack = layout.pack
        self._unpack = layout.struct.unpack_from
        self._enc = _TextCodes(buf)
        self._dec = _TextValues(buf)
        self.push, self._pushed = _make_pusher(self)
        """``push(item)``: store one sample tuple; False (nothing stored) when the ring is
        full. The producer alone writes sample_w, so it keeps its own count."""
        self._ew = self.get("event_w")
        self._command_r = [self.get("command_r"), self.get("command2_r")]
        self.block: SharedBlock | None = None
        """The named shared block holding the rings (``shared``, ``attach``), else None."""

    @staticmethod
    def nbytes(capacity: int, event_capacity: int, layout: SampleLayout = SAMPLE_LAYOUT) -> int:
        return _HEADER_BYTES + capacity * layout.size + event_capacity * EVENT_BYTES

    @classmethod
    def init(
        cls,
        buf: mmap.mmap | bytearray,
        capacity: int,
        event_capacity: int,
        layout: SampleLayout = SAMPLE_LAYOUT,
    ) -> Rings:
        if capacity < 1 or event_capacity < 1:
            raise ValueError("ring capacities must be ≥ 1")
        _HEADER.pack_into(buf, 0, MAGIC, capacity, event_capacity, layout.size)
        return cls(buf, layout=layout)

    @classmethod
    def anonymous(cls, capacity: int, event_capacity: int = 1024) -> Rings:
        """A private mapping (tests, benchmarks): no other process sees it."""
        return cls.init(
            mmap.mmap(-1, cls.nbytes(capacity, event_capacity)), capacity, event_capacity
        )

    @classmethod
    def shared(cls, capacity: int, event_capacity: int, start_bytes: int = 1 << 18) -> Rings:
        """The rings in a named shared block (``core.sharedmem``) that the processes the
        loop starts attach to by ``block.name``; after the rings, room for ``start_bytes``
        of what such a process needs to begin (``put_start``)."""
        size = cls.nbytes(capacity, event_capacity)
        block = SharedBlock.create(size + _PAYLOAD_HEAD.size + start_bytes)
        try:
            rings = cls.init(block.buf, capacity, event_capacity)
        except BaseException:
            block.unlink()
            raise
        rings.block = block
        return rings

    @classmethod
    def attach(cls, name: str, size: int) -> Rings:
        """The rings another process made with ``shared`` (``size``: its ``block.size``)."""
        block = SharedBlock.attach(name, size)
        rings = cls(block.buf)
        rings.block = block
        return rings

    def put_start(self, data: bytes) -> None:
        at = self.nbytes(self.capacity, self.event_capacity)
        room = len(self.buf) - at - _PAYLOAD_HEAD.size
        if len(data) > room:
            raise ValueError(f"start data of {len(data)} bytes, room for {room}")
        self.buf[at + _PAYLOAD_HEAD.size : at + _PAYLOAD_HEAD.size + len(data)] = data
        _PAYLOAD_HEAD.pack_into(self.buf, at, len(data))

    def start_data(self) -> bytes:
        at = self.nbytes(self.capacity, self.event_capacity)
        (n,) = _PAYLOAD_HEAD.unpack_from(self.buf, at)
        return bytes(self.buf[at + _PAYLOAD_HEAD.size : at + _PAYLOAD_HEAD.size + n])

    # --- header ---------------------------------------------------------------------------

    def get(self, name: str) -> int:
        value: int = _I64.unpack_from(self.buf, _AT[name])[0]
        return value

    def set(self, name: str, value: int) -> None:
        _I64.pack_into(self.buf, _AT[name], value)

    def fail(self, message: str) -> None:
        data = message.encode()[:FAILURE_BYTES]
        self.buf[_FAILURE_AT : _FAILURE_AT + len(data)] = data
        self.set("failure_len", len(data))
        self.set("state", WriterState.FAILED)

    def failure(self) -> str | None:
        if self.get("state") != WriterState.FAILED:
            return None
        n = self.get("failure_len")
        return bytes(self.buf[_FAILURE_AT : _FAILURE_AT + n]).decode(errors="replace")

    def put_stats(self, data: bytes) -> None:
        """The latest /tank/stats (writer side), for the loop process's status views."""
        data = data[:STATS_BYTES]
        seq = self.get("stats_seq")
        self.set("stats_seq", seq + 1)  # odd: being rewritten
        self.buf[_STATS_AT : _STATS_AT + len(data)] = data
        self.set("stats_len", len(data))
        self.set("stats_seq", seq + 2)

    def latest_stats(self) -> bytes | None:
        for _ in range(3):
            seq = self.get("stats_seq")
            if seq == 0:
                return None
            if seq % 2:
                continue
            n = self.get("stats_len")
            data = bytes(self.buf[_STATS_AT : _STATS_AT + n])
            if self.get("stats_seq") == seq:
                return data
        return None

    # --- samples: producer ------------------------------------------------------------------

    def writer_failed(self) -> bool:
        """The writer stored FAILED (the loop asks every cycle: one 8-byte read)."""
        state: int = _unpack_i64(self.buf, _STATE_AT)[0]
        return state == WriterState.FAILED

    def _without_none(self, item: Sequence[Any]) -> tuple[Any, ...]:
        """A producer that passes None for a nullable number (the loop passes NaN)."""
        out = list(item)
        for i in self.layout.optional_index:
            if out[i] is None:
                out[i] = float("nan")
        return tuple(out)

    # --- samples: consumer and readers ------------------------------------------------------

    def _read(self, n: int) -> tuple[Any, ...] | None:
        """Record number n (1-based) as a sample tuple, or None if that slot does not
        hold exactly record n (not written yet, overwritten, or being rewritten)."""
        offset = self._samples_at + ((n - 1) % self.capacity) * self.layout.size
        raw = self._unpack(self.buf, offset)
        if raw[0] != n or raw[-1] != n:
            return None
        values = list(raw[1:-1])
        dec = self._dec
        for i in self.layout.str_index:
            values[i] = dec[values[i]]
        return tuple(values)

    def drain(self, limit: int | None = None) -> list[tuple[Any, ...]]:
        """Every sample written and not yet read (the consumer); marks them read."""
        r, w = self.get("sample_r"), self.get("sample_w")
        if limit is not None:
            w = min(w, r + limit)
        out = []
        for n in range(r + 1, w + 1):
            item = self._read(n)
            if item is None:
                break  # its count arrived before its bytes: next time
            out.append(item)
        self.set("sample_r", r + len(out))
        return out

    def depth(self) -> int:
        return self.get("sample_w") - self.get("sample_r")

    def latest(self) -> tuple[Any, ...] | None:
        """The newest sample (any reader, any process), never a torn one."""
        for _ in range(4):
            w = self.get("sample_w")
            if w == 0:
                return None
            item = self._read(w)
            if item is not None:
                return item
        return None

    # --- events -----------------------------------------------------------------------------

    def push_event(self, event: Event, encoder: msgspec.json.Encoder) -> bool:
        """Store one event, after the samples stored so far; False when the ring is full."""
        w = self._ew
        if w - self.get("event_r") >= self.event_capacity:
            return False
        payload = encoder.encode(event)
        room = EVENT_BYTES - _EVENT_HEAD.size - _SEQ.size
        if len(payload) > room:
            short = Event(
                event.t_s,
                event.kind,
                event.message[:512],
                {"truncated": f"details of {len(payload)} bytes left out (event ring)"},
            )
            payload = encoder.encode(short)[:room]
        n = w + 1
        offset = self._events_at + (w % self.event_capacity) * EVENT_BYTES
        _EVENT_HEAD.pack_into(self.buf, offset, n, self._pushed(), len(payload))
        start = offset + _EVENT_HEAD.size
        self.buf[start : start + len(payload)] = payload
        _SEQ.pack_into(self.buf, offset + EVENT_BYTES - _SEQ.size, n)
        _I64.pack_into(self.buf, _AT["event_w"], n)
        self._ew = n
        return True

    def drain_events(self) -> list[tuple[int, Event]]:
        """(samples stored before it, event) for every event not yet read (the consumer)."""
        r, w = self.get("event_r"), self.get("event_w")
        out = []
        for n in range(r + 1, w + 1):
            offset = self._events_at + ((n - 1) % self.event_capacity) * EVENT_BYTES
            seq, after, length = _EVENT_HEAD.unpack_from(self.buf, offset)
            (tail,) = _SEQ.unpack_from(self.buf, offset + EVENT_BYTES - _SEQ.size)
            if seq != n or tail != n:
                break
            start = offset + _EVENT_HEAD.size
            data = bytes(self.buf[start : start + length])
            out.append((after, msgspec.json.decode(data, type=Event)))
        self.set("event_r", r + len(out))
        return out

    # --- operator commands: the writer (keys) and the command reader (file) → the loop -----

    def push_command(self, data: bytes, ring: int = KEYS) -> bool:
        """Store one command's JSON (producer: the writer process for ``KEYS``, the command
        reader for ``FILE``); False when that ring is full or the text too long."""
        w_at, r_at = _COMMAND_RINGS[ring]
        w: int = _unpack_i64(self.buf, w_at)[0]
        room = COMMAND_BYTES - _COMMAND_HEAD.size - _SEQ.size
        if len(data) > room or w - _unpack_i64(self.buf, r_at)[0] >= COMMAND_SLOTS:
            return False
        n = w + 1
        base = _COMMANDS_AT + ring * COMMAND_SLOTS * COMMAND_BYTES
        offset = base + (w % COMMAND_SLOTS) * COMMAND_BYTES
        _COMMAND_HEAD.pack_into(self.buf, offset, n, len(data))
        start = offset + _COMMAND_HEAD.size
        self.buf[start : start + len(data)] = data
        _SEQ.pack_into(self.buf, offset + COMMAND_BYTES - _SEQ.size, n)
        _I64.pack_into(self.buf, w_at, n)
        return True

    def commands_waiting(self) -> bool:
        """Whether a command is waiting (the loop asks every cycle: two 8-byte reads)."""
        buf, taken = self.buf, self._command_r
        keys: int = _unpack_i64(buf, _COMMAND_RINGS[0][0])[0]
        file: int = _unpack_i64(buf, _COMMAND_RINGS[1][0])[0]
        return keys != taken[0] or file != taken[1]

    def drain_commands(self, limit: int | None = None) -> list[bytes]:
        """The commands stored and not yet taken, at most ``limit`` (consumer: the loop);
        the command file's ring first (a ``stop`` there must not wait behind keys)."""
        out: list[bytes] = []
        for ring in (FILE, KEYS):
            room = None if limit is None else limit - len(out)
            if room == 0:
                break
            out.extend(self._drain_ring(ring, room))
        return out

    def _drain_ring(self, ring: int, limit: int | None) -> list[bytes]:
        w_at, r_at = _COMMAND_RINGS[ring]
        r, w = self._command_r[ring], self.get_at(w_at)
        if limit is not None:
            w = min(w, r + limit)
        base = _COMMANDS_AT + ring * COMMAND_SLOTS * COMMAND_BYTES
        out = []
        for n in range(r + 1, w + 1):
            offset = base + ((n - 1) % COMMAND_SLOTS) * COMMAND_BYTES
            seq, length = _COMMAND_HEAD.unpack_from(self.buf, offset)
            (tail,) = _SEQ.unpack_from(self.buf, offset + COMMAND_BYTES - _SEQ.size)
            if seq != n or tail != n:
                break
            start = offset + _COMMAND_HEAD.size
            out.append(bytes(self.buf[start : start + length]))
        self._command_r[ring] = r + len(out)
        _I64.pack_into(self.buf, r_at, self._command_r[ring])
        return out

    def get_at(self, at: int) -> int:
        value: int = _unpack_i64(self.buf, at)[0]
        return value
