"""The log file's lock between the loop process and its log writer process.

The writer holds an exclusive ``flock`` on the log for as long as the file is open
in it (``lock_log``; a killed writer releases it with its last descriptor), so the
loop's exit path and the supervisor know when it has drained, flushed and exited
(``wait_for_writer``). The supervisor's wait also kills a writer that is stopped or
never finishes (``file_holders``: only processes with the log open for writing), so
none is left behind to write into a file that was finished without it.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from tankctl.log.writer import RunLog

__all__ = ["CLOSE_TIMEOUT_S", "file_holders", "lock_log", "wait_for_writer"]

CLOSE_TIMEOUT_S = 30.0
"""How long the loop's exit path waits for the writer to finish the file."""


def lock_log(log: RunLog) -> None:
    """Hold an exclusive flock on the log file for as long as the file is open in this
    process or a fork of it (a killed writer releases it with its last descriptor)."""
    if sys.platform != "win32":  # no writer process there (no fork): nothing to wait for
        import fcntl

        try:
            fd = log.fileno()
        except (OSError, ValueError):  # a stream that is not a file (tests' failing streams)
            return
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)


def wait_for_writer(
    path: Path, timeout_s: float = CLOSE_TIMEOUT_S, *, kill_stalled: bool = False
) -> bool:
    """Wait until no process holds the log's flock (its writer has drained, flushed and
    exited). False after ``timeout_s``, or when locks are not available.

    ``kill_stalled`` (the supervisor, after the loop died): a writer that is stopped
    (SIGSTOP), or still holds the file at the timeout, is killed and waited for a little
    longer, so none is left behind to write into the file after it was finished."""
    if sys.platform == "win32":
        return False
    else:
        import fcntl

        try:
            fd = os.open(path, os.O_RDONLY)
        except OSError:
            return False
        try:
            deadline = time.monotonic() + timeout_s
            next_look = time.monotonic() + 0.2
            killed = False
            while True:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    now = time.monotonic()
                    if kill_stalled and not killed and (now >= deadline or now >= next_look):
                        next_look = now + 0.5
                        for pid, state in file_holders(path):
                            if now >= deadline or state in "Tt":  # stopped, or out of time
                                with contextlib.suppress(OSError):
                                    os.kill(pid, signal.SIGKILL)
                                    killed = True
                        if killed:
                            deadline = max(deadline, now + 5.0)
                    if time.monotonic() >= deadline:
                        return False
                    time.sleep(0.01)
                    continue
                fcntl.flock(fd, fcntl.LOCK_UN)
                return True
        finally:
            os.close(fd)


def file_holders(path: Path) -> list[tuple[int, str]]:
    """(pid, state letter) of every other process with ``path`` open for writing (Linux
    ``/proc``; elsewhere none are found). A reader of the file (a viewer, ``tail``) is
    never among them."""
    proc = Path("/proc")
    if not proc.is_dir():
        return []
    try:
        target = path.resolve()
    except OSError:
        return []
    found = []
    me = os.getpid()
    for entry in proc.iterdir():
        if not entry.name.isdigit() or int(entry.name) == me:
            continue
        try:
            fds = list((entry / "fd").iterdir())
        except OSError:
            continue
        for fd in fds:
            try:
                if Path(os.readlink(fd)) != target or not _open_for_writing(entry, fd.name):
                    continue
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            found.append((int(entry.name), stat.rsplit(")", 1)[1].split()[0]))
            break
    return found


def _open_for_writing(proc_entry: Path, fd: str) -> bool:
    for line in (proc_entry / "fdinfo" / fd).read_text().splitlines():
        if line.startswith("flags:"):
            return int(line.split()[1], 8) & 3 != os.O_RDONLY  # O_ACCMODE: the access mode
    return False
