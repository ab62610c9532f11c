"""The heartbeat watchdog relay in the pump's enable (hardware/wiring.md, docs/safety.md).

An E Series AO keeps its last voltage when the PC, the driver or tankctl stops.
The relay K1 in the VFD's enable is held only while a heartbeat line toggles; the
loop thread toggles it once per cycle, right after a successful AO write
(``HeartbeatRelay.edge``), so a hung law, a stalled driver, a frozen or killed
process all stop the edges and K1 drops after its timeout.

Two kinds: the virtual tank's model (``SimRelay``, on the run's clock, so it holds
at ``--speed N`` and across a freeze) and the DAQmx heartbeat line
(``tankctl.hal.daqmx.heartbeat``). A rig without one has ``relay = None``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from enum import StrEnum
from typing import Protocol


class RelayState(StrEnum):
    """What is known of the relay (``/tank/state``'s ``relay``, the console)."""

    OFF = "off"
    """No heartbeat on this rig: the pump's enable does not depend on tankctl."""
    HELD = "held"
    """The relay holds the pump's enable (the sim knows; a rig reads it back)."""
    TOGGLING = "toggling"
    """The line toggles; the relay is not read back (no ``readback_line``)."""
    DROPPED = "dropped"
    """The relay dropped: the pump has no power until it is re-armed."""


class HeartbeatRelay(Protocol):
    """The heartbeat line and what is known of its relay. Only the loop thread calls
    ``edge``; ``stop`` comes last on every way out (after 0 V)."""

    name: str
    """For events and messages, e.g. 'heartbeat relay on Dev1/port0/line0'."""
    timeout_s: float

    @property
    def state(self) -> RelayState: ...

    def edge(self) -> bool:
        """Toggle the line (one edge). False when the relay is known to have dropped."""

    def drop_detail(self) -> str:
        """Why and when it dropped, one line (after ``edge`` returned False)."""

    def readback(self) -> bool | None:
        """Does the relay hold now? None: it cannot be read (no readback line)."""

    def rearm(self) -> str | None:
        """Re-arm after a drop (the operator's acknowledge): None when it holds again,
        else why not (one line)."""

    def stop(self) -> None:
        """Drive the line low and release it."""


def relay_of(rig: object) -> HeartbeatRelay | None:
    """The rig's heartbeat relay once it is open (None: none on this rig, or a test
    double that has none)."""
    relay = getattr(rig, "relay", None)
    return relay if relay is not None and hasattr(relay, "edge") else None


class SimRelay:
    """The virtual tank's watchdog relay, on the run's clock (ns since the start).

    The plant asks ``powered(step_start_ns)`` for every step it integrates: once a step
    starts at or after ``last edge + timeout`` the relay has dropped, and it stays dropped
    until re-armed. The plant catches up in whole periods after a freeze (SIGSTOP),
    so it sees the drop at the time it happened, not when the loop resumed.

    An edge is dated by ``clock`` (the run's clock: real, scaled or virtual) when it
    happens, so a cycle that wrote late (a slow read) dates its edge late too, as K1
    would see it; without a clock, at the cycle's deadline.
    """

    def __init__(
        self,
        timeout_s: float,
        clock: Callable[[], int] | None = None,
        mirror: Callable[[], None] | None = None,
    ):
        self.name = "heartbeat relay (virtual tank)"
        self._mirror = mirror
        """Told of every edge: the relay's file outside the process (``hal.sim.relayfile``)."""
        self.timeout_s = timeout_s
        self._timeout_ns = round(timeout_s * 1e9)
        self._clock = clock
        self._origin_ns: int | None = None
        self.last_edge_ns = 0
        """Run time of the last edge; opening the rig arms the relay at t = 0."""
        self.now_ns = 0
        """The cycle's deadline (the plant's read)."""
        self.dropped_at_ns: int | None = None
        self.edges = 0
        self._drop_ns = self._timeout_ns

    @property
    def state(self) -> RelayState:
        return RelayState.DROPPED if self.dropped_at_ns is not None else RelayState.HELD

    def powered(self, step_start_ns: int) -> bool:
        """Does the pump have power for the plant step starting at this time?"""
        if self.dropped_at_ns is not None:
            return step_start_ns < self.dropped_at_ns
        if step_start_ns < self._drop_ns:
            return True
        self.dropped_at_ns = self._drop_ns
        return False

    def sync(self, t_ns: int) -> None:
        """The plant was read at run time ``t_ns`` (the first read fixes the clock's origin)."""
        self.now_ns = t_ns
        if self._origin_ns is None and self._clock is not None:
            self._origin_ns = self._clock() - t_ns

    def _now(self) -> int:
        if self._clock is None or self._origin_ns is None:
            return self.now_ns
        return max(self.now_ns, self._clock() - self._origin_ns)

    def edge(self) -> bool:
        if self.dropped_at_ns is not None:
            return False
        now = self._now()
        if now >= self._drop_ns:  # this edge came too late: K1 had already dropped
            self.dropped_at_ns = self._drop_ns
            return False
        self.edges += 1
        self.last_edge_ns = now
        self._drop_ns = now + self._timeout_ns
        if self._mirror is not None:
            self._mirror()
        return True

    def readback(self) -> bool:
        """The model always knows (``tankctl check --heartbeat`` on the virtual tank)."""
        return self.dropped_at_ns is None and self._now() < self._drop_ns

    def drop_detail(self) -> str:
        at = self.dropped_at_ns
        when = f"at {at / 1e9:.3f} s" if at is not None else "(not dropped)"
        return (
            f"{self.name} dropped {when}: no heartbeat edge for {self.timeout_s:g} s "
            f"(last at {self.last_edge_ns / 1e9:.3f} s); the pump has no power"
        )

    def rearm(self) -> str | None:
        self.dropped_at_ns = None
        self.last_edge_ns = now = self._now()
        self._drop_ns = now + self._timeout_ns
        return None

    def stop(self) -> None:
        """Nothing to release: without edges the modelled relay drops after its timeout."""


def dropped_at_s(relay: HeartbeatRelay) -> float:
    """The run time the relay dropped at, NaN when not known (a rig reads only its state)."""
    at = getattr(relay, "dropped_at_ns", None)
    return at / 1e9 if isinstance(at, int) else math.nan
