"""The lowest seam: a thin adapter over the few ``nidaqmx`` calls tankctl uses.

Everything above it (``tankctl.hal.daqmx.rig``: channel configuration, scaling,
clamping, error mapping, 0 V on open and exit, the watchdog) talks to the
``Driver`` protocol and is tested with a fake driver. This module holds no
decisions: it opens tasks, reads, writes, and turns every ``nidaqmx`` exception
into a ``DaqmxError`` (with the DAQmx status code) or a ``DriverMissingError``.
``nidaqmx`` is imported only when a ``NidaqmxDriver`` is created.

Only this module's ``NidaqmxDriver`` needs the NI-DAQmx driver; it is exercised
by the opt-in hardware tests (``pytest --hardware``), not in CI.
"""

from __future__ import annotations

import sys
from contextlib import suppress
from typing import Any, NamedTuple, Protocol

from tankctl.core.errors import RigError, RigUnavailableError

NI_EXTRA_MISSING = (
    # Not `pip install "tankctl[ni]"`: tankctl is not on the package index (docs/install.md).
    "NI-DAQmx support is not installed: pip install nidaqmx (the 'ni' extra), "
    "then the NI-DAQmx driver"
)
DRIVER_MISSING = (
    "the NI-DAQmx driver is not installed: install NI-DAQmx from ni.com/downloads "
    "(or run: python -m nidaqmx installdriver); see docs/lab-pc.md"
)
PLATFORM_UNSUPPORTED = "NI-DAQmx does not run on this platform ({}): use Windows or Linux"


class DaqmxError(RigError):
    """A DAQmx call failed. ``code`` is the DAQmx status code (None if it had none)."""

    def __init__(self, code: int | None, message: str):
        self.code = code
        self.daqmx_message = message
        super().__init__(f"DAQmx {code}: {first_line(message)}" if code else first_line(message))


class DriverMissingError(RigUnavailableError):
    """The ``nidaqmx`` package or the NI-DAQmx driver itself is missing: nothing was opened."""


def first_line(message: str) -> str:
    """DAQmx messages are paragraphs; the first non-empty line says what went wrong."""
    for line in message.splitlines():
        if line.strip():
            return line.strip()
    return "no detail"


class DeviceInfo(NamedTuple):
    name: str
    product_type: str
    serial: int
    """0 when the device has none (NI MAX simulated devices)."""
    simulated: bool
    ai_channels: int
    ao_channels: int


class AiChannel(Protocol):
    def read(self) -> float:
        """One on-demand sample, volts."""

    def close(self) -> None: ...


class AoChannel(Protocol):
    def write(self, v: float) -> None:
        """One on-demand sample, volts: the output holds it until the next write."""

    def close(self) -> None: ...


class Watchdog(Protocol):
    def kick(self) -> None:
        """Reset the timer; if it is not kicked for ``timeout_s`` the AO goes to its
        expiration state (0 V) in hardware."""

    def clear_expiration(self) -> None: ...

    def close(self) -> None: ...


class DoLine(Protocol):
    def write(self, high: bool) -> None:
        """One on-demand sample on one digital line: the line holds it."""

    def close(self) -> None: ...


class DiLine(Protocol):
    def read(self) -> bool:
        """One on-demand sample of one digital line."""

    def close(self) -> None: ...


class Driver(Protocol):
    def version(self) -> str: ...

    def devices(self) -> list[DeviceInfo]: ...

    def device(self, name: str) -> DeviceInfo:
        """Raises DaqmxError when no such device exists."""

    def open_ai(
        self, physical: str, terminal: str, min_v: float, max_v: float, timeout_s: float
    ) -> AiChannel:
        """An AI voltage task on ``physical``, started, software-timed (on demand)."""

    def open_ao(self, physical: str, min_v: float, max_v: float, timeout_s: float) -> AoChannel:
        """An AO voltage task on ``physical``, started, software-timed (on demand)."""

    def open_watchdog(
        self, device: str, ao_physical: str, timeout_s: float, expire_v: float
    ) -> Watchdog:
        """A started DAQmx watchdog task on ``device`` that drives ``ao_physical`` to
        ``expire_v`` volts when it expires. Raises DaqmxError where there is none."""

    def open_do(self, line: str, timeout_s: float) -> DoLine:
        """A DO task on one line (``Dev1/port0/line0``), started, software-timed (on demand):
        never a counter or a hardware-timed pulse train, which run on when the PC dies."""

    def open_di(self, line: str, timeout_s: float) -> DiLine:
        """A DI task on one line, started, software-timed (on demand)."""


