"""The body of the log writer process (``log.writerprocess``: what the loop holds).

Started by ``RingPublisher.spawn`` as ``python -m tankctl.log.writerbody BLOCK SIZE``
(a fresh interpreter on every OS); from then on it owns the log file and runs the
writer-side code of ``log.writer.Publisher``, draining the rings every
``interval_s`` in the quiet part of the loop's period, with the status lines or the
console's snapshots and the Foxglove stream beside it (``WriterView``). It counts ``writer_beat``
up after every drain: the loop's watch on it (docs/safety.md). It ends when the
loop closes (``closing`` in the header) or dies (its parent is gone,
``core.procwatch``), both seen at its next drain.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import select
import signal
import sys
import time
from collections import deque
from typing import Any, NoReturn

import msgspec

from tankctl.core.cpus import helper_cpus
from tankctl.core.errors import LogError
from tankctl.core.procwatch import ParentWatch
from tankctl.core.spawn import adopt
from tankctl.log.ring import KEYS, Rings, WriterState
from tankctl.log.schema import Event, Stats
from tankctl.log.writer import Publisher, RunLog
from tankctl.log.writerlock import hold_on_windows
from tankctl.log.writerprocess import (
    ALARM_NAMES,
    CommandSink,
    Drained,
    WriterView,
    bits_float,
)


def main(argv: list[str] | None = None) -> NoReturn:
    """``python -m tankctl.log.writerbody BLOCK SIZE``: started by ``RingPublisher.spawn``
    (never by hand). Everything else comes from the shared block."""
    args = sys.argv[1:] if argv is None else argv
    _ignore_stop_signals()
    try:
        rings = Rings.attach(args[0], int(args[1]))
    except (OSError, ValueError, IndexError) as exc:
        print(f"tankctl log writer: cannot attach: {exc}", file=sys.stderr)
        os._exit(2)
    try:
        start: dict[str, Any] = pickle.loads(rings.start_data())
        log = None
        if start["log"] is not None:
            fd = adopt(start["log_token"])
            hold_on_windows(fd)
            log = RunLog.resumed(start["log"], open(fd, "wb", closefd=True))  # noqa: SIM115
    except BaseException as exc:
        with contextlib.suppress(BaseException):
            rings.fail(f"log writer: cannot start: {type(exc).__name__}: {exc}")
        os._exit(1)
    writer_main(
        rings,
        log,
        ParentWatch(start["loop_pid"]),
        period_ns=start["period_ns"],
        interval_s=start["interval_s"],
        chunk_interval_s=start["chunk_interval_s"],
        stats_interval_s=start["stats_interval_s"],
        realtime=start["realtime"],
        view=start["view"],
    )


def _ignore_stop_signals() -> None:
    # A terminal's Ctrl-C or hang-up reaches the whole group: the loop decides when to
    # stop, the writer ends when the loop has (``closing``, or the loop is gone).
    for name in ("SIGINT", "SIGTERM", "SIGHUP"):
        signum = getattr(signal, name, None)
        if signum is not None:
            signal.signal(signum, signal.SIG_IGN)


def writer_main(
    rings: Rings,
    log: RunLog | None,
    loop: ParentWatch,
    *,
    period_ns: int,
    interval_s: float,
    chunk_interval_s: float,
    stats_interval_s: float,
    realtime: bool,
    view: WriterView | None,
) -> NoReturn:
    """The body of the writer process (never returns)."""
    code = 0
    try:
        _ignore_stop_signals()
        if realtime and sys.platform == "linux":
            cpus = helper_cpus(os.sched_getaffinity(0))
            if cpus is not None:
                with contextlib.suppress(OSError):
                    os.sched_setaffinity(0, cpus)
        _drain_until_closed(
            rings,
            log,
            loop,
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
        if rings.block is not None and (rings.get("closing") or loop.gone()):
            rings.block.unlink()  # the last one out (the loop may be dead)
        os._exit(code)


def _drain_until_closed(
    rings: Rings,
    log: RunLog | None,
    loop: ParentWatch,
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
    if view is not None and hasattr(view, "log_event"):  # e.g. the Foxglove stream's problems
        view.log_event = lambda kind, message: pub.event(pub.last_t_s(), kind, message)
    beside = _Beside(view, sink)
    move = _Mover(rings, pub, beside)
    rings.set("state", WriterState.RUNNING)
    try:
        _drain_loop(rings, pub, move, beside, loop, interval_s)
        _finish(rings, log, pub, move)
    finally:
        beside.end()  # after the file: the console leaves the screen once all is written


def _drain_loop(
    rings: Rings,
    pub: Publisher,
    move: _Mover,
    beside: _Beside,
    loop: ParentWatch,
    interval_s: float,
) -> None:
    """Drain every ``interval_s`` (in the quiet part of the loop's period) until the loop
    closes or dies; keys are handled as they come, between drains."""
    due = time.monotonic() + pub.phase.delay_s(interval_s)
    while True:
        if pub.phase.origin_ns is None and rings.get("phase_origin_ns"):
            pub.phase.lock(rings.get("phase_origin_ns"), rings.get("phase_period_ns"))
        if beside.wait_input(max(0.0, due - time.monotonic())):
            beside.on_input()
            if time.monotonic() < due:
                continue
        ended = bool(rings.get("closing")) or loop.gone()
        failure = move()
        rings.set("writer_beat", rings.get("writer_beat") + 1)
        if failure is not None:
            rings.fail(failure)
            return
        if ended:
            return
        due = time.monotonic() + pub.phase.delay_s(interval_s)


def _finish(rings: Rings, log: RunLog | None, pub: Publisher, move: _Mover) -> None:
    if rings.get("state") == WriterState.FAILED:
        if (
            log is not None and log.changed is not None
        ):  # truncated or replaced: what follows the hole stays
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
        if log is not None:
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

    def wait_input(self, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` for the view's input descriptor; True when it is
        readable. (The console's keys are read by its view process, not here.)"""
        fd = self.input_fd
        if fd is None:
            time.sleep(timeout_s)
            return False
        if sys.platform == "win32":  # select() takes sockets only: no view reads input there
            time.sleep(timeout_s)
            return False
        else:
            ready, _, _ = select.select([fd], [], [], timeout_s)
            return bool(ready)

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
                    wall0_ns=pub.wall0_ns,
                    period_ns=pub.period_ns,
                )
            )
        return pub.failed


if __name__ == "__main__":
    main()
