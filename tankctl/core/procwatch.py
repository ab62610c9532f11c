"""Is another process still there? (no tankctl imports: the log writer uses it too)

``ParentWatch(pid).gone()``: has the process that started this one ended? On
POSIX the parent pid changes when the parent dies (one ``getppid`` call,
~0.1 µs); on Windows a SYNCHRONIZE handle to it is signalled when it ends.
``pid_alive`` is the same question for any pid (stale heartbeat/register files).
"""

from __future__ import annotations

import os
import sys

_SYNCHRONIZE = 0x00100000
_PROCESS_QUERY_LIMITED_INFORMATION = 0x1000
_WAIT_TIMEOUT = 0x102
_STILL_ACTIVE = 259


class ParentWatch:
    """``gone()``: has the parent (pid ``supervisor_pid``: the supervisor of a loop, the
    loop of its log writer) ended?"""

    def __init__(self, supervisor_pid: int):
        self.pid = supervisor_pid
        self._handle: int | None = None
        if sys.platform == "win32":
            import _winapi

            try:
                self._handle = _winapi.OpenProcess(_SYNCHRONIZE, False, supervisor_pid)
            except OSError:
                self._handle = None  # already gone (or never ours): gone() says so

    def gone(self) -> bool:
        if sys.platform == "win32":
            if self._handle is None:
                return True
            import _winapi

            return bool(_winapi.WaitForSingleObject(self._handle, 0) != _WAIT_TIMEOUT)
        else:
            return os.getppid() != self.pid

    def why(self) -> str:
        return f"the supervisor (pid {self.pid}) died: nobody would drive 0 V if this loop died"


def pid_alive(pid: int) -> bool:
    """Is there a process with this pid (on Windows: one still running)?"""
    if pid <= 0:
        return False
    if sys.platform == "win32":
        import _winapi

        try:
            handle = _winapi.OpenProcess(_PROCESS_QUERY_LIMITED_INFORMATION, False, pid)
        except OSError:
            return False
        try:
            return bool(_winapi.GetExitCodeProcess(handle) == _STILL_ACTIVE)
        finally:
            _winapi.CloseHandle(handle)
    else:
        try:
            os.kill(pid, 0)  # POSIX: signal 0 only checks (on Windows os.kill would terminate)
        except ProcessLookupError:
            return False
        except PermissionError:
            return True  # someone else's live process
        return True