# --- the real driver -------------------------------------------------------------------------


class _ErrorMap:
    """``with``: nidaqmx exceptions become tankctl's. One reusable object, not a
    ``@contextmanager`` (a generator per use, ~1 µs, three times a cycle on the rig)."""

    def __init__(self, errors: Any):
        self._e = errors

    def __enter__(self) -> None:
        return None

    def __exit__(self, kind: object, exc: BaseException | None, tb: object) -> None:
        if exc is None:
            return
        e = self._e
        if isinstance(exc, e.DaqNotFoundError):
            raise DriverMissingError(DRIVER_MISSING) from None
        if isinstance(exc, e.DaqNotSupportedError):
            raise DriverMissingError(PLATFORM_UNSUPPORTED.format(sys.platform)) from None
        if isinstance(exc, e.DaqFunctionNotSupportedError):
            raise DaqmxError(None, f"the installed NI-DAQmx driver is too old: {exc}") from None
        if isinstance(exc, e.DaqError):
            raise DaqmxError(int(exc.error_code), str(exc)) from None


class NidaqmxDriver:
    """``Driver`` over NI's ``nidaqmx`` package (the ``ni`` extra)."""

    def __init__(self) -> None:
        try:
            import nidaqmx
            import nidaqmx.constants
            import nidaqmx.errors
            import nidaqmx.stream_readers
            import nidaqmx.stream_writers
            import nidaqmx.system
        except ImportError:
            raise DriverMissingError(NI_EXTRA_MISSING) from None
        self._nidaqmx: Any = nidaqmx
        self._errors = _ErrorMap(nidaqmx.errors)

    def _translate(self) -> _ErrorMap:
        return self._errors

    def version(self) -> str:
        with self._translate():
            v = self._nidaqmx.system.System.local().driver_version
            return f"{v.major_version}.{v.minor_version}.{v.update_version}"

    def _info(self, dev: Any) -> DeviceInfo:
        return DeviceInfo(
            name=dev.name,
            product_type=dev.product_type,
            serial=int(dev.serial_num),
            simulated=bool(dev.is_simulated),
            ai_channels=len(dev.ai_physical_chans.channel_names),
            ao_channels=len(dev.ao_physical_chans.channel_names),
        )

    def devices(self) -> list[DeviceInfo]:
        with self._translate():
            return [self._info(d) for d in self._nidaqmx.system.System.local().devices]

    def device(self, name: str) -> DeviceInfo:
        with self._translate():
            return self._info(self._nidaqmx.system.Device(name))

    def open_ai(
        self, physical: str, terminal: str, min_v: float, max_v: float, timeout_s: float
    ) -> AiChannel:
        nidaqmx = self._nidaqmx
        constants = nidaqmx.constants
        with self._translate():
            task = nidaqmx.Task()
            try:
                task.ai_channels.add_ai_voltage_chan(
                    physical,
                    terminal_config=constants.TerminalConfiguration[terminal],
                    min_val=min_v,
                    max_val=max_v,
                    units=constants.VoltageUnits.VOLTS,
                )
                task.start()  # started once: each read is then one conversion, no start/stop
                reader = nidaqmx.stream_readers.AnalogSingleChannelReader(task.in_stream)
            except BaseException:
                with suppress(Exception):  # keep the first error, not the cleanup's
                    task.close()
                raise
        return _NiAi(self, task, reader, timeout_s)

    def open_ao(self, physical: str, min_v: float, max_v: float, timeout_s: float) -> AoChannel:
        nidaqmx = self._nidaqmx
        with self._translate():
            task = nidaqmx.Task()
            try:
                task.ao_channels.add_ao_voltage_chan(
                    physical,
                    min_val=min_v,
                    max_val=max_v,
                    units=nidaqmx.constants.VoltageUnits.VOLTS,
                )
                task.start()
                writer = nidaqmx.stream_writers.AnalogSingleChannelWriter(
                    task.out_stream, auto_start=False
                )
            except BaseException:
                with suppress(Exception):  # keep the first error, not the cleanup's
                    task.close()
                raise
        return _NiAo(self, task, writer, timeout_s)

    def open_watchdog(
        self, device: str, ao_physical: str, timeout_s: float, expire_v: float
    ) -> Watchdog:
        from nidaqmx.constants import WatchdogAOExpirState
        from nidaqmx.system.watchdog import AOExpirationState, WatchdogTask

        with self._translate():
            task = WatchdogTask(device, timeout=timeout_s)
            try:
                task.cfg_watchdog_ao_expir_states(
                    [
                        AOExpirationState(
                            physical_channel=ao_physical,
                            expiration_state=expire_v,
                            output_type=WatchdogAOExpirState.VOLTAGE,
                        )
                    ]
                )
                task.start()
            except BaseException:
                with suppress(Exception):  # keep the first error, not the cleanup's
                    task.close()
                raise
        return _NiWatchdog(self, task)

    def open_do(self, line: str, timeout_s: float) -> DoLine:
        nidaqmx = self._nidaqmx
        with self._translate():
            task = nidaqmx.Task()
            try:
                task.do_channels.add_do_chan(
                    line, line_grouping=nidaqmx.constants.LineGrouping.CHAN_PER_LINE
                )
                task.start()
                writer = nidaqmx.stream_writers.DigitalSingleChannelWriter(
                    task.out_stream, auto_start=False
                )
                # Pre-built one-line samples, written as they are: no array made per edge
                # (write_one_sample_one_line builds one: ~5 µs against ~1.5 µs).
                writer.verify_array_shape = False
            except BaseException:
                with suppress(Exception):  # keep the first error, not the cleanup's
                    task.close()
                raise
        return _NiDo(self, task, writer, timeout_s)

    def open_di(self, line: str, timeout_s: float) -> DiLine:
        nidaqmx = self._nidaqmx
        with self._translate():
            task = nidaqmx.Task()
            try:
                task.di_channels.add_di_chan(
                    line, line_grouping=nidaqmx.constants.LineGrouping.CHAN_PER_LINE
                )
                task.start()
                reader = nidaqmx.stream_readers.DigitalSingleChannelReader(task.in_stream)
            except BaseException:
                with suppress(Exception):  # keep the first error, not the cleanup's
                    task.close()
                raise
        return _NiDi(self, task, reader, timeout_s)


