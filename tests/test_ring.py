"""The shared-memory rings between the loop and its log writer (tankctl.log.ring): the
record layout follows log.schema.Sample, a full ring drops, wraparound keeps order, and a
record being rewritten is never returned half old, half new."""

from __future__ import annotations

import functools
import math
from collections import deque
from typing import Any

import msgspec
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tankctl.log.ring import EVENT_BYTES, SAMPLE_LAYOUT, Rings, SampleLayout, WriterState
from tankctl.log.schema import SAMPLE_FIELDS, SAMPLE_INDEX, Event, Sample

ENC = msgspec.json.Encoder()


@functools.cache
def sample(k: int, mode: str = "AUTO") -> tuple[Any, ...]:
    """A sample tuple with every field set from k (types as the loop builds them)."""
    values: list[Any] = []
    hints = msgspec.structs.fields(Sample)
    for f in hints:
        if f.type is int:
            values.append(k)
        elif f.type is str:
            values.append(mode if f.name == "mode" else f"{f.name[:4]}{k % 7}")
        else:
            values.append(k + 0.25)
    return tuple(values)


def rings(capacity: int, events: int = 4) -> Rings:
    return Rings.init(bytearray(Rings.nbytes(capacity, events)), capacity, events)


def same(a: tuple[Any, ...], b: tuple[Any, ...]) -> bool:
    return all(
        (isinstance(x, float) and math.isnan(x) and math.isnan(y)) or x == y
        for x, y in zip(a, b, strict=True)
    )


def test_the_record_layout_is_generated_from_the_sample_schema() -> None:
    assert SAMPLE_LAYOUT.fields == SAMPLE_FIELDS
    # q seq + one number per field + q seq: str fields are codes, no bytes at all
    assert len(SAMPLE_LAYOUT.struct.unpack(bytes(SAMPLE_LAYOUT.size))) == len(SAMPLE_FIELDS) + 2
    assert "s" not in SAMPLE_LAYOUT.struct.format
    assert {SAMPLE_FIELDS[i] for i in SAMPLE_LAYOUT.str_index} == {"mode", "controller", "status"}

    class Wider(msgspec.Struct):  # a schema change: a validity flag, another nullable number
        t_s: float
        level_valid: bool
        extra: float | None
        mode: str

    wider = SampleLayout(Wider)
    assert wider.fields == ("t_s", "level_valid", "extra", "mode")
    r = Rings.init(bytearray(Rings.nbytes(2, 1, wider)), 2, 1, wider)
    assert r.push((1.5, True, None, "AUTO"))  # None for a nullable number is stored as NaN
    (got,) = r.drain()
    assert got[:2] == (1.5, True) and math.isnan(got[2]) and got[3] == "AUTO"

    class Unsupported(msgspec.Struct):
        details: dict[str, Any]

    with pytest.raises(TypeError, match="no ring layout"):
        SampleLayout(Unsupported)


def test_a_sample_round_trips_with_nan_and_enum_text() -> None:
    from tankctl.runtime.loop import Mode

    r = rings(4)
    item = list(sample(3))
    item[SAMPLE_INDEX["level_pct"]] = math.nan
    item[SAMPLE_INDEX["mode"]] = Mode.MANUAL  # the loop passes its StrEnum
    assert r.push(tuple(item))
    (got,) = r.drain()
    assert same(got, tuple(item)) and type(got[SAMPLE_INDEX["mode"]]) is str
    assert r.latest() == got or same(r.latest() or (), got)


def test_text_goes_through_the_table_once_and_long_text_is_refused_not_cut() -> None:
    from tankctl.log.ring import TEXT_BYTES, TEXT_SLOTS

    r = rings(4)
    law = "my_lab.laws.adaptive:SuperTwistingWithObserver"  # a user law, 46 bytes
    assert r.push((*sample(1)[: SAMPLE_INDEX["controller"]], law, *sample(1)[12:]))
    assert r.push(sample(1))
    texts = r.get("texts")
    assert r.push(sample(1))  # the same texts again: nothing added to the table
    assert r.get("texts") == texts
    got = r.drain()
    assert got[0][SAMPLE_INDEX["controller"]] == law and same(got[1], sample(1))
    # a reader in another process has its own cache: it reads the table
    assert same(Rings(r.buf).latest() or (), sample(1))
    with pytest.raises(ValueError, match="longer than"):
        r.push(sample(1, mode="X" * (TEXT_BYTES + 1)))
    for i in range(TEXT_SLOTS - r.get("texts")):
        r.drain()
        assert r.push(sample(1, mode=f"M{i}"))
    with pytest.raises(ValueError, match="distinct sample texts"):
        r.push(sample(1, mode="one too many"))


