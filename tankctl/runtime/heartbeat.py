"""The loop's heartbeat, for the supervisor's hung-loop watchdog.

A loop process that is alive but no longer cycling (a driver call that never
returns, a deadlock, a ``kill -STOP``) holds the pump at its last voltage, and
its exit path never runs. The supervisor owns a 16-byte memory-mapped file; the
loop stores its cycle number there after every write to the pump (one
``pack_into``, ~0.1 µs) and ``DONE`` once its exit path has written 0 V. The
supervisor reads it a few times a second; ``StallWatch`` decides when the
number has stood still long enough to kill the loop process and drive 0 V from
outside.

It is also the clean-end handshake: the loop process stores ``FINISHED`` as the
last thing before it exits through its own exit path (0 V written, or the rig never
opened; the log closed). A loop process that ends any other way — ``os._exit``
with any code, a signal, an exception that escaped — leaves something else there,
and the supervisor drives 0 V and finishes the log itself, whatever the exit code.

Layout (little-endian): magic ``TKHB``, version (uint32), beat (int64):
``NOT_STARTED`` until the runtime starts, ``OPENING`` while it opens the rig,
``LOOP_STARTED``, then the cycle number k, ``DONE`` once 0 V is written at the
end, ``FINISHED`` when the process leaves.
"""

from __future__ import annotations

import mmap
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path

from tankctl.core.mapped import map_existing

MAGIC = b"TKHB"
VERSION = 1
_HEADER = struct.Struct("<4sI")
_BEAT = struct.Struct("<q")
_BEAT_AT = _HEADER.size
SIZE = _HEADER.size + _BEAT.size

NOT_STARTED = -2
DONE = -1
LOOP_STARTED = -3
OPENING = -4
"""Beaten just before the rig is opened: a loop process that ends without its exit path
before this never drove the pump (it ended while starting up: exit 2)."""
FINISHED = -5
"""The handshake: the loop process's exit path is complete (0 V, log closed)."""
"""Beaten once the rig is open, just before the first cycle: from here a loop that does
not cycle (``--fault hang@0``, a first read that never returns) is hung."""

STARTUP_S = 60.0
"""Before LOOP_STARTED (interpreter start, imports, opening the device) the limit is this."""

STALL_MIN_S = 2.0
STALL_PERIODS = 10
"""The loop is hung after max(STALL_MIN_S, STALL_PERIODS periods) without a cycle."""


def stall_limit_s(period_s: float, speed: float = 1.0) -> float:
    """The hung-loop limit in wall-clock seconds: ``STALL_PERIODS`` periods as the clock
    runs them (``--speed 0.04`` makes a 0.1 s period last 2.5 s), at least STALL_MIN_S."""
    wall_period_s = period_s / speed if 0.0 < speed < float("inf") else 0.0
    return max(STALL_MIN_S, STALL_PERIODS * wall_period_s)


class HeartbeatError(OSError):
    pass


class Heartbeat:
    """One mapped heartbeat file: ``create`` (the supervisor) or ``attach`` (the loop)."""

    def __init__(self, path: Path, mapped: mmap.mmap, fd: int):
        self.path = path
        self._mm = mapped
        self._fd = fd

    @classmethod
    def create(cls, path: Path) -> Heartbeat:
        path = Path(path)
        with open(path, "wb") as f:
            f.write(_HEADER.pack(MAGIC, VERSION) + _BEAT.pack(NOT_STARTED))
        return cls.attach(path)

    @classmethod
    def attach(cls, path: Path) -> Heartbeat:
        path = Path(path)
        mapped, fd = map_existing(path, SIZE, MAGIC, "heartbeat file", HeartbeatError)
        return cls(path, mapped, fd)

    def beat(self, k: int) -> None:
        _BEAT.pack_into(self._mm, _BEAT_AT, k)

    def done(self) -> None:
        _BEAT.pack_into(self._mm, _BEAT_AT, DONE)

    def finish(self) -> None:
        _BEAT.pack_into(self._mm, _BEAT_AT, FINISHED)

    def read(self) -> int:
        value: int = _BEAT.unpack_from(self._mm, _BEAT_AT)[0]
        return value

    def close(self) -> None:
        if not self._mm.closed:
            self._mm.close()
            os.close(self._fd)


@dataclass
class StallWatch:
    """Successive heartbeat readings → "hung for S seconds" or None.

    Armed from the start (with ``STARTUP_S`` until the loop says it started),
    disarmed for good by ``DONE``. A gap between two observations much longer than
    the polling interval means the supervisor was not running either (the whole job
    suspended with Ctrl-Z, a frozen VM): the count starts again rather than blaming
    the loop for it."""

    stall_s: float
    poll_s: float = 0.25
    _beat: int = NOT_STARTED
    _since_s: float = 0.0
    _last_s: float | None = None
    finished: bool = field(default=False)

    def observe(self, beat: int, now_s: float) -> float | None:
        last_s, self._last_s = self._last_s, now_s
        if self.finished or beat in (DONE, FINISHED):
            self.finished = True
            return None
        if beat != self._beat or last_s is None:  # a new beat, or the first look
            self._beat, self._since_s = beat, now_s
            return None
        if last_s is not None and now_s - last_s > 3 * self.poll_s:
            self._since_s = now_s  # we were stopped too: this gap says nothing about the loop
            return None
        stalled_s = now_s - self._since_s
        starting = beat in (NOT_STARTED, OPENING)  # opening a device may take a while
        limit_s = max(self.stall_s, STARTUP_S) if starting else self.stall_s
        return stalled_s if stalled_s >= limit_s else None


def mark_finished(path: Path | None) -> None:
    """In the loop process, as it leaves through its own exit path: the handshake."""
    if path is None:
        return
    try:
        beats = Heartbeat.attach(path)
    except OSError:
        return  # the supervisor's file is gone (the supervisor is too): nobody to tell
    try:
        beats.finish()
    finally:
        beats.close()


def read_beat(path: Path | None) -> int | None:
    """The value in a heartbeat file, or None when it cannot be read."""
    if path is None:
        return None
    try:
        beats = Heartbeat.attach(path)
    except OSError:
        return None
    try:
        return beats.read()
    finally:
        beats.close()