class _NiDo:
    def __init__(self, driver: NidaqmxDriver, task: Any, writer: Any, timeout_s: float):
        import numpy as np

        self._driver, self._task, self._writer, self._timeout = driver, task, writer, timeout_s
        self._levels = (np.zeros(1, dtype=bool), np.ones(1, dtype=bool))

    def write(self, high: bool) -> None:
        with self._driver._translate():
            self._writer.write_one_sample_multi_line(self._levels[high], timeout=self._timeout)

    def close(self) -> None:
        with self._driver._translate():
            self._task.close()


class _NiDi:
    def __init__(self, driver: NidaqmxDriver, task: Any, reader: Any, timeout_s: float):
        self._driver, self._task, self._reader, self._timeout = driver, task, reader, timeout_s

    def read(self) -> bool:
        with self._driver._translate():
            return bool(self._reader.read_one_sample_one_line(timeout=self._timeout))

    def close(self) -> None:
        with self._driver._translate():
            self._task.close()


class _NiAi:
    def __init__(self, driver: NidaqmxDriver, task: Any, reader: Any, timeout_s: float):
        self._driver, self._task, self._reader, self._timeout = driver, task, reader, timeout_s

    def read(self) -> float:
        with self._driver._translate():
            return float(self._reader.read_one_sample(timeout=self._timeout))

    def close(self) -> None:
        with self._driver._translate():
            self._task.close()


class _NiAo:
    def __init__(self, driver: NidaqmxDriver, task: Any, writer: Any, timeout_s: float):
        self._driver, self._task, self._writer, self._timeout = driver, task, writer, timeout_s

    def write(self, v: float) -> None:
        with self._driver._translate():
            self._writer.write_one_sample(v, timeout=self._timeout)

    def close(self) -> None:
        with self._driver._translate():
            self._task.close()


class _NiWatchdog:
    def __init__(self, driver: NidaqmxDriver, task: Any):
        self._driver, self._task = driver, task

    def kick(self) -> None:
        with self._driver._translate():
            self._task.reset_timer()

    def clear_expiration(self) -> None:
        with self._driver._translate():
            self._task.clear_expiration()

    def close(self) -> None:
        with self._driver._translate():
            try:
                self._task.stop()
            finally:
                self._task.close()


def load_driver() -> Driver:
    """The real driver, checked to reach NI-DAQmx (nidaqmx loads the C library lazily):
    raises DriverMissingError (one line, exit 2) without the package or the driver."""
    driver = NidaqmxDriver()
    driver.version()
    return driver
