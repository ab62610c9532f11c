"""The body of the log writer process (``log.writerprocess``: what the loop holds).

Forked by ``RingPublisher.spawn``; from then on it owns the log file and runs the
writer-side code of ``log.writer.Publisher``, draining the rings every
``interval_s`` in the quiet part of the loop's period, with the status lines or the
console's keys and snapshots beside it (``WriterView``). It counts ``writer_beat``
up after every drain: the loop's watch on it (docs/safety.md). It ends when the
loop closes or dies (end of file on the loop's pipe) and never returns into the
loop's code.
"""

from __future__ import annotations

import contextlib
import os
import select
import signal
import sys
import time
from collections import deque
from typing import Any, NoReturn

import msgspec

from tankctl.core.cpus import helper_cpus
from tankctl.core.errors import LogError
from tankctl.log.ring import KEYS, Rings, WriterState
from tankctl.log.schema import Event, Stats
from tankctl.log.writer import Publisher, RunLog
from tankctl.log.writerprocess import (
    ALARM_NAMES,
    CommandSink,
    Drained,
    WriterView,
    bits_float,
)


def writer_main(
    rings: Rings,
    log: RunLog,
    loop_fd: int,
    *,
    period_ns: int,
    interval_s: float,
    chunk_interval_s: float,
    stats_interval_s: float,
    realtime: bool,
    view: WriterView | None,
) -> NoReturn:
    """The body of the writer process (never returns into the loop's code)."""
    code = 0
    try:
        # A terminal's Ctrl-C or hang-up reaches the whole group: the loop decides when
        # to stop, the writer ends when the loop has (end of file on loop_fd).
        for name in ("SIGINT", "SIGTERM", "SIGHUP"):
            signum = getattr(signal, name, None)
            if signum is not None:
                signal.signal(signum, signal.SIG_IGN)
        if realtime and sys.platform == "linux":
            cpus = helper_cpus(os.sched_getaffinity(0))
            if cpus is not None:
                with contextlib.suppress(OSError):
                    os.sched_setaffinity(0, cpus)
        _drain_until_closed(
            rings,
            log,
            loop_fd,
            period_ns=period_ns,
            interval_s=interval_s,
            chunk_interval_s=chunk_interval_s,
            stats_interval_s=stats_interval_s,
            view=view,
        )
    except BaseException as exc:
        with contextlib.suppress(BaseException):
            rings.fail(f"log writer: {type(exc).__name__}: {exc}")
        code = 1
    finally:
        os._exit(code)


def _drain_until_closed(
    rings: Rings,
    log: RunLog,
    loop_fd: int,
    *,
    period_ns: int,
    interval_s: float,
    chunk_interval_s: float,
    stats_interval_s: float,
    view: WriterView | None,
) -> None:
    sink = CommandSink(rings, KEYS)
    pub = Publisher(
        log,
        wall0_ns=rings.get("wall0_ns"),
        period_ns=period_ns,
        capacity=rings.capacity,
        threaded=True,
        interval_s=interval_s,
        chunk_interval_s=chunk_interval_s,
        stats_interval_s=stats_interval_s,
    )
    beside = _Beside(view, sink)
    move = _Mover(rings, pub, beside)
    rings.set("state", WriterState.RUNNING)
    try:
        _drain_loop(rings, pub, move, beside, loop_fd, interval_s)
        _finish(rings, log, pub, move)
    finally:
        beside.end()  # after the file: the console leaves the screen once all is written


def _drain_loop(
    rings: Rings,
    pub: Publisher,
    move: _Mover,
    beside: _Beside,
    loop_fd: int,
    interval_s: float,
) -> None:
    """Drain every ``interval_s`` (in the quiet part of the loop's period) until the loop
    closes or dies; keys are handled as they come, between drains."""
    due = time.monotonic() + pub.phase.delay_s(interval_s)
    while True:
        if pub.phase.origin_ns is None and rings.get("phase_origin_ns"):
            pub.phase.lock(rings.get("phase_origin_ns"), rings.get("phase_period_ns"))
        watch = [loop_fd] if beside.input_fd is None else [loop_fd, beside.input_fd]
        ready, _, _ = select.select(watch, [], [], max(0.0, due - time.monotonic()))
        ended = loop_fd in ready  # the loop never writes: readable means it closed or died
        if beside.input_fd is not None and beside.input_fd in ready:
            beside.on_input()
            if not ended and time.monotonic() < due:
                continue
        failure = move()
        rings.set("writer_beat", rings.get("writer_beat") + 1)
        if failure is not None:
            rings.fail(failure)
            return
        if ended:
            return
        due = time.monotonic() + pub.phase.delay_s(interval_s)


