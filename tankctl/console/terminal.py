"""Raw keys from the terminal, in their own thread, never blocking the loop.

POSIX: the terminal goes to cbreak mode (no echo, no line buffering; ISIG stays
on, so Ctrl-C is still SIGINT, the safe stop). Ctrl-Z and Ctrl-\\ are switched
off while the console runs: suspending the loop would leave the pump at its
last voltage, and SIGQUIT would kill it without writing 0 V. The saved mode is
restored on every exit path (``stop``, and ``atexit`` as a backstop). Windows:
``msvcrt`` polling; the console mode is not changed, so there is nothing to
restore.

A process that is not in the terminal's foreground process group must not
touch it (reading would stop the whole process with SIGTTIN): ``is_foreground``.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import sys
import threading
from collections.abc import Callable
from typing import Any

from tankctl.core.tty import is_foreground, tty_fd

_CSI_KEYS = {
    "A": "up",
    "B": "down",
    "C": "right",
    "D": "left",
    "H": "home",
    "F": "end",
    "5~": "pgup",
    "6~": "pgdn",
    "3~": "delete",
    "1~": "home",
    "4~": "end",
}
_CONTROL_KEYS = {
    "\r": "enter",
    "\n": "enter",
    "\x7f": "backspace",
    "\x08": "backspace",
    "\x1a": "ctrl-z",
    "\x1c": "ctrl-\\",
    "\x03": "ctrl-c",
    "\t": "tab",
}
# msvcrt.getwch: arrows and paging come as '\x00' or '\xe0' then a code.
WINDOWS_KEYS = {"H": "up", "P": "down", "K": "left", "M": "right", "I": "pgup", "Q": "pgdn"}


def decode(data: str) -> list[str]:
    """Bytes from a terminal (already text) → key names or single characters.

    An escape sequence cut off at the end of ``data`` is taken as Esc: cbreak
    reads deliver a sequence whole in practice, and Esc only cancels a prompt.
    """
    keys: list[str] = []
    i, n = 0, len(data)
    while i < n:
        ch = data[i]
        if ch == "\x1b":
            if i + 1 < n and data[i + 1] in "[O":
                j = i + 2
                while j < n and not ("\x40" <= data[j] <= "\x7e"):
                    j += 1
                if j >= n:
                    keys.append("esc")
                    break
                body = data[i + 2 : j + 1]
                final = body[-1]
                params = body[:-1].split(";")[0]  # drop modifiers: shift-up is up
                name = _CSI_KEYS.get(params + final if final == "~" else final)
                if name:
                    keys.append(name)
                i = j + 1
                continue
            keys.append("esc")
            i += 1
            continue
        if ch in _CONTROL_KEYS:
            keys.append(_CONTROL_KEYS[ch])
        elif ch.isprintable():
            keys.append(ch)
        i += 1
    return keys


class KeyReader:
    """Calls ``on_key(name)`` from its own thread for every key typed on ``stdin``."""

    def __init__(self, on_key: Callable[[str], None], stdin: Any = None, *, cbreak: bool = True):
        """``cbreak``: put the terminal in cbreak mode (False: another process did, e.g.
        the loop's process for the console's view process, which only reads)."""
        self.cbreak = cbreak
        self.on_key = on_key
        self.stdin = stdin if stdin is not None else sys.stdin
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._saved: Any = None
        self._fd = -1

    def start(self) -> None:
        if sys.platform == "win32":
            target = self._run_windows
        else:
            if self.cbreak:
                self.enter()
            else:
                self._fd = self.stdin.fileno()
            target = self._run_posix
        self._thread = threading.Thread(target=target, name="tankctl-keys", daemon=True)
        self._thread.start()

    def enter(self) -> None:
        """The terminal in cbreak mode without a thread: another process reads the keys
        (``console.writerconsole``); ``restore`` puts it back. Nothing to do on Windows."""
        if sys.platform != "win32":
            self._fd = self.stdin.fileno()
            self._enter_cbreak()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=1)
        self.restore()

    # --- POSIX ---------------------------------------------------------------------------------

    def _enter_cbreak(self) -> None:
        if sys.platform != "win32":
            import termios

            fd = self._fd
            self._saved = termios.tcgetattr(fd)
            atexit.register(self.restore)
            mode = termios.tcgetattr(fd)
            mode[3] &= ~(termios.ECHO | termios.ICANON)  # lflag; ISIG stays: Ctrl-C → SIGINT
            cc = mode[6]
            cc[termios.VMIN] = 1
            cc[termios.VTIME] = 0
            off = _vdisable(fd)
            for name in ("VSUSP", "VDSUSP", "VQUIT"):
                index = getattr(termios, name, None)
                if index is not None and index < len(cc):
                    cc[index] = off
            termios.tcsetattr(fd, termios.TCSANOW, mode)

    def restore(self) -> None:
        """Put the terminal back as it was. Safe to call more than once, from any path."""
        saved, self._saved = self._saved, None
        if saved is not None and sys.platform != "win32":
            import termios

            # A terminal that is gone (SSH dropped) has nothing left to restore.
            with contextlib.suppress(OSError, termios.error):
                termios.tcsetattr(self._fd, termios.TCSADRAIN, saved)
            atexit.unregister(self.restore)

    def _run_posix(self) -> None:
        import select

        fd = self._fd
        while not self._stop.is_set():
            try:
                ready, _, _ = select.select([fd], [], [], 0.1)
                if not ready:
                    continue
                data = os.read(fd, 256)
            except (OSError, ValueError):
                return
            if not data:
                return  # end of input (the terminal went away)
            for key in decode(data.decode("utf-8", errors="replace")):
                self.on_key(key)

    # --- Windows -------------------------------------------------------------------------------

    def _run_windows(self) -> None:  # pragma: no cover - exercised on Windows only
        import msvcrt

        getwch = getattr(msvcrt, "getwch")  # noqa: B009 - the stubs have it on win32 only
        kbhit = getattr(msvcrt, "kbhit")  # noqa: B009
        while not self._stop.is_set():
            if not kbhit():
                self._stop.wait(0.03)
                continue
            for key in windows_keys(getwch):
                self.on_key(key)


def windows_keys(getwch: Callable[[], str]) -> list[str]:
    """The key names for what ``msvcrt.getwch`` returns for one key press: a prefix
    (``\\x00`` or ``\\xe0``) then a scan code for arrows and function keys, else the
    character itself (the same names as the POSIX decoder gives)."""
    ch = getwch()
    if ch in ("\x00", "\xe0"):
        name = WINDOWS_KEYS.get(getwch())
        return [name] if name else []
    return decode(ch)


def _vdisable(fd: int) -> bytes:
    value = 0
    if sys.platform != "win32":
        try:
            value = os.fpathconf(fd, "PC_VDISABLE")
        except (OSError, ValueError, AttributeError):
            value = 0
    return bytes([value if 0 <= value < 256 else 0])


def console_possible(stdout: Any = None) -> bool:
    """The console can draw: stdout is a terminal this process may write to."""
    fd = tty_fd(stdout if stdout is not None else sys.stdout)
    return fd is not None and is_foreground(fd) and os.environ.get("TERM") != "dumb"


def keys_possible(stdin: Any = None) -> bool:
    """Keys can be read: stdin is a terminal and we are in its foreground process group."""
    fd = tty_fd(stdin if stdin is not None else sys.stdin)
    return fd is not None and is_foreground(fd)
