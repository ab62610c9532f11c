"""The run log written by a separate process (docs/performance-process-model.md).

``RingPublisher`` is what the loop holds in a real-time ``tankctl run``: ``sample``
stores the tuple in a shared-memory ring (``log.ring``: one ``pack_into`` and one
count, no encoding, no lock, no system call), ``event`` stores the event's JSON
in the event ring. The rings live in a named shared block (``core.sharedmem``).
The writer is a fresh interpreter (``python -m tankctl.log.writerbody``, the same
on every OS), started once the log file got its header, metadata and config
attachment and before the rig is opened; the loop does not wait for it (the
ring holds what comes meanwhile). What it needs travels pickled in the block
(the log's writer state, the timings, what runs beside the log), and the log's
open file is handed over (``core.spawn``), so it is the same open file, with
its lock. It owns the file from then on and runs the writer-side code of
``log.writer.Publisher`` (encoding, chunk-by-time flushes, per-second stats),
draining the rings every ``interval_s``.

Crash safety: the rings are memory the writer shares, so when the loop is
killed nothing it stored is lost. The writer notices (its parent is gone:
``core.procwatch``, checked at every drain), drains everything, flushes the last
chunk and exits leaving the file unfinished for the supervisor's
``recover_in_place``, which waits for it (``wait_for_writer``: the writer holds
an ``flock`` on the file). A loop that ends normally marks the header
``closing`` and waits for the writer to finish the file.

The writer's own death: a write error puts FAILED and the message in the
header, which the loop reads every cycle (``failed``: one 8-byte read); a
writer that is killed is seen by ``Popen.poll``, and one that stopped draining
(SIGSTOP, a hang) by its heartbeat (``writer_beat`` in the header, counted up
after every drain) not moving for ``WRITER_STALL_S``: both checked every
``CHECK_INTERVAL_S`` of cycles. Each stops the loop (0 V, exit 1: a loop must
not run without a log); a stalled writer is then killed and reaped (never left
behind to write into the file later), and the loop's exit path finishes the
file itself with what happened and what was lost.

Operator commands never wait on the writer: the command file (``--commands``)
is read by a second small process, the command reader (``log.commandreader``),
which has its own command ring; the loop polls both rings every cycle. The
console's keys are read by the console's view process, the one producer of the
other ring (``console.viewkeys``); Ctrl-C reaches the loop directly.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import signal
import struct
import subprocess
import sys
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import msgspec

from tankctl.core.errors import LogError, LogPathError
from tankctl.core.phase import LoopPhase
from tankctl.core.sharedmem import shared_folder
from tankctl.core.spawn import python_module, token
from tankctl.core.units import s_to_ns
from tankctl.log.ring import KEYS, Rings, WriterState
from tankctl.log.schema import Event, Stats
from tankctl.log.writer import RunLog
from tankctl.log.writerlock import CLOSE_TIMEOUT_S, lock_log, wait_for_writer

CHECK_INTERVAL_S = 0.05
"""Run time between two checks that the writer and the command reader are alive and
draining (``Popen.poll`` and the heartbeat): every ``CHECK_INTERVAL_S / period`` cycles."""
WRITER_STALL_S = 2.0
"""A writer whose heartbeat has not moved for this long has stopped (SIGSTOP, a hang):
the loop stops at 0 V and the writer is killed. It drains every 20 ms."""
WRITER_START_S = 30.0
"""The limit before the writer's first drain."""
CLOSE_STALL_S = 5.0
"""At the end, a writer that makes no progress for this long is killed (it finishes a
file in well under a second)."""

EVENT_CAPACITY = 1024


class CommandSink:
    """Where a helper process puts operator commands (the command reader: the command
    file; the console's view process: its keys): a command ring, which the loop polls
    every cycle
    (``runtime.commandring.RingCommands``). The ring holds ``COMMAND_SLOTS``: a source
    that finds it full keeps its commands and offers them again at its next poll (never
    waiting: a helper must not stall on the loop)."""

    def __init__(self, rings: Rings, ring: int = KEYS) -> None:
        self._rings = rings
        self._ring = ring
        self.refused = 0
        """Commands the ring refused (each is offered again by its source)."""

    def put(self, command: Any, timeout: float | None = None) -> bool:
        """``command``: a ``runtime.loop.Command`` (kind, value, source). False when the
        ring is full (the loop has not taken 32 commands: a flood, or it is not cycling);
        ``timeout`` is not waited for (see the class)."""
        return self._store([command.kind, command.value, command.source])

    def invalid(self, why: str) -> None:
        self._store(["invalid", why, "file"])

    def _store(self, fields: list[Any]) -> bool:
        if self._rings.push_command(msgspec.json.encode(fields), self._ring):
            return True
        self.refused += 1
        return False


