"""The command reader process: the command file (``--commands``) read off the log writer.

A fork of the loop process, made right after the log writer (before the rig is
opened and before any thread exists), that does one thing: poll the command
file or FIFO every few milliseconds and store its commands in the command ring
of its own (``log.ring.FILE``), which the loop reads every cycle. So a ``stop``
written to the FIFO reaches the loop within a cycle of being read, whatever
the log writer is doing (draining a big backlog, stopped by SIGSTOP, hung on a
full disk). It holds no descriptor of the log. It ends when the loop closes or
dies (end of file on the loop's pipe, as the writer does) and is reaped by the
loop's exit path; a reader that dies during the run stops the loop at 0 V (the
operator's stop channel is gone).

The design: docs/safety.md ("Operator commands never wait on the writer").
"""

from __future__ import annotations

import contextlib
import os
import select
import signal
from collections.abc import Callable
from typing import Any, NoReturn

from tankctl.log.ring import Rings


def reader_main(
    sink: Any, factory: Callable[[Any], Any], loop_fd: int, rings: Rings, *, poll_s: float
) -> NoReturn:
    """The body of the reader process (never returns into the loop's code). ``sink``:
    a ``writerprocess.CommandSink`` on the FILE ring; ``factory(sink)``: the feed."""
    code = 0
    try:
        for name in ("SIGINT", "SIGTERM", "SIGHUP"):  # the loop decides when to stop
            signum = getattr(signal, name, None)
            if signum is not None:
                signal.signal(signum, signal.SIG_IGN)
        code = _poll_until_closed(sink, factory, loop_fd, rings, poll_s)
    except BaseException:
        code = 1
    finally:
        os._exit(code)


def _poll_until_closed(
    sink: Any, factory: Callable[[Any], Any], loop_fd: int, rings: Rings, poll_s: float
) -> int:
    feed: Any = factory(sink)
    try:
        feed.open()
    except OSError as exc:
        sink.invalid(f"{feed.path}: cannot read: {exc.strerror or exc}")
        feed = None
    while True:
        ready, _, _ = select.select([loop_fd], [], [], poll_s)
        if ready:  # the loop never writes: readable means it closed or died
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
