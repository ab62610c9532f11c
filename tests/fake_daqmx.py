"""A fake NI-DAQmx device behind the ``Driver`` seam (``tankctl.hal.daqmx.driver``).

Everything above the seam — channel configuration, scaling, clamping, error
mapping, 0 V on open and exit, the watchdog logic — is the real code under test.
The fake records every call with its exact arguments, behaves like the real
driver where tankctl depends on it (an unknown device, a physical channel that
does not exist, a resource reserved by another program each raise the real
DAQmx status code; the AO keeps its last voltage), and can put a plant behind
the channels so the loop closes through it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from tankctl.config import Plant, SensorSim
from tankctl.hal.daqmx.driver import DaqmxError, DeviceInfo
from tankctl.hal.sim.plants import PlantModel, make_plant
from tankctl.hal.sim.sensor import SensorChain

# Real DAQmx messages (first lines), with their codes.
MSG = {
    -200220: "Device identifier is invalid.",
    -200170: "Physical channel specified does not exist on this device.",
    -50103: "The specified resource is reserved. The operation could not be completed "
    "as specified.",
    -200022: "Resource requested by this task has already been reserved by a different task.",
    -200077: "Requested value is not a supported value for this property.",
    -200662: "Watchdog timer is not supported by this device.",
    -200678: "Write failed, because the watchdog timer expired.",
    -200045: "Device has been removed from the system.",
    -200279: "The application is not able to keep up with the hardware acquisition.",
}


def daq_error(code: int, extra: str = "") -> DaqmxError:
    text = MSG.get(code, "Unknown DAQmx error.")
    return DaqmxError(code, f"{text}\n{extra}\n\nStatus Code: {code}" if extra else text)


@dataclass
class FakeDevice:
    name: str = "Dev1"
    product_type: str = "PCI-6024E"
    serial: int = 0x1234ABC
    simulated: bool = False
    ai_channels: int = 16
    ao_channels: int = 2
    terminals: tuple[str, ...] = ("RSE", "NRSE", "DIFF")
    has_watchdog: bool = False
    dio_lines: int = 8
    """port0/line0..7 (an E Series has 8 static DIO lines)."""


class FakeDriver:
    def __init__(
        self,
        devices: list[FakeDevice] | None = None,
        *,
        ao_v: float = 0.0,
        plant: Plant | None = None,
        period_s: float = 0.1,
        sensor: SensorSim | None = None,
        seed: int = 1,
    ):
        self.devices_ = devices if devices is not None else [FakeDevice()]
        self.calls: list[tuple[Any, ...]] = []
        self.ao_v = ao_v
        """What the pump sees. Starts at whatever a previous program left (E Series)."""
        self.ao_history: list[float] = []
        self.ai_override_v: float | None = None
        """When set, every AI read returns this value."""
        self.fail: dict[str, DaqmxError] = {}
        """Raise this error on every call of that name (e.g. 'ai.read', 'open_ao')."""
        self.reserved: set[str] = set()
        """Physical channels held by another program (NI MAX test panel...)."""
        self.reserved_for: int = 0
        """Calls to open that still find the reserved channels busy; 0 = forever."""
        self.open_tasks: list[Any] = []
        self.plant: PlantModel | None = make_plant(plant, period_s) if plant else None
        self.sensor = SensorChain(sensor or SensorSim(noise_rms_v=0.0), seed)
        self.watchdog: FakeWatchdog | None = None
        self._sampled = False
        self.do_history: list[bool] = []
        """Every level written to a DO line, in order."""
        self.readback: bool = True
        """What a DI line reads (the relay's aux contact: True while K1 holds)."""
        self.k1_timeout_ns: int | None = None
        """With ``clock``: a retriggerable watchdog relay K1 on the DO line, read by the DI:
        held while the last edge is younger than this (overrides ``readback``)."""
        self.clock: Any = None
        self._last_edge_ns: int | None = None

    # --- helpers for tests -----------------------------------------------------------------

    def call_names(self) -> list[str]:
        return [c[0] for c in self.calls]

    def _check(self, name: str) -> None:
        if name in self.fail:
            raise self.fail[name]

    def _find(self, device: str) -> FakeDevice:
        for d in self.devices_:
            if d.name == device:
                return d
        raise daq_error(-200220, f"Device Specified: {device}")

    def _physical(self, physical: str, kind: str) -> FakeDevice:
        device, _, chan = physical.partition("/")
        dev = self._find(device)
        count = dev.ai_channels if kind == "ai" else dev.ao_channels
        if not (chan.startswith(kind) and chan[2:].isdigit() and int(chan[2:]) < count):
            raise daq_error(-200170, f"Physical Channel Name: {physical}")
        if physical in self.reserved:
            if self.reserved_for <= 0:
                raise daq_error(-50103, f"Device: {device}")
            self.reserved_for -= 1
            if self.reserved_for == 0:
                self.reserved.discard(physical)
            raise daq_error(-50103, f"Device: {device}")
        return dev

    # --- the Driver protocol --------------------------------------------------------------

    def version(self) -> str:
        self.calls.append(("version",))
        return "19.5.0"

    def _info(self, d: FakeDevice) -> DeviceInfo:
        return DeviceInfo(
            d.name, d.product_type, d.serial, d.simulated, d.ai_channels, d.ao_channels
        )

    def devices(self) -> list[DeviceInfo]:
        self.calls.append(("devices",))
        self._check("devices")
        return [self._info(d) for d in self.devices_]

    def device(self, name: str) -> DeviceInfo:
        self.calls.append(("device", name))
        self._check("device")
        return self._info(self._find(name))

    def open_ai(
        self, physical: str, terminal: str, min_v: float, max_v: float, timeout_s: float
    ) -> FakeAi:
        self.calls.append(("open_ai", physical, terminal, min_v, max_v, timeout_s))
        self._check("open_ai")
        dev = self._physical(physical, "ai")
        if terminal not in dev.terminals:
            raise daq_error(-200077, f"Property: DAQmx_AI_TermCfg\nRequested Value: {terminal}")
        task = FakeAi(self, physical)
        self.open_tasks.append(task)
        return task

    def open_ao(self, physical: str, min_v: float, max_v: float, timeout_s: float) -> FakeAo:
        self.calls.append(("open_ao", physical, min_v, max_v, timeout_s))
        self._check("open_ao")
        self._physical(physical, "ao")
        task = FakeAo(self, physical)
        self.open_tasks.append(task)
        return task

    def open_watchdog(
        self, device: str, ao_physical: str, timeout_s: float, expire_v: float
    ) -> FakeWatchdog:
        self.calls.append(("open_watchdog", device, ao_physical, timeout_s, expire_v))
        self._check("open_watchdog")
        if not self._find(device).has_watchdog:
            raise daq_error(-200662, f"Device: {device}")
        self.watchdog = FakeWatchdog(self, expire_v)
        self.open_tasks.append(self.watchdog)
        return self.watchdog

    def _line(self, line: str) -> None:
        device, _, chan = line.partition("/")
        dev = self._find(device)
        port, _, bit = chan.partition("/")
        if not (port == "port0" and bit.startswith("line") and bit[4:].isdigit()):
            raise daq_error(-200170, f"Physical Channel Name: {line}")
        if int(bit[4:]) >= dev.dio_lines:
            raise daq_error(-200170, f"Physical Channel Name: {line}")
        if line in self.reserved:
            raise daq_error(-50103, f"Device: {device}")

    def open_do(self, line: str, timeout_s: float) -> FakeDo:
        self.calls.append(("open_do", line, timeout_s))
        self._check("open_do")
        self._line(line)
        task = FakeDo(self, line)
        self.open_tasks.append(task)
        return task

    def open_di(self, line: str, timeout_s: float) -> FakeDi:
        self.calls.append(("open_di", line, timeout_s))
        self._check("open_di")
        self._line(line)
        task = FakeDi(self, line)
        self.open_tasks.append(task)
        return task

    # --- the "hardware" --------------------------------------------------------------------

    def sample_ai(self) -> float:
        if self.ai_override_v is not None:
            return self.ai_override_v
        if self.plant is None:
            return self.sensor.ai_volts(self.sensor.transmitter_ma(0.0))
        if self._sampled:  # one period passes between reads: the runtime reads once a cycle
            self.plant.step(self.ao_v)
        self._sampled = True
        return self.sensor.ai_volts(self.sensor.transmitter_ma(self.plant.level_v))


@dataclass
class FakeAi:
    driver: FakeDriver
    physical: str
    closed: bool = False

    def read(self) -> float:
        self.driver.calls.append(("ai.read",))
        assert not self.closed, "read on a closed task"
        self.driver._check("ai.read")
        return self.driver.sample_ai()

    def close(self) -> None:
        self.driver.calls.append(("ai.close",))
        self.closed = True
        self.driver._check("ai.close")


@dataclass
class FakeAo:
    driver: FakeDriver
    physical: str
    closed: bool = False

    def write(self, v: float) -> None:
        d = self.driver
        d.calls.append(("ao.write", v))
        assert not self.closed, "write on a closed task"
        assert math.isfinite(v), "a non-finite value reached the driver"
        if d.watchdog is not None and d.watchdog.expired:
            raise daq_error(-200678)
        d._check("ao.write")
        d.ao_v = v
        d.ao_history.append(v)

    def close(self) -> None:
        self.driver.calls.append(("ao.close",))
        self.closed = True  # the output keeps its last voltage, as on an E Series


@dataclass
class FakeWatchdog:
    driver: FakeDriver
    expire_v: float
    kicks: int = 0
    expired: bool = False
    closed: bool = False
    history: list[str] = field(default_factory=list)

    def kick(self) -> None:
        self.driver.calls.append(("wd.kick",))
        self.driver._check("wd.kick")
        self.kicks += 1

    def expire(self) -> None:
        """What the hardware does when nobody kicks it in time."""
        self.expired = True
        self.driver.ao_v = self.expire_v

    def clear_expiration(self) -> None:
        self.driver.calls.append(("wd.clear_expiration",))
        self.expired = False

    def close(self) -> None:
        self.driver.calls.append(("wd.close",))
        self.closed = True


@dataclass
class FakeDo:
    driver: FakeDriver
    line: str
    closed: bool = False

    def write(self, high: bool) -> None:
        d = self.driver
        d.calls.append(("do.write", high))
        assert not self.closed, "write on a closed task"
        d._check("do.write")
        if d.do_history and d.do_history[-1] != high and d.clock is not None:
            d._last_edge_ns = d.clock()
        d.do_history.append(high)

    def close(self) -> None:
        self.driver.calls.append(("do.close",))
        self.closed = True


@dataclass
class FakeDi:
    driver: FakeDriver
    line: str
    closed: bool = False

    def read(self) -> bool:
        d = self.driver
        d.calls.append(("di.read",))
        assert not self.closed, "read on a closed task"
        d._check("di.read")
        if d.k1_timeout_ns is not None and d.clock is not None:
            last = d._last_edge_ns
            return last is not None and d.clock() - last < d.k1_timeout_ns
        return d.readback

    def close(self) -> None:
        self.driver.calls.append(("di.close",))
        self.closed = True