class CommandFeed(Protocol):
    """A command file as the writer process polls it (``console.commandfile.CommandFile``
    made with ``wait_for_room=False``)."""

    path: Path

    def open(self) -> None: ...

    def poll(self) -> int: ...


CommandFeedFactory = Callable[[CommandSink], CommandFeed]
"""Makes the command feed in the writer process, given where its commands go."""

ALARM_NAMES = ("HH", "H", "L", "LL")
"""The level alarms, in the order of their bits in the header's ``op_alarms``."""


@dataclass(frozen=True)
class Drained:
    """What one drain of the writer process gives what runs beside it (the status lines
    or the operator console): the new records and the state of the run."""

    samples: list[tuple[Any, ...]]
    """The samples of this drain, oldest first (may be empty)."""
    events: list[Event]
    stats: Stats | None
    misses: int
    dropped: int
    log_bytes: int
    setpoint_pct: float
    """The operator's target (the loop's ``share``), not the ramped path in a sample."""
    manual_u_v: float
    alarms: tuple[str, ...]
    wall0_ns: int = 0
    """The log time of cycle 0 (a sample's log time is ``wall0_ns + k·period_ns``)."""
    period_ns: int = 0


class WriterView(Protocol):
    """What the writer process runs beside the log, off the loop's process: the plain
    status lines (``cli.statuslines.StatusLines``) or the operator console
    (``console.writerconsole.WriterConsole``). Never a thread: called between drains."""

    def begin(self, commands: CommandSink) -> int | None:
        """In the writer process before its first drain; a descriptor to watch for input
        (the keyboard), or None."""
        ...

    def on_input(self) -> bool:
        """The descriptor is readable. False: stop watching it (end of input)."""
        ...

    def drained(self, drained: Drained) -> None: ...

    def end(self) -> None:
        """The log is finished or left (the loop ended or died)."""
        ...


class _SharedPhase(LoopPhase):
    """The loop's phase, also stored in the header so the writer drains in the quiet part."""

    def __init__(self, rings: Rings) -> None:
        super().__init__()
        self._rings = rings

    def lock(self, origin_ns: int, period_ns: int) -> None:
        super().lock(origin_ns, period_ns)
        self._rings.set("phase_period_ns", period_ns)
        self._rings.set("phase_origin_ns", origin_ns)