def _finish(rings: Rings, log: RunLog, pub: Publisher, move: _Mover) -> None:
    if rings.get("state") == WriterState.FAILED:
        if log.changed is not None:  # truncated or replaced: what follows the hole stays
            with contextlib.suppress(Exception):  # readable with its summary
                log.finish()
        return
    failure = move()  # what came between the last drain and the end
    rings.set("writer_beat", rings.get("writer_beat") + 1)  # progress, for the loop's close
    if failure is not None:
        rings.fail(failure)
        return
    if rings.get("closing"):
        try:
            pub.close()
        except LogError as exc:
            rings.fail(str(exc))
            return
        failure = move.failure()  # the last stats may have failed without raising
        if failure is not None:
            rings.fail(failure)
            return
        rings.set("state", WriterState.DONE)
        return
    # The loop died: everything it stored is in the file; the supervisor finishes it.
    try:
        log.flush()
    except OSError as exc:
        rings.fail(f"cannot write the log: {exc.strerror or exc}")
        return
    rings.set("state", WriterState.LEFT)


class _Beside:
    """The ``WriterView`` with its failures contained: the log matters, a status line or
    a console frame does not (a failing view is dropped, the writer goes on)."""

    def __init__(self, view: WriterView | None, commands: CommandSink) -> None:
        self.view = view
        self.input_fd: int | None = None
        if view is not None:
            try:
                self.input_fd = view.begin(commands)
            except Exception:
                self.view = None

    def on_input(self) -> None:
        if self.view is not None:
            try:
                if self.view.on_input():
                    return
            except Exception:
                self.view = None
        self.input_fd = None

    def drained(self, drained: Drained) -> None:
        if self.view is not None:
            try:
                self.view.drained(drained)
            except Exception:  # e.g. the terminal went away
                self.view, self.input_fd = None, None

    def end(self) -> None:
        if self.view is not None:
            with contextlib.suppress(Exception):
                self.view.end()


class _Mover:
    """Rings → the writer-side Publisher, events in their place among the samples."""

    def __init__(self, rings: Rings, pub: Publisher, beside: _Beside) -> None:
        self.rings = rings
        self.pub = pub
        self.beside = beside
        self._pending: deque[tuple[int, Event]] = deque()
        self._stats: Stats | None = None

    def failure(self) -> str | None:
        return self.pub.failed

    def __call__(self) -> str | None:
        """Move and write what the rings hold; why writing failed, if it did."""
        rings, pub = self.rings, self.pub
        # Events first: an event stored after sample n is only placed once n is read.
        self._pending.extend(rings.drain_events())
        before = rings.get("sample_r")
        samples = rings.drain()
        items: list[Any] = []
        events: list[Event] = []
        pending = self._pending
        n = before
        for sample in samples:
            while pending and pending[0][0] <= n:
                events.append(pending[0][1])
                items.append(pending.popleft()[1])
            items.append(sample)
            n += 1
        while pending and pending[0][0] <= n:
            events.append(pending[0][1])
            items.append(pending.popleft()[1])
        pub.wall0_ns = rings.get("wall0_ns")
        pub.dropped = rings.get("sample_dropped")
        pub.feed(items)
        pub.drain()
        stats = pub.latest_stats
        if stats is not None and stats is not self._stats:
            self._stats = stats
            rings.put_stats(msgspec.json.encode(stats))
        if self.beside.view is not None:
            alarms = rings.get("op_alarms")
            self.beside.drained(
                Drained(
                    samples=samples,
                    events=events,
                    stats=stats,
                    misses=pub.misses,
                    dropped=pub.dropped,
                    log_bytes=pub.log.size_bytes() if pub.log is not None else 0,
                    setpoint_pct=bits_float(rings.get("op_setpoint_pct")),
                    manual_u_v=bits_float(rings.get("op_manual_u_v")),
                    alarms=tuple(a for i, a in enumerate(ALARM_NAMES) if alarms >> i & 1),
                )
            )
        return pub.failed
