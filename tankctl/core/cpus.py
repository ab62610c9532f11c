"""Which CPU the real-time loop takes, and which its helper processes get (``--realtime``)."""

from __future__ import annotations

from collections.abc import Iterable


def loop_cpu(cpus: Iterable[int]) -> int:
    """The loop is pinned to the highest CPU it may run on (CPU 0 takes most interrupts)."""
    return max(cpus)


def helper_cpus(cpus: Iterable[int]) -> set[int] | None:
    """The CPUs for the log writer and the console's view process: all but the loop's;
    None when there is only one (nothing to keep apart)."""
    allowed = set(cpus)
    if len(allowed) < 2:
        return None
    return allowed - {loop_cpu(allowed)}
