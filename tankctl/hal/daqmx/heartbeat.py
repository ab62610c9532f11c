"""The heartbeat line of the watchdog relay K1 (hardware/wiring.md), through NI-DAQmx.

One software-timed digital output line, toggled by the loop thread once per
cycle right after the AO write (``edge``): one on-demand write of a task
started once. Never a counter output or a hardware-timed pulse train: those
keep toggling when the PC, the driver or tankctl dies, and K1 would hold.

With ``readback_line`` (a DI on K1's auxiliary NO contact, 1 while K1 holds) the
relay is read after every edge: K1 has ``timeout_s`` from the first edge to pick
up, and once it has, one reading of 0 is a drop. Without it the line toggles and
the state is ``toggling``: tankctl cannot see the relay.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from contextlib import suppress

from tankctl.config import DaqmxHeartbeat
from tankctl.core.errors import WriteError
from tankctl.hal.daqmx.driver import DaqmxError, DiLine, DoLine, Driver
from tankctl.hal.relay import RelayState


class HeartbeatWriteError(WriteError):
    """The heartbeat line could not be written or read back (fatal: K1 will drop)."""


class DaqmxRelay:
    """``HeartbeatRelay`` over one DO line (and optionally one DI line)."""

    def __init__(
        self,
        cfg: DaqmxHeartbeat,
        do: DoLine,
        di: DiLine | None,
        now_ns: Callable[[], int] = time.perf_counter_ns,
    ):
        self.cfg = cfg
        self.name = f"heartbeat relay on {cfg.line}"
        self.timeout_s = cfg.timeout_s
        self._timeout_ns = round(cfg.timeout_s * 1e9)
        self._do: DoLine | None = do
        self._di = di
        self._now = now_ns
        self._high = False
        self.edges = 0
        self._armed_ns: int | None = None
        """When the edges (re)started: K1 has the timeout from then to pick up."""
        self._seen_held = False
        self._dropped: str | None = None

    @classmethod
    def open(cls, driver: Driver, cfg: DaqmxHeartbeat, io_timeout_s: float) -> DaqmxRelay:
        """Open the line low (K1 not yet held) and the readback; raises DaqmxError."""
        do = driver.open_do(cfg.line, io_timeout_s)
        try:
            do.write(False)
            di = driver.open_di(cfg.readback_line, io_timeout_s) if cfg.readback_line else None
        except BaseException:
            with suppress(DaqmxError):
                do.close()
            raise
        return cls(cfg, do, di)

    @property
    def state(self) -> RelayState:
        if self._dropped is not None:
            return RelayState.DROPPED
        if self._di is None:
            return RelayState.TOGGLING
        return RelayState.HELD if self._seen_held else RelayState.TOGGLING

    def edge(self) -> bool:
        do = self._do
        if self._dropped is not None or do is None:
            return False
        self._high = high = not self._high
        try:
            do.write(high)
        except DaqmxError as exc:
            raise HeartbeatWriteError(f"{self.name}: {exc}") from None
        self.edges += 1
        di = self._di
        if di is None:
            return True
        now = self._now()
        if self._armed_ns is None:
            self._armed_ns = now
        try:
            held = di.read()
        except DaqmxError as exc:
            raise HeartbeatWriteError(
                f"{self.name}: readback {self.cfg.readback_line}: {exc}"
            ) from None
        if held:
            self._seen_held = True
            return True
        if self._seen_held:
            self._dropped = f"readback {self.cfg.readback_line} reads 0: K1 dropped"
        elif now - self._armed_ns >= self._timeout_ns:
            self._dropped = (
                f"readback {self.cfg.readback_line} still 0 {self.timeout_s:g} s after the "
                "first edge: K1 did not pick up"
            )
        else:
            return True  # still picking up
        return False

    def readback(self) -> bool | None:
        di = self._di
        if di is None:
            return None
        try:
            return di.read()
        except DaqmxError as exc:
            raise HeartbeatWriteError(
                f"{self.name}: readback {self.cfg.readback_line}: {exc}"
            ) from None

    def drop_detail(self) -> str:
        return f"{self.name} dropped ({self._dropped}); the pump has no enable"

    def rearm(self) -> str | None:
        if self._dropped is None:
            return None
        # The edges start again; K1 gets its timeout to pick up (or the next edge trips).
        self._dropped = None
        self._seen_held = False
        self._armed_ns = None
        return None

    def stop(self) -> None:
        """Drive the line low and close it (then the readback): last on every way out."""
        problems: list[str] = []
        do, self._do = self._do, None
        if do is not None:
            try:
                do.write(False)
            except DaqmxError as exc:
                problems.append(f"driving {self.cfg.line} low: {exc}")
            try:
                do.close()
            except DaqmxError as exc:
                problems.append(f"closing {self.cfg.line}: {exc}")
        di, self._di = self._di, None
        if di is not None:
            try:
                di.close()
            except DaqmxError as exc:
                problems.append(f"closing {self.cfg.readback_line}: {exc}")
        if problems:
            raise HeartbeatWriteError("; ".join(problems))
