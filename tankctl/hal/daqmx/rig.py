"""The rig through NI-DAQmx, behind the same ``Rig`` protocol as the virtual tank.

One AI voltage channel (the level, after the I/V converter) and one AO voltage
channel (the pump command), software-timed single-point I/O paced by the
runtime's clock: E Series documents no hardware-timed single point, and
nidaqmx 1.7 does not expose WaitForNextSampleClock. Scaling and NE43
classification are the shared ``tankctl.hal.scaling`` code, so both backends
read identically.

Safe output (docs/safety.md):

- ``open`` writes 0 V to the AO before it opens the AI (an E Series AO keeps the
  last voltage of a dead process, even across a device reset);
- ``safe`` and ``close`` write 0 V, then ``close`` releases the tasks;
- the DAQmx watchdog (cDAQ and some others; E Series has none) is armed where the
  device has one: if the loop stops kicking it, the hardware sets the AO to 0 V;
- ``force_zero_output`` is for the supervisor, after the loop process died;
- the heartbeat line of the watchdog relay (``hardware.heartbeat``,
  ``tankctl.hal.daqmx.heartbeat``) opens last, low, and is driven low and released
  last on every way out.

DAQmx errors become one-line tankctl errors that keep the DAQmx code: a device
that is absent, a channel that does not exist and a resource reserved by another
program each get their own message. The ``nidaqmx`` calls themselves live in
``tankctl.hal.daqmx.driver`` (the seam the tests replace).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from contextlib import suppress

from tankctl.config import DaqmxHardware, RigConfig
from tankctl.core.errors import RigUnavailableError, WriteError
from tankctl.core.units import clamp  # NaN → u_min: nothing odd reaches the pump
from tankctl.hal import Reading, Status
from tankctl.hal.daqmx.driver import (
    AiChannel,
    AoChannel,
    DaqmxError,
    Driver,
    Watchdog,
    first_line,
    load_driver,
)
from tankctl.hal.daqmx.heartbeat import DaqmxRelay, HeartbeatWriteError
from tankctl.hal.scaling import to_reading

# DAQmx status codes (names as in nidaqmx.error_codes.DAQmxErrors).
INVALID_DEVICE_ID = -200220
DEV_ABSENT_OR_UNAVAILABLE = -200324
DEV_CANNOT_BE_ACCESSED = -201003
DEVICE_REMOVED = -200045
PAL_DEVICE_NOT_FOUND = -50300
PHYSICAL_CHAN_DOES_NOT_EXIST = -200170
RESOURCE_ALREADY_RESERVED = -200022
PAL_RESOURCE_RESERVED = -50103
RESOURCE_RESERVED_WITH_CONFLICTING_SETTINGS = -201105
INVALID_ATTRIBUTE_VALUE = -200077
WRITE_FAILED_BECAUSE_WATCHDOG_EXPIRED = -200678
WATCHDOG_TIMER_NOT_SUPPORTED = -200662

DEVICE_ABSENT = frozenset(
    {
        INVALID_DEVICE_ID,
        DEV_ABSENT_OR_UNAVAILABLE,
        DEV_CANNOT_BE_ACCESSED,
        DEVICE_REMOVED,
        PAL_DEVICE_NOT_FOUND,
    }
)
RESERVED = frozenset(
    {RESOURCE_ALREADY_RESERVED, PAL_RESOURCE_RESERVED, RESOURCE_RESERVED_WITH_CONFLICTING_SETTINGS}
)


class DaqmxUnavailableError(RigUnavailableError):
    """The rig could not be opened (exit 2). Keeps the DAQmx code."""

    def __init__(self, message: str, code: int | None):
        super().__init__(message)
        self.code = code


class DaqmxWriteError(WriteError):
    """The pump output could not be written (fatal, exit 1). Keeps the DAQmx code."""

    def __init__(self, message: str, code: int | None):
        super().__init__(message)
        self.code = code


def explain(exc: DaqmxError, hw: DaqmxHardware, subject: str) -> str:
    """One line for the operator: what failed, the DAQmx code, what to do."""
    code = exc.code
    tag = f"DAQmx {code}" if code is not None else "DAQmx"
    if code in DEVICE_ABSENT:
        return (
            f"device {hw.device!r} is not there ({tag}: {first_line(exc.daqmx_message)}): "
            "check its name in NI MAX or run tankctl devices"
        )
    if code == PHYSICAL_CHAN_DOES_NOT_EXIST:
        return (
            f"{subject} does not exist on {hw.device} ({tag}): check ai_channel/ao_channel "
            "in the rig file's hardware section"
        )
    if code in RESERVED:
        return (
            f"{subject} is in use by another program ({tag}): close the NI MAX test panel "
            "or the other tankctl, then try again"
        )
    if code == INVALID_ATTRIBUTE_VALUE:
        return (
            f"{subject}: the device refuses a setting of the rig file "
            f"({tag}: {first_line(exc.daqmx_message)})"
        )
    if code == WRITE_FAILED_BECAUSE_WATCHDOG_EXPIRED:
        return (
            f"{subject}: the DAQmx watchdog expired (no cycle for {hw.watchdog_timeout_s:g} s) "
            f"and the device set the pump to 0 V ({tag})"
        )
    return f"{subject}: {tag}: {first_line(exc.daqmx_message)}"


class DaqmxRig:
    backend = "daqmx"

    def __init__(self, rig: RigConfig, driver: Driver | None = None):
        hw = rig.hardware
        if not isinstance(hw, DaqmxHardware):
            raise TypeError("DaqmxRig needs a rig file with hardware.backend: daqmx")
        self.rig = rig
        self.hw = hw
        self._driver = driver
        self.description = f"HARDWARE {hw.device}"
        self.watchdog_note = "not opened"
        self.u_v = 0.0
        """The last voltage written to the pump."""
        self._ai: AiChannel | None = None
        self._ao: AoChannel | None = None
        self._wd: Watchdog | None = None
        self.relay: DaqmxRelay | None = None
        """The heartbeat line of the watchdog relay (``hardware.heartbeat``), once open."""
        self.heartbeat_note = "not opened"

    @property
    def is_open(self) -> bool:
        return self._ao is not None

    # --- open ---------------------------------------------------------------------------------

    def open(self) -> None:
        if self._driver is None:
            self._driver = load_driver()  # DriverMissingError: one line, exit 2
        driver, hw = self._driver, self.hw
        try:
            info = driver.device(hw.device)
        except DaqmxError as exc:
            raise DaqmxUnavailableError(explain(exc, hw, f"device {hw.device}"), exc.code) from None
        if hw.product_type and info.product_type != hw.product_type:
            raise DaqmxUnavailableError(
                f"device {hw.device} is a {info.product_type}, the rig file expects a "
                f"{hw.product_type} (hardware.product_type)",
                None,
            )
        subject = f"device {hw.device}"
        try:
            # A cDAQ chassis refuses to reserve a watchdog while other tasks are reserved:
            # arm it first. It only acts on expiry, so the first write is still 0 V below.
            subject = f"watchdog on {hw.watchdog_device or hw.device}"
            self._arm_watchdog(driver)
            subject = f"AO channel {hw.ao_physical}"
            self._ao = driver.open_ao(hw.ao_physical, hw.ao_min_v, hw.ao_max_v, hw.timeout_s)
            self._ao.write(0.0)
            self.u_v = 0.0
            subject = f"AI channel {hw.ai_physical}"
            self._ai = driver.open_ai(
                hw.ai_physical, hw.terminal, hw.ai_min_v, hw.ai_max_v, hw.timeout_s
            )
            self._open_heartbeat(driver)
        except DaqmxError as exc:
            self._release(quiet=True)
            raise DaqmxUnavailableError(explain(exc, hw, subject), exc.code) from None
        except BaseException:
            self._release(quiet=True)
            raise
        simulated = ", NI MAX simulated" if info.simulated else ""
        wd = f"watchdog {hw.watchdog_timeout_s:g} s" if self._wd else "no watchdog"
        self.description = (
            f"HARDWARE {info.name} ({info.product_type}{simulated}), {wd}, "
            f"heartbeat {self.heartbeat_note}"
        )

    def _open_heartbeat(self, driver: Driver) -> None:
        hb = self.hw.heartbeat
        if hb is None or hb.mode == "off":
            self.heartbeat_note = "off: the relay is not driven"
            return
        try:
            self.relay = DaqmxRelay.open(driver, hb, self.hw.timeout_s)
        except DaqmxError as exc:
            if hb.mode == "required":
                raise DaqmxUnavailableError(
                    f"heartbeat line {hb.line}: cannot be opened ({exc}); the rig file "
                    "requires it (hardware.heartbeat.mode: required): check the line and "
                    "its wiring (hardware/wiring.md)",
                    exc.code,
                ) from None
            # auto: said once, in the banner and the run's first event
            self.heartbeat_note = f"NOT AVAILABLE on {hb.line} ({exc}): the relay is not driven"
            return
        back = f", readback {hb.readback_line}" if hb.readback_line else ""
        self.heartbeat_note = f"on {hb.line} ({hb.timeout_s:g} s{back})"

    def _arm_watchdog(self, driver: Driver) -> None:
        hw = self.hw
        if hw.watchdog == "off":
            self.watchdog_note = "off (hardware.watchdog: off)"
            return
        device = hw.watchdog_device or hw.device
        try:
            self._wd = driver.open_watchdog(device, hw.ao_physical, hw.watchdog_timeout_s, 0.0)
        except DaqmxError as exc:
            if hw.watchdog == "required":
                raise DaqmxError(
                    exc.code, f"required by the rig file but not available: {exc.daqmx_message}"
                ) from None
            # E Series has no watchdog: the supervisor and the hardware interlock cover it.
            self.watchdog_note = f"not available on {device} ({exc})"
            return
        self.watchdog_note = f"armed on {device}: AO to 0 V after {hw.watchdog_timeout_s:g} s"

    # --- the cycle ----------------------------------------------------------------------------

    def read(self, t_ns: int) -> Reading:
        ai = self._ai
        if ai is None:
            return Reading(math.nan, math.nan, Status.READ_ERROR, "read before open")
        try:
            if self._wd is not None:
                self._wd.kick()
            ai_v = ai.read()
        except DaqmxError as exc:
            return Reading(
                math.nan,
                math.nan,
                Status.READ_ERROR,
                explain(exc, self.hw, f"AI channel {self.hw.ai_physical}"),
            )
        return to_reading(ai_v, self.rig.scaling)

    def write(self, u_v: float) -> None:
        ao = self._ao
        if ao is None:
            raise WriteError("write before open")
        out = self.rig.output
        u = clamp(u_v, out.u_min_v, out.u_max_v)  # again here: nothing else reaches the pump
        try:
            ao.write(u)
        except DaqmxError as exc:
            raise DaqmxWriteError(
                explain(exc, self.hw, f"AO channel {self.hw.ao_physical}"), exc.code
            ) from None
        self.u_v = u

    # --- exits --------------------------------------------------------------------------------

    def safe(self) -> None:
        """Write 0 V. Raises DaqmxWriteError only when 0 V could not be written."""
        ao = self._ao
        if ao is None:
            return  # never opened (or already closed after 0 V): nothing is driven
        try:
            ao.write(0.0)
        except DaqmxError as exc:
            if not self._retry_zero(ao):
                raise DaqmxWriteError(
                    "could not write 0 V: "
                    + explain(exc, self.hw, f"AO channel {self.hw.ao_physical}"),
                    exc.code,
                ) from None
        self.u_v = 0.0

    def _retry_zero(self, ao: AoChannel) -> bool:
        # An expired watchdog has set 0 V in hardware and refuses writes until cleared.
        with suppress(DaqmxError):
            if self._wd is not None:
                self._wd.clear_expiration()
            ao.write(0.0)
            return True
        return False

    def close(self) -> None:
        """0 V, then release the tasks (watchdog, AO, AI)."""
        self._release(quiet=False)

    def _release(self, *, quiet: bool) -> None:
        problems: list[str] = []
        if self._ao is not None:
            try:
                self.safe()
            except WriteError as exc:
                problems.append(str(exc))
        for name in ("_wd", "_ao", "_ai"):
            task = getattr(self, name)
            setattr(self, name, None)
            if task is not None:
                try:
                    task.close()
                except DaqmxError as exc:
                    problems.append(f"closing {name[1:]}: {exc}")
        if self.relay is not None:  # last, after 0 V: low, then released
            try:
                self.relay.stop()
            except HeartbeatWriteError as exc:
                problems.append(str(exc))
        if problems and not quiet:
            raise DaqmxWriteError("; ".join(problems), None)


def force_zero_output(
    hw: DaqmxHardware,
    driver: Driver | None = None,
    *,
    attempts: int = 10,
    wait_s: float = 0.2,
    sleep: Callable[[float], None] = time.sleep,
) -> str:
    """Drive the pump to 0 V from another process, e.g. the supervisor after the loop died.

    An E Series AO keeps its last voltage when the process that wrote it dies, so the
    supervisor calls this as soon as it sees the loop process gone. It opens only the
    AO channel (``hw.device``/``hw.ao_channel``), writes 0 V and closes it; it never
    writes anything else. While the dead process's task is still being released the
    channel can be reported as reserved: it retries up to ``attempts`` times,
    ``wait_s`` apart. An expired DAQmx watchdog has already set the AO to its
    expiration state (0 V) and refuses writes: that counts as done.

    Returns what happened, for the supervisor's log. Raises ``DriverMissingError``
    (no driver), ``DaqmxUnavailableError`` (device absent, channel missing, still
    reserved after all attempts) or ``DaqmxWriteError`` (the write itself failed).
    """
    driver = driver if driver is not None else load_driver()
    subject = f"AO channel {hw.ao_physical}"
    for attempt in range(1, attempts + 1):
        try:
            ao = driver.open_ao(hw.ao_physical, hw.ao_min_v, hw.ao_max_v, hw.timeout_s)
        except DaqmxError as exc:
            if exc.code in RESERVED and attempt < attempts:
                sleep(wait_s)
                continue
            raise DaqmxUnavailableError(explain(exc, hw, subject), exc.code) from None
        try:
            ao.write(0.0)
        except DaqmxError as exc:
            if exc.code == WRITE_FAILED_BECAUSE_WATCHDOG_EXPIRED:
                return f"{hw.ao_physical}: watchdog expired, the device holds 0 V"
            raise DaqmxWriteError(
                "could not write 0 V: " + explain(exc, hw, subject), exc.code
            ) from None
        finally:
            with suppress(DaqmxError):
                ao.close()
        return f"{hw.ao_physical}: 0 V written" + (f" (attempt {attempt})" if attempt > 1 else "")
    raise AssertionError("unreachable")  # pragma: no cover
