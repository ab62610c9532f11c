"""A control law that forks: the copy must never become a second loop.

``os.fork()`` inside a law's ``update`` copies the whole loop process: the copy
returns into the loop with the same rig, output register, log rings and exit path,
so it would drive the pump against the real loop (and, on its way out, write 0 V,
blame a "dead supervisor" and touch the log). ``guard`` marks the loop thread
while the loop runs; a fork made from that thread then ends the copy at once,
before it runs a single line of the law (``os._exit``, no exit path), and tells
the loop in the parent, which trips (0 V, an event naming the cause).

Forks from other threads (a notebook's own ``multiprocessing`` next to a session)
and ``subprocess`` (which does not run these hooks) are not touched. A fork made
from C code bypasses Python's fork hooks: the loop's exit path checks its pid
too (``Runtime._shutdown``), so such a copy still never runs it.

The hooks are per process (``os.register_at_fork`` cannot be undone), so the
marked threads are kept in one module-level table, registered once.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager

FORKED_COPY_EXIT = 70
"""The exit code of a copy ended at the fork (EX_SOFTWARE); its parent's law sees it."""

_loops: dict[int, Callable[[], None]] = {}
"""Thread ident → what the loop running in that thread does after a fork from it."""
_hooks_installed = False


def _in_child() -> None:
    if threading.get_ident() in _loops:
        os._exit(FORKED_COPY_EXIT)  # the copy of the loop thread: gone before the law resumes


def _in_parent() -> None:
    on_fork = _loops.get(threading.get_ident())
    if on_fork is not None:
        on_fork()


@contextmanager
def guard(on_fork: Callable[[], None]) -> Iterator[None]:
    """While inside: a fork from this thread ends the copy at once and calls ``on_fork``
    (in this thread, in the parent)."""
    global _hooks_installed
    register = getattr(os, "register_at_fork", None)  # by name: Windows has no fork at all
    if register is None:
        yield
        return
    if not _hooks_installed:
        register(after_in_child=_in_child, after_in_parent=_in_parent)
        _hooks_installed = True
    ident = threading.get_ident()
    _loops[ident] = on_fork
    try:
        yield
    finally:
        _loops.pop(ident, None)
