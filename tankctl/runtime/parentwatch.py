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

import sys

from tankctl.core.procwatch import ParentWatch, pid_alive

__all__ = ["PR_SET_PDEATHSIG", "ParentWatch", "arm_death_signal", "death_signal", "pid_alive"]

PR_SET_PDEATHSIG = 1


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
