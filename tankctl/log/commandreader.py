"""The command reader process: the command file (``--commands``) read off the log writer.

A fresh interpreter (``python -m tankctl.log.commandreader``) the loop's process
starts right after the log writer (before the rig is opened), that does one thing: poll the command
file or FIFO every few milliseconds and store its commands in the command ring
of its own (``log.ring.FILE``), which the loop reads every cycle. So a ``stop``
written to the FIFO reaches the loop within a cycle of being read, whatever
the log writer is doing (draining a big backlog, stopped by SIGSTOP, hung on a
full disk). It holds no descriptor of the log. It ends when the loop closes or
dies (``closing`` in the header, or its parent gone, as the writer does) and is reaped by the
loop's exit path; a reader that dies during the run stops the loop at 0 V (the
operator's stop channel is gone).

The design: docs/safety.md ("Operator commands never wait on the writer").
"""

from __future__ import annotations

import contextlib
import os
import pickle
import signal
import sys
import time
from collections.abc import Callable
from typing import Any, NoReturn

from tankctl.core.procwatch import ParentWatch
from tankctl.log.ring import FILE, Rings


def main(argv: list[str] | None = None) -> NoReturn:
    """``python -m tankctl.log.commandreader BLOCK SIZE``: started by
    ``RingPublisher.spawn`` (never by hand); the feed comes from the shared block."""
    from tankctl.log.writerprocess import CommandSink

    args = sys.argv[1:] if argv is None else argv
    _ignore_stop_signals()
    try:
        rings = Rings.attach(args[0], int(args[1]))
        start: dict[str, Any] = pickle.loads(rings.start_data())
    except (OSError, ValueError, IndexError, pickle.UnpicklingError) as exc:
        print(f"tankctl command reader: cannot start: {exc}", file=sys.stderr)
        os._exit(2)
    reader_main(
        CommandSink(rings, FILE),
        start["command_feed"],
        ParentWatch(start["loop_pid"]),
        rings,
        poll_s=start["reader_poll_s"],
    )


def _ignore_stop_signals() -> None:
    for name in ("SIGINT", "SIGTERM", "SIGHUP"):  # the loop decides when to stop
        signum = getattr(signal, name, None)
        if signum is not None:
            signal.signal(signum, signal.SIG_IGN)


def reader_main(
    sink: Any, factory: Callable[[Any], Any], loop: ParentWatch, rings: Rings, *, poll_s: float
) -> NoReturn:
    """The body of the reader process (never returns). ``sink``: a
    ``writerprocess.CommandSink`` on the FILE ring; ``factory(sink)``: the feed."""
    code = 0
    try:
        _ignore_stop_signals()
        code = _poll_until_closed(sink, factory, loop, rings, poll_s)
    except BaseException:
        code = 1
    finally:
        os._exit(code)


def _poll_until_closed(
    sink: Any, factory: Callable[[Any], Any], loop: ParentWatch, rings: Rings, poll_s: float
) -> int:
    feed: Any = factory(sink)
    try:
        feed.open()
    except OSError as exc:
        sink.invalid(f"{feed.path}: cannot read: {exc.strerror or exc}")
        feed = None
    while True:
        time.sleep(poll_s)
        if rings.get("closing") or loop.gone():
            return 0
        if feed is not None:
            try:
                feed.poll()
            except OSError as exc:
                sink.invalid(f"{feed.path}: read failed: {exc.strerror or exc}")
                with contextlib.suppress(Exception):
                    feed.stop()
                feed = None
        rings.set("reader_beat", rings.get("reader_beat") + 1)


if __name__ == "__main__":
    main()
