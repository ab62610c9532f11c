"""Operator commands as lines of text from a file or a FIFO (docs/console.md): ``--commands PATH``.

    setpoint 45        manual            manual 2.5       output 3.1
    auto               controller pid    ack              stop

One command a line, case-insensitive; blank lines and ``#`` comments are
skipped. A bad line never raises: it becomes an ``invalid`` command, which the
runtime logs as a refused operator action.

A FIFO is opened read-write so it never reports end-of-file between writers
(``echo stop > ctl`` from several shells in turn). A regular file is tailed
from its end at start (lines already in it are not replayed: an old ``stop``
must not end a new run); a missing file is created empty.
"""

from __future__ import annotations

import math
import os
import stat
import threading
from collections import deque
from pathlib import Path
from typing import Protocol

from tankctl.core.errors import UsageError
from tankctl.runtime.loop import Command

SOURCE = "file"
MAX_LINE = 200
READ_CHUNKS = 4
"""At most this many 4 KiB reads per poll: a flood is read a bit at a time."""
_NO_ARG = ("auto", "ack", "stop")


def parse_line(line: str, *, where: str = "", source: str = SOURCE) -> Command | None:
    """One line → a command; None for blank lines and comments."""
    text = line.split("#", 1)[0].strip()
    if not text:
        return None
    prefix = f"{where}: " if where else ""

    def invalid(why: str) -> Command:
        return Command("invalid", f"{prefix}{text[:60]!r}: {why}", source)

    if len(text) > MAX_LINE:
        return invalid(f"line longer than {MAX_LINE} characters")
    words = text.split()
    kind, args = words[0].lower(), words[1:]
    if kind in _NO_ARG:
        return Command(kind, None, source) if not args else invalid(f"{kind} takes no value")
    if kind == "controller":
        if len(args) != 1:
            return invalid("expected: controller NAME")
        return Command(kind, args[0].lower(), source)
    if kind in ("setpoint", "output", "manual"):
        if kind == "manual" and not args:
            return Command("manual", None, source)
        if len(args) != 1:
            unit = "PCT" if kind == "setpoint" else "VOLTS"
            return invalid(f"expected: {kind} {unit}")
        try:
            if not args[0].isascii():  # float() takes '٣٠' and '３０'; an operator means ASCII
                raise ValueError
            value = float(args[0])
        except ValueError:
            return invalid(f"{args[0]!r} is not a number")
        if not math.isfinite(value):
            return invalid(f"{args[0]!r} is not a finite number")
        return Command(kind, value, source)
    known = "setpoint, manual, output, auto, controller, ack, stop"
    return invalid(f"unknown command (known: {known})")


def prepare(path: str) -> Path:
    """Check (or create) the command file before any rig is opened; one-line errors."""
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        try:
            p.touch()
        except OSError as exc:
            raise UsageError(f"--commands {path}: cannot create it: {exc.strerror}") from None
        return p
    except OSError as exc:
        raise UsageError(f"--commands {path}: {exc.strerror}") from None
    if not (stat.S_ISFIFO(st.st_mode) or stat.S_ISREG(st.st_mode)):
        raise UsageError(f"--commands {path}: not a regular file or a FIFO")
    if not os.access(p, os.R_OK):
        raise UsageError(f"--commands {path}: not readable")
    return p


class Inbox(Protocol):
    """Where commands go: the loop's ``Commands``, or the command ring when the log
    writer process polls the file (``log.writerprocess.CommandSink``). ``put`` is False
    when the command was not taken within ``timeout`` (the inbox is full)."""

    def put(self, command: Command, timeout: float | None = None) -> bool: ...


class CommandFile:
    """Reads new lines from ``path`` and puts their commands into ``commands``."""

    def __init__(
        self,
        path: Path,
        commands: Inbox,
        *,
        interval_s: float = 0.1,
        wait_for_room: bool = True,
    ):
        """``wait_for_room``: ``poll`` waits while the inbox is full (its own thread);
        False: it keeps what the inbox refused for the next poll and returns at once (the
        log writer process, which must not stall its drains)."""
        self.path = path
        self.commands = commands
        self.interval_s = interval_s
        self.wait_for_room = wait_for_room
        self._backlog: deque[Command] = deque()
        """Commands read but not yet taken by a full inbox: nothing more is read until
        they are (so a flood waits in the FIFO, which then blocks its writer)."""
        self.lines = 0
        self._fd: int | None = None
        self._fifo = False
        self._pos = 0
        self._partial = b""
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def open(self) -> None:
        st = self.path.stat()
        self._fifo = stat.S_ISFIFO(st.st_mode)
        if self._fifo:
            # Read-write: we are a writer ourselves, so no EOF when the last writer leaves.
            # (FIFOs are POSIX: on Windows stat never says FIFO, O_NONBLOCK does not exist)
            self._fd = os.open(self.path, os.O_RDWR | getattr(os, "O_NONBLOCK", 0))
        else:
            self._fd = os.open(self.path, os.O_RDONLY)
            self._pos = st.st_size

    def poll(self) -> int:
        """Read what is there now; returns how many commands were put."""
        if self._fd is None:
            return 0
        n = self._hand_over()
        if self._backlog:
            return n
        data = self._read()
        if not data:
            return n
        data = self._partial + data
        *lines, self._partial = data.split(b"\n")
        if len(self._partial) > 4 * MAX_LINE:  # no newline in sight: refuse, resync
            lines.append(self._partial)
            self._partial = b""
        for raw in lines:
            self.lines += 1
            cmd = parse_line(
                raw.decode("utf-8", errors="replace"), where=f"{self.path.name}:{self.lines}"
            )
            if cmd is not None:
                self._backlog.append(cmd)
        return n + self._hand_over()

    def _hand_over(self) -> int:
        """Put the backlog into the inbox, oldest first, while it takes them. With
        ``wait_for_room`` a full inbox is waited for: a flood waits here (and in the FIFO
        behind us), never in the loop."""
        n = 0
        backlog = self._backlog
        while backlog:
            if self.commands.put(backlog[0], timeout=self.interval_s if self.wait_for_room else 0):
                backlog.popleft()
                n += 1
            elif not self.wait_for_room or self._stop.is_set():
                break
        return n

    def _read(self) -> bytes:
        assert self._fd is not None
        if self._fifo:
            chunks = []
            while True:
                try:
                    chunk = os.read(self._fd, 4096)
                except BlockingIOError:
                    break
                if not chunk:
                    break
                chunks.append(chunk)
                if len(chunks) >= READ_CHUNKS:  # the rest stays in the FIFO for next time
                    break
            return b"".join(chunks)
        size = os.fstat(self._fd).st_size
        if size < self._pos:  # truncated: start again from the top
            self._pos = 0
            self._partial = b""
        if size == self._pos:
            return b""
        os.lseek(self._fd, self._pos, os.SEEK_SET)  # not pread: Windows has none
        data = os.read(self._fd, min(size - self._pos, READ_CHUNKS * 4096))
        self._pos += len(data)
        return data

    def start(self) -> None:
        self.open()
        self._thread = threading.Thread(target=self._run, name="tankctl-commands", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(self.interval_s):
            try:
                self.poll()
            except OSError as exc:
                self.commands.put(Command("invalid", f"{self.path}: read failed: {exc}", SOURCE))
                return

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2)
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
