"""The log file's lock between the loop process and its log writer process.

The writer holds an exclusive ``flock`` on the log for as long as the file is open
in it (``lock_log``, taken by the loop's process and inherited with the file; a
killed writer releases it with its last descriptor; on Windows a byte-range lock
the writer takes, ``hold_on_windows``), so the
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

__all__ = ["CLOSE_TIMEOUT_S", "file_holders", "hold_on_windows", "lock_log", "wait_for_writer"]

CLOSE_TIMEOUT_S = 30.0
"""How long the loop's exit path waits for the writer to finish the file."""


_FAR_BYTE = 1 << 40
"""Windows: the byte locked (far beyond any log's end, so no reader is ever refused)."""


def lock_log(log: RunLog) -> None:
    """POSIX: hold an exclusive flock on the log file for as long as the file is open in
    this process or the writer process it is handed to (a killed writer releases it with
    its last descriptor). Windows: the writer process locks it itself (``hold_on_windows``)."""
    if sys.platform != "win32":
        import fcntl

        try:
            fd = log.fileno()
        except (OSError, ValueError):  # a stream that is not a file (tests' failing streams)
            return
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)


def hold_on_windows(fd: int) -> None:
    """In the writer process on Windows (no flock): lock one byte far beyond the end of
    the file on the handed-over handle; the system releases it when the writer ends.
    Between the writer's start and this call a loop that dies is not waited for (a gap
    of the interpreter's start; POSIX has none: the flock is inherited)."""
    if sys.platform == "win32":
        import msvcrt

        here = os.lseek(fd, 0, os.SEEK_CUR)
        try:
            os.lseek(fd, _FAR_BYTE, os.SEEK_SET)
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
        finally:
            os.lseek(fd, here, os.SEEK_SET)


def _windows_free(path: Path) -> bool | None:
    """Windows: True when no writer holds the far byte, None if the file cannot be read."""
    if sys.platform == "win32":
        import msvcrt

        try:
            fd = os.open(path, os.O_RDONLY)
        except OSError:
            return None
        try:
            os.lseek(fd, _FAR_BYTE, os.SEEK_SET)
            try:
                msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
            except OSError:
                return False
            msvcrt.locking(fd, msvcrt.LK_UNLCK, 1)
            return True
        finally:
            os.close(fd)
    else:
        return None


def wait_for_writer(
    path: Path, timeout_s: float = CLOSE_TIMEOUT_S, *, kill_stalled: bool = False
) -> bool:
    """Wait until no process holds the log's flock (its writer has drained, flushed and
    exited). False after ``timeout_s``, or when locks are not available.

    ``kill_stalled`` (the supervisor, after the loop died): a writer that is stopped
    (SIGSTOP), or still holds the file at the timeout, is killed and waited for a little
    longer, so none is left behind to write into the file after it was finished."""
    if sys.platform == "win32":
        deadline = time.monotonic() + timeout_s
        while True:
            free = _windows_free(path)
            if free is None:
                return False
            if free:
                return True
            if time.monotonic() >= deadline:
                return False  # no /proc there: a stalled writer is not found and killed
            time.sleep(0.01)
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
