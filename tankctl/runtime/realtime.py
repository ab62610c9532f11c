"""Optional real-time settings for the loop thread (``tankctl run --realtime``).

- SCHED_FIFO at a modest priority for the calling (loop) thread. The loop still
  sleeps most of each period (sleep, then spin the last 500 µs), which a FIFO
  thread must do, or the kernel throttles it for 50 ms every second.
- The loop thread pinned to one CPU (the last one); the log writer and the
  console threads, started before, keep the other CPUs.
- ``gc.freeze()`` + ``gc.disable()`` during the run: the loop allocates no
  reference cycles, so nothing accumulates, and no collection can pause a cycle.

Each setting that is not permitted is reported in one line and skipped; the run
goes on (and is still safe). Without ``--realtime`` only ``gc.freeze()`` is used.
"""

from __future__ import annotations

import contextlib
import gc
import os
import sys
from dataclasses import dataclass, field

from tankctl.core.cpus import loop_cpu

FIFO_PRIORITY = 50


@dataclass
class RealtimeState:
    notes: list[str] = field(default_factory=list)
    """What was applied or refused, one line each (for the log and the console)."""
    _old_policy: tuple[int, int] | None = None
    _old_affinity: set[int] | None = None
    _gc_was_enabled: bool = True


def enter(realtime: bool) -> RealtimeState:
    """Call from the loop thread just before the loop."""
    state = RealtimeState(_gc_was_enabled=gc.isenabled())
    gc.collect()
    gc.freeze()  # objects made during setup are never scanned again
    if not realtime:
        return state
    gc.disable()
    state.notes.append("gc disabled for the run (setup objects frozen)")
    if sys.platform != "linux":
        state.notes.append(f"SCHED_FIFO not available on {sys.platform}: normal priority")
        return state
    else:
        _enter_linux(state)
        return state


def _enter_linux(state: RealtimeState) -> None:
    if sys.platform == "linux":
        try:
            state._old_policy = (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority)
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(FIFO_PRIORITY))
            state.notes.append(f"loop thread SCHED_FIFO priority {FIFO_PRIORITY}")
        except PermissionError:
            state._old_policy = None
            state.notes.append(
                "SCHED_FIFO not permitted (needs root or CAP_SYS_NICE, e.g. "
                "`setcap cap_sys_nice+ep $(readlink -f .venv/bin/python)`): normal priority"
            )
        try:
            cpus = os.sched_getaffinity(0)
            if len(cpus) > 1:
                state._old_affinity = set(cpus)
                cpu = loop_cpu(cpus)
                os.sched_setaffinity(0, {cpu})
                state.notes.append(f"loop thread pinned to CPU {cpu}")
        except OSError as exc:
            state.notes.append(f"CPU affinity not set: {exc.strerror}")


def leave(state: RealtimeState) -> None:
    """Undo ``enter`` (same thread)."""
    if sys.platform == "linux":
        _leave_linux(state)
    gc.unfreeze()
    if state._gc_was_enabled:
        gc.enable()


def _leave_linux(state: RealtimeState) -> None:
    if sys.platform == "linux":
        if state._old_policy is not None:
            policy, priority = state._old_policy
            with contextlib.suppress(OSError):
                os.sched_setscheduler(0, policy, os.sched_param(priority))
        if state._old_affinity is not None:
            with contextlib.suppress(OSError):
                os.sched_setaffinity(0, state._old_affinity)