class RingPublisher:
    """The loop's side of a log written by another process (same interface as
    ``log.writer.Publisher`` where the loop, the console and the summary use it)."""

    threaded = True

    def __init__(
        self,
        log: RunLog | None,
        *,
        wall0_ns: int,
        period_ns: int,
        capacity: int,
        interval_s: float = 0.02,
        chunk_interval_s: float = 1.0,
        stats_interval_s: float = 1.0,
        realtime: bool = False,
        start_writer: bool = True,
    ):
        """``log``: None for a run without a log (the writer process then runs only what
        is beside it: the console or the status lines). ``start_writer``: start the
        writer now; False: the caller calls ``spawn`` once it has what runs beside the
        log (before the rig opens)."""
        self.log = log
        """The file (for its path and size); only the writer process writes to it."""
        self.period_ns = period_ns
        self.capacity = capacity
        try:
            self.rings = Rings.shared(capacity, EVENT_CAPACITY)
        except OSError as exc:  # before the rig: one line, exit 2
            raise LogPathError(
                f"cannot create the shared memory the log writer reads ({shared_folder()}): "
                f"{exc.strerror or exc}"
            ) from None
        self.phase: LoopPhase = _SharedPhase(self.rings)
        self.wall0_ns = wall0_ns
        self.latest: tuple[Any, ...] | None = None
        self.recent_events: deque[Event] = deque(maxlen=200)
        self.dropped = 0
        self.kept: list[tuple[Any, ...]] | None = None
        self._enc = msgspec.json.Encoder()
        self._dropping = False
        self._failed: str | None = None
        self._checks = 0
        self.check_every = max(1, round(CHECK_INTERVAL_S * 1e9 / period_ns))
        """Cycles between two checks of the writer and the reader (``CHECK_INTERVAL_S``)."""
        self._beat_seen = -1
        self._beat_at = 0.0
        self._stalled = False
        """The writer stopped draining: it is killed at ``close``."""
        self.lost = 0
        """Samples the loop stored that never reached the file (a writer that died or was
        killed, with its unwritten chunk and what was left in the ring)."""
        self.reader_pid = 0
        """The command reader process (``--commands``), 0 without one."""
        self._after_death: list[tuple[int, Event]] = []
        self._stats_seq = 0
        self._stats: Stats | None = None
        self._closed = False
        self._writer: subprocess.Popen[bytes] | None = None
        self._reader: subprocess.Popen[bytes] | None = None
        self.pid = 0
        self._timing = (interval_s, chunk_interval_s, stats_interval_s)
        self._realtime = realtime
        if start_writer:
            try:
                self.spawn()
            except BaseException:
                self.abandon()
                raise

    def spawn(
        self, view: WriterView | None = None, command_feed: CommandFeedFactory | None = None
    ) -> None:
        """Start the writer process (and, with ``command_feed``, the command reader):
        fresh interpreters (``python -m``), the same on every OS. ``view`` and
        ``command_feed`` run there, beside the log: they travel pickled in the shared
        block, with the log's state; the log's open file (and its lock) is handed over."""
        log = self.log
        keep: list[int] = []
        handed: dict[str, Any] | None = None
        if log is not None:
            if not log.is_file:
                raise LogError(f"{log.path}: a log on a stream cannot be handed to a process")
            lock_log(log)
            log.flush()  # header, schemas, metadata and attachment on disk: handed over
            handed = log.handover()
            keep.append(log.fileno())
        for stream in (sys.stdout, sys.stderr):  # what the writer prints comes after
            with contextlib.suppress(Exception):
                stream.flush()
        start = {
            "loop_pid": os.getpid(),
            "log": handed,
            "log_token": token(keep[0]) if keep else None,
            "period_ns": self.period_ns,
            "interval_s": self._timing[0],
            "chunk_interval_s": self._timing[1],
            "stats_interval_s": self._timing[2],
            "realtime": self._realtime,
            "view": view,
            "command_feed": command_feed,
            "reader_poll_s": min(0.02, max(0.002, self.period_ns / 2e9)),
        }
        self.rings.put_start(pickle.dumps(start, protocol=pickle.HIGHEST_PROTOCOL))
        block = self.rings.block
        assert block is not None
        args = (block.name, str(block.size))
        sockets = getattr(view, "handed_sockets", ())  # e.g. the Foxglove relay's
        self._writer = python_module("tankctl.log.writerbody", args, keep=keep, sockets=sockets)
        self.pid = self._writer.pid
        if log is not None:
            log.close_here()  # the writer's copy of the open file (and the flock) stays
        if command_feed is not None:
            # The reader holds no descriptor of the log (nor its lock).
            self._reader = python_module("tankctl.log.commandreader", args)
            self.reader_pid = self._reader.pid

    # --- loop side (hot) --------------------------------------------------------------------

    @property
    def wall0_ns(self) -> int:
        return self.rings.get("wall0_ns")

    @wall0_ns.setter
    def wall0_ns(self, value: int) -> None:
        self.rings.set("wall0_ns", value)

    def sample(self, item: tuple[Any, ...]) -> None:
        self.latest = item
        if self.rings.push(item):
            if self._dropping:
                self._dropping = False
            return
        self.dropped += 1
        self.rings.set("sample_dropped", self.dropped)
        if not self._dropping:
            self._dropping = True
            self.event(item[0], "dropped", "log ring full: samples are being dropped")

    def event(
        self, t_s: float, kind: str, message: str, details: dict[str, Any] | None = None
    ) -> None:
        ev = Event(t_s, kind, message, details or {})
        self.recent_events.append(ev)
        if self._failed is not None and (self.pid_alive is False or self._stalled):
            self._after_death.append((self.wall0_ns + s_to_ns(t_s), ev))
            return
        if not self.rings.push_event(ev, self._enc):
            self.rings.set("event_dropped", self.rings.get("event_dropped") + 1)

    def share(self, setpoint_pct: float, manual_u_v: float, alarms: Sequence[str]) -> None:
        """The operator state, for a console in the writer process (the loop calls this
        when it changes, never per cycle). Three stores, no lock: a reader between them
        shows a mix for one frame at most."""
        rings = self.rings
        rings.set("op_setpoint_pct", _float_bits(setpoint_pct))
        rings.set("op_manual_u_v", _float_bits(manual_u_v))
        rings.set("op_alarms", sum(1 << i for i, a in enumerate(ALARM_NAMES) if a in alarms))

    pid_alive: bool | None = None
    """False once the writer process is known dead."""

    @property
    def failed(self) -> str | None:
        """Why the log cannot be written (the loop checks this every cycle)."""
        if self._failed is not None:
            return self._failed
        if self.rings.writer_failed():
            self._failed = self.rings.failure()
            return self._failed
        self._checks += 1
        if self._checks >= self.check_every and not self._closed:  # closed: reaped
            self._checks = 0
            self._check_alive()
        return self._failed

    def _check_alive(self) -> None:
        code = self._writer.poll() if self._writer is not None else None
        if code is not None:
            self.pid_alive = False
            self._failed = self.rings.failure() or (
                f"the log writer process (pid {self.pid}) {_how(code)}: "
                "stopping (a loop must not run without a log)"
            )
            return
        code = self._reader.poll() if self._reader is not None else None
        if code is not None:
            pid, self._reader, self.reader_pid = self.reader_pid, None, 0
            self._failed = (
                f"the command reader process (pid {pid}) {_how(code)}: stopping "
                "(operator commands from the command file no longer reach the loop)"
            )
            return
        beat = self.rings.get("writer_beat")
        now = time.monotonic()
        # Before its first drain the writer may still be starting (an interpreter, then
        # what runs beside it: the console's view process) on a loaded machine.
        limit_s = WRITER_STALL_S if beat > 0 else WRITER_START_S
        if beat != self._beat_seen:
            self._beat_seen, self._beat_at = beat, now
        elif now - self._beat_at >= limit_s:
            self._stalled = True
            self._failed = (
                f"the log writer process (pid {self.pid}) stopped draining the log (no "
                f"progress for {now - self._beat_at:.1f} s: stopped or hung): stopping (a "
                "loop must not run without a log); the writer is killed"
            )

    # --- for the console and status lines (other threads) -----------------------------------

    @property
    def latest_stats(self) -> Stats | None:
        seq = self.rings.get("stats_seq")
        if seq != self._stats_seq:
            data = self.rings.latest_stats()
            if data is not None:
                self._stats = msgspec.json.decode(data, type=Stats)
                self._stats_seq = seq
        return self._stats

    @property
    def samples_written(self) -> int:
        return self.rings.get("sample_r")

    # --- lifecycle --------------------------------------------------------------------------

    def start(self) -> None:
        """The writer runs from construction (it had to be forked before the rig opened)."""

    def close(self) -> None:
        """Tell the writer the loop is done, wait for it to finish the file. A writer that
        stalled is killed and reaped first (it must not write into the file later); after
        any death the file is finished here."""
        if self._closed:
            return
        self._closed = True
        self.rings.set("closing", 1)  # the writer and the reader see it within a drain
        code = None if self._stalled else self._wait(CLOSE_TIMEOUT_S)
        self._reap_reader()
        state = self.rings.get("state")
        if state == WriterState.DONE:
            self._unlink()
            return
        if state == WriterState.FAILED and code is not None:
            self._failed = self.rings.failure()
            self._count_lost()
            self._unlink()
            raise LogError(self._failed or "the log writer failed")
        if code is None:
            how = "stopped making progress and was killed" if not self._stalled else "was killed"
            if self._writer is not None:
                with contextlib.suppress(OSError):
                    self._writer.kill()  # a stopped process dies too
            self._wait(5.0, watch=False)
            self.pid_alive = False
            self._failed = self._failed or f"the log writer process (pid {self.pid}) {how}"
        else:
            self.pid_alive = False
            self._failed = self._failed or f"the log writer process (pid {self.pid}) {_how(code)}"
        self._finish_after_death()
        self._unlink()
        raise LogError(self._failed)

    def wait_started(self, timeout_s: float = 10.0) -> bool:
        """Wait until the writer process runs (what is beside the log has begun: the
        Foxglove stream serves); False if it ended or ``timeout_s`` passed first."""
        deadline = time.monotonic() + timeout_s
        while self.rings.get("state") == WriterState.STARTING:
            if self._writer is None or self._writer.poll() is not None:
                return False
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.002)
        return True

    def abandon(self) -> None:
        """Starting failed (before the rig opened): stop what was started, remove the
        shared block; the caller removes the log."""
        self._closed = True
        self.rings.set("closing", 1)
        for proc in (self._writer, self._reader):
            if proc is not None:
                with contextlib.suppress(OSError):
                    proc.kill()
                with contextlib.suppress(Exception):
                    proc.wait(5.0)
        self._unlink()

    def _unlink(self) -> None:
        """The shared block's name (every process that needs it has it mapped by now)."""
        if self.rings.block is not None:
            self.rings.block.unlink()

    def _reap_reader(self) -> None:
        """The command reader ends when the loop closes or dies; reaped, never left behind."""
        proc, self._reader, self.reader_pid = self._reader, None, 0
        if proc is None:
            return
        try:
            proc.wait(2.0)
        except subprocess.TimeoutExpired:
            with contextlib.suppress(OSError):
                proc.kill()
            proc.wait()

    def _wait(self, timeout_s: float, *, watch: bool = True) -> int | None:
        """The writer's exit code, or None if it is still running after ``timeout_s``
        (or, with ``watch``, after ``CLOSE_STALL_S`` without progress)."""
        if self._writer is None:
            return 0
        deadline = time.monotonic() + timeout_s
        progress = (self.rings.get("writer_beat"), time.monotonic())
        while True:
            code = self._writer.poll()
            if code is not None:
                return code
            now = time.monotonic()
            if now >= deadline:
                return None
            if watch:
                beat = self.rings.get("writer_beat")
                if beat != progress[0]:
                    progress = (beat, now)
                elif now - progress[1] >= CLOSE_STALL_S:
                    return None
            time.sleep(0.005)

    def _count_lost(self) -> None:
        """Samples stored in the ring that are not in the file (a writer that failed)."""
        from tankctl.log.recover import samples_in

        if self.log is None:
            return
        try:
            in_file = samples_in(self.log.path)
        except Exception:  # unreadable: what the writer took is the best guess
            in_file = self.rings.get("sample_r")
        self.lost = max(0, self.rings.get("sample_w") - in_file)

    def _finish_after_death(self) -> None:
        """The writer died: finish the file here with what happened since (exit path), and
        count the samples that never reached it."""
        from tankctl.log.recover import Note, recover_in_place, samples_in

        if self.log is None:  # no file to finish
            return
        if not wait_for_writer(self.log.path, 5.0):
            self.lost = max(0, self.rings.get("sample_w") - self.rings.get("sample_r"))
            return
        # Events and samples the loop stored that the dead writer never took: they belong
        # in the file (what it took but had not written is lost with it).
        left = [(self.wall0_ns + s_to_ns(ev.t_s), ev) for _, ev in self.rings.drain_events()]
        after = left + self._after_death
        rescued = self._rescue_samples()
        try:
            in_file = samples_in(self.log.path) + len(rescued)
        except Exception:
            in_file = self.rings.get("sample_r")
        self.lost = max(0, self.rings.get("sample_w") - in_file)
        notes = [Note(ns, ev.kind, ev.message, dict(ev.details)) for ns, ev in after]
        lost = {
            "lost": self.lost,
            "samples_in_log": in_file,
            "rescued_from_ring": len(rescued),
            "writer_pid": self.pid,
        }
        logged = next((n for n in notes if n.kind == "fault" and n.message == self._failed), None)
        if logged is not None:  # the loop logged it: one event, with the counts
            logged.details.update(lost)
        else:
            # Before what the loop did once it knew (its exit path's STOPPED comes after).
            at_ns = after[0][0] - 1 if after else time.time_ns()
            notes.insert(0, Note(at_ns, "fault", self._failed or "log writer died", lost))
        with contextlib.suppress(Exception):  # the raw file stays; the exit code says why
            recover_in_place(self.log.path, notes, rescued)

    def _rescue_samples(self) -> list[tuple[int, bytes]]:
        """The samples still in the ring (the writer is dead: this process is the only
        reader now), as (log time, JSON) for the finished file."""
        from tankctl.log.schema import SAMPLE_INDEX, MessageEncoder, Sample

        k_at = SAMPLE_INDEX["k"]
        enc = MessageEncoder()
        out = []
        while batch := self.rings.drain(4096):
            for item in batch:
                out.append((self.wall0_ns + item[k_at] * self.period_ns, enc.encode(Sample(*item))))
        return out


_F64 = struct.Struct("<d")
_I64 = struct.Struct("<q")


def _float_bits(value: float) -> int:
    """A float in an int64 header field (its bits)."""
    bits: int = _I64.unpack(_F64.pack(value))[0]
    return bits


def bits_float(bits: int) -> float:
    value: float = _F64.unpack(_I64.pack(bits))[0]
    return value


def _how(code: int) -> str:
    """A child's ``Popen.returncode``: negative is the signal that ended it (POSIX)."""
    if code < 0:
        try:
            return f"was killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"was killed by signal {-code}"
    return f"exited with code {code}"
