"""The console's keys, read in the view process (docs/console.md).

The view process (``console.view``) draws the frames the log writer sends; it also
reads the keyboard (a thread of its own: ``console.terminal.KeyReader``, POSIX
``select`` or Windows ``msvcrt``) and turns keys into commands in the run's
command ring, which it attaches to by name (``core.sharedmem``). So the loop's
process reads no key and the writer only drains and sends snapshots.

What the operator is typing (the input line, its notice, the help) is this
process's own state: it is put on every frame before it is drawn (``dress``).
Commands go into the ring in order; what the ring refuses (32 wait for the loop)
waits here, up to ``COMMANDS_PENDING`` (then keys are refused with a notice): the
same bounds as the loop's own inbox. Ctrl-C as a key (where the terminal does not
make it SIGINT) is sent to the loop as SIGINT, its own Ctrl-C path.
"""

from __future__ import annotations

import math
import os
import signal
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from tankctl.console.keys import Current, KeyHandler, Limits
from tankctl.console.snapshot import Snapshot, Static
from tankctl.log.ring import KEYS, Rings
from tankctl.log.writerprocess import CommandSink
from tankctl.runtime.loop import COMMANDS_PENDING, Command


@dataclass(frozen=True)
class KeysSpec:
    """Where the view's keys come from and go: the terminal's input (a descriptor the
    view inherits; -1 on Windows, where ``msvcrt`` reads the console), the run's shared
    block and the loop's pid (for Ctrl-C)."""

    fd: int
    block: str
    size: int
    loop_pid: int

    def argv(self) -> list[str]:
        return ["--keys", str(self.fd), self.block, str(self.size), str(self.loop_pid)]

    @classmethod
    def from_argv(cls, argv: list[str]) -> KeysSpec | None:
        if "--keys" not in argv:
            return None
        i = argv.index("--keys")
        fd, block, size, pid = argv[i + 1 : i + 5]
        return cls(int(fd), block, int(size), int(pid))


class ViewKeys:
    """Keys → commands, in the view process. Thread-safe: the key thread calls ``key``,
    the drawing thread ``seen`` and ``dress``."""

    def __init__(
        self,
        static: Static,
        sink: CommandSink,
        loop_pid: int,
        *,
        now: Callable[[], float] = time.monotonic,
    ) -> None:
        self.sink = sink
        self.loop_pid = loop_pid
        self.handler = KeyHandler(
            Limits.of(static),
            now=now,
        )
        self.refused = 0
        """Commands refused because COMMANDS_PENDING were already waiting."""
        self._current = Current(setpoint_pct=math.nan, manual_u_v=0.0, mode="AUTO")
        self._backlog: deque[Command] = deque()
        self._lock = threading.Lock()

    @classmethod
    def attach(cls, spec: KeysSpec, static: Static) -> ViewKeys:
        rings = Rings.attach(spec.block, spec.size)
        return cls(static, CommandSink(rings, KEYS), spec.loop_pid)

    def key(self, key: str) -> None:
        if key == "ctrl-c":  # only seen where the terminal does not turn it into SIGINT
            os.kill(self.loop_pid, signal.SIGINT)  # the loop's own Ctrl-C path (exit 130)
            return
        with self._lock:
            for cmd in self.handler.feed(key, self._current):
                if len(self._backlog) >= COMMANDS_PENDING:
                    self.refused += 1
                    self.handler.notice = "too many commands waiting: key ignored"
                    continue
                self._backlog.append(cmd)
            self._hand_over()

    def seen(self, snap: Snapshot) -> None:
        """A frame arrived: what the keys act on now; the waiting commands offered again."""
        with self._lock:
            self._current = Current(
                setpoint_pct=snap.setpoint_pct, manual_u_v=snap.manual_u_v, mode=snap.mode
            )
            self._hand_over()

    def dress(self, snap: Snapshot) -> Snapshot:
        """The frame with this process's input line on it."""
        with self._lock:
            return snap.with_view(
                prompt=self.handler.prompt_line(),
                notice=self.handler.notice,
                details=self.handler.details,
                keys=True,
            )

    def _hand_over(self) -> None:
        """Oldest first, while the ring takes them (it refuses when 32 wait)."""
        backlog = self._backlog
        while backlog and self.sink.put(backlog[0]):
            backlog.popleft()


def keys_input(spec: KeysSpec) -> Any:
    """The terminal's input as the key reader wants it (POSIX: the inherited descriptor;
    Windows: None, ``msvcrt`` reads the console)."""
    if spec.fd < 0:
        return None
    return os.fdopen(spec.fd, "rb", buffering=0, closefd=False)
