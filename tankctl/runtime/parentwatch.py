"""The loop process notices that its supervisor died.

The supervisor is the one that drives 0 V if the loop dies; if the supervisor is
killed alone (``kill -9 <supervisor>``), nobody would watch the loop, and a loop
killed later would leave the pump at its last voltage. So the loop stops itself,
at 0 V, as soon as it sees its supervisor gone:

- Linux: ``prctl(PR_SET_PDEATHSIG, SIGUSR2)``: the kernel signals the loop the
  moment the supervisor dies; the handler asks ``gone()`` (the signal also comes when
  the thread that forked ends while others of its process live on: then the
  parent is still there, and a second signal comes when it really ends);
- everywhere: ``gone()`` polled by the loop every few cycles: on POSIX the parent
  pid changes when the parent dies (one ``getppid`` call, ~0.1 µs); on Windows
  a SYNCHRONIZE handle to the supervisor process is signalled when it ends.

``pid_alive`` is the same question for any pid (stale heartbeat/register files).
"""

from __future__ import annotations

import os
import sys

PR_SET_PDEATHSIG = 1
_SYNCHRONIZE = 0x00100000
_PROCESS_QUERY_LIMITED_INFORMATION = 0x1000
_WAIT_TIMEOUT = 0x102
_STILL_ACTIVE = 259


def death_signal() -> int | None:
    """The signal the kernel sends when the parent dies (Linux), None elsewhere."""
    if sys.platform == "linux":
        import signal

        return int(signal.SIGUSR2)
    else:
        return None


def arm_death_signal() -> bool:
    """Linux: have the kernel send ``death_signal()`` to this process when its parent
    dies (ignored until the run installs its handler). False where there is no such
    thing (other systems, no libc)."""
    signum = death_signal()
    if signum is None:
        return False
    import ctypes
    import signal

    signal.signal(signum, signal.SIG_IGN)  # its default action would end the process
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return bool(libc.prctl(PR_SET_PDEATHSIG, signum, 0, 0, 0) == 0)
    except (OSError, AttributeError):
        return False


class ParentWatch:
    """``gone()``: has the supervisor (pid ``supervisor_pid``) ended?"""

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