# One step: push n samples, or drain at most m (None: all).
steps = st.lists(
    st.one_of(
        st.tuples(st.just("push"), st.integers(1, 9)),
        st.tuples(st.just("drain"), st.one_of(st.none(), st.integers(1, 9))),
    ),
    max_size=60,
)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(capacity=st.integers(1, 6), ops=steps)
def test_the_ring_behaves_as_a_bounded_queue_that_drops_when_full(
    capacity: int, ops: list[tuple[str, int | None]]
) -> None:
    r = rings(capacity)
    model: deque[int] = deque()
    k = dropped = 0
    for op, n in ops:
        if op == "push":
            assert n is not None
            for _ in range(n):
                ok = r.push(sample(k))
                assert ok == (len(model) < capacity)
                if ok:
                    model.append(k)
                else:
                    dropped += 1
                k += 1
        else:
            got = r.drain(n)
            want = [model.popleft() for _ in range(min(len(model), n or len(model)))]
            assert [g[SAMPLE_INDEX["k"]] for g in got] == want
            assert all(same(g, sample(w)) for g, w in zip(got, want, strict=True))
        assert r.depth() == len(model)
        latest = r.latest()
        if k and model and model[-1] == k - 1:
            assert latest is not None and latest[SAMPLE_INDEX["k"]] == k - 1
    assert k - dropped == r.get("sample_w")


def test_a_record_being_rewritten_is_never_returned() -> None:
    """A reader of the newest sample copies slot i while the loop laps and rewrites it:
    whatever prefix of the new record has landed, the copy is refused (None), and the
    complete record is returned once written."""
    r = rings(1)
    assert r.push(sample(1))
    assert r.drain()[0][SAMPLE_INDEX["k"]] == 1
    new = bytearray(SAMPLE_LAYOUT.size)
    SAMPLE_LAYOUT.pack(new, 0, 2, sample(2), r._enc)  # its texts into the table first
    slot = slice(r._samples_at, r._samples_at + SAMPLE_LAYOUT.size)
    old = bytes(r.buf[slot])
    tail_at = SAMPLE_LAYOUT.size - 8
    for cut in range(1, SAMPLE_LAYOUT.size):
        r.buf[slot] = new[:cut] + old[cut:]  # the store in progress, in program order
        r.set("sample_w", 2)  # even with the count already visible
        got = r.latest()
        if cut <= tail_at:  # the closing sequence number not yet stored: refused
            assert got is None
            assert r.drain() == []  # the consumer waits for it rather than take it torn
        else:  # only its high zero bytes are missing: the record is whole already
            assert got is not None and same(got, sample(2))
        r.set("sample_w", 1)
        r.set("sample_r", 1)
    r.buf[slot] = bytes(new)
    r.set("sample_w", 2)
    (got,) = r.drain()
    assert same(got, sample(2))


def test_events_keep_their_place_among_the_samples_and_a_full_event_ring_refuses() -> None:
    r = rings(8, events=2)
    r.push(sample(0))
    assert r.push_event(Event(0.0, "run", "one", {"a": 1}), ENC)
    r.push(sample(1))
    r.push(sample(2))
    assert r.push_event(Event(0.02, "mode", "two"), ENC)
    assert not r.push_event(Event(0.02, "mode", "three"), ENC)  # full: refused
    assert [(after, e.message) for after, e in r.drain_events()] == [(1, "one"), (3, "two")]
    assert r.push_event(Event(0.03, "fault", "big", {"traceback": "x" * 3 * EVENT_BYTES}), ENC)
    ((_, big),) = r.drain_events()
    assert big.message == "big" and "left out" in big.details["truncated"]


def test_writer_state_failure_and_stats_in_the_header() -> None:
    r = rings(2)
    assert r.failure() is None and r.latest_stats() is None
    r.put_stats(b'{"samples": 3}')
    assert r.latest_stats() == b'{"samples": 3}'
    r.set("stats_seq", r.get("stats_seq") + 1)  # a rewrite in progress
    assert r.latest_stats() is None
    r.fail("cannot write the log: No space left on device")
    assert r.get("state") == WriterState.FAILED
    assert r.failure() == "cannot write the log: No space left on device"


def test_commands_cross_in_order_and_a_full_command_ring_refuses() -> None:
    from tankctl.log.ring import COMMAND_SLOTS
    from tankctl.log.writerprocess import CommandSink
    from tankctl.runtime.commandring import RingCommands
    from tankctl.runtime.loop import Command

    r = rings(2)
    inbox = RingCommands(r)
    assert inbox.empty()
    sink = CommandSink(r)  # the writer process's side
    sink.put(Command("setpoint", 45.0, "file"))
    sink.invalid("ctl: bad line")
    inbox.put(Command("ack"))  # this process's own queue still works
    assert not inbox.empty()
    assert inbox.drain() == [
        Command("ack"),
        Command("setpoint", 45.0, "file"),
        Command("invalid", "ctl: bad line", "file"),
    ]
    assert inbox.empty()
    for i in range(COMMAND_SLOTS + 3):  # the loop is not taking them
        sink.put(Command("setpoint", float(i), "file"))
    assert sink.refused == 3
    assert [c.value for c in inbox.drain()] == [float(i) for i in range(COMMAND_SLOTS)]
    assert not r.push_command(b"x" * 300)  # too long for a slot: refused, not cut
