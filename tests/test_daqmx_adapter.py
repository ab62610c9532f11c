"""The real adapter (``NidaqmxDriver``) against the real ``nidaqmx`` package, with only
nidaqmx's own lowest layer — its interpreter, which calls the C library — replaced
by a recorder. Checks that our calls exist in nidaqmx's API with these arguments,
reach the C API as intended (channel, terminal configuration, range, started task,
scalar read/write) and that nidaqmx errors become ours.

Needs the ``nidaqmx`` package (the ``ni`` extra), not the NI driver; skipped without
it (as in CI, whose environment has only the ``dev`` extra).
"""

from __future__ import annotations

from typing import Any

import pytest

nidaqmx = pytest.importorskip("nidaqmx")

from tankctl.hal.daqmx.driver import DaqmxError, DriverMissingError, NidaqmxDriver  # noqa: E402


class RecordingInterpreter:
    """Stands in for nidaqmx's LibraryInterpreter: records calls, returns canned values."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, tuple[Any, ...]]] = []
        self.raise_on: dict[str, BaseException] = {}
        self.strings = {0x193B: "Dev1, Dev2"}  # system: device names
        self.driver_version = (19, 5, 0)

    def __getattr__(self, name: str) -> Any:
        def call(*args: Any) -> Any:
            self.calls.append((name, args))
            if name in self.raise_on:
                raise self.raise_on[name]
            return self._result(name, args)

        return call

    def _result(self, name: str, args: tuple[Any, ...]) -> Any:
        if name in ("create_task", "create_watchdog_timer_task_ex"):
            return object(), True
        if name == "read_analog_scalar_f64":
            return 2.0
        if name == "read_digital_lines":
            args[-1][0] = True  # the relay's aux contact is closed
            return args[-1], 1, 1
        if name == "get_system_info_attribute_uint32":
            return {0x1272: 19, 0x1923: 5, 0x2F22: 0}.get(args[0], 0)
        if name == "get_system_info_attribute_string":
            return self.strings.get(args[0], "")
        if name == "get_device_attribute_string":
            dev, attr = args
            if attr == 0x631:
                return "PCI-6024E"
            if attr == 0x231E:
                return ", ".join(f"{dev}/ai{i}" for i in range(16))
            if attr == 0x231F:
                return f"{dev}/ao0, {dev}/ao1"
            return ""
        if name == "get_device_attribute_uint32":
            return 0x1234ABC
        if name == "get_device_attribute_bool":
            return False
        return None

    def names(self) -> list[str]:
        return [c[0] for c in self.calls]


@pytest.fixture
def interp(monkeypatch: pytest.MonkeyPatch) -> RecordingInterpreter:
    recorder = RecordingInterpreter()
    monkeypatch.setattr(nidaqmx.utils, "_select_interpreter", lambda *a, **k: recorder)
    return recorder


def test_ai_channel_reaches_the_c_api_as_configured(interp: RecordingInterpreter) -> None:
    ai = NidaqmxDriver().open_ai("Dev1/ai0", "DIFF", -10.0, 10.0, 0.5)
    create = next(args for name, args in interp.calls if name == "create_ai_voltage_chan")
    _, physical, _, terminal, lo, hi, units, _ = create
    assert (physical, lo, hi) == ("Dev1/ai0", -10.0, 10.0)
    assert terminal == nidaqmx.constants.TerminalConfiguration.DIFF.value
    assert units == nidaqmx.constants.VoltageUnits.VOLTS.value
    assert "start_task" in interp.names()  # started once, not per read
    assert ai.read() == 2.0
    assert interp.calls[-1][0] == "read_analog_scalar_f64"
    assert interp.calls[-1][1][1] == 0.5  # timeout
    ai.close()
    assert interp.calls[-1][0] == "clear_task"


@pytest.mark.parametrize("terminal", ["RSE", "NRSE", "DIFF"])
def test_every_terminal_configuration_of_the_rig_file_exists(
    interp: RecordingInterpreter, terminal: str
) -> None:
    NidaqmxDriver().open_ai("Dev1/ai0", terminal, -10.0, 10.0, 0.5)
    create = next(args for name, args in interp.calls if name == "create_ai_voltage_chan")
    assert create[3] == nidaqmx.constants.TerminalConfiguration[terminal].value


def test_ao_channel_writes_one_sample_without_auto_start(interp: RecordingInterpreter) -> None:
    ao = NidaqmxDriver().open_ao("Dev1/ao0", 0.0, 5.0, 0.5)
    create = next(args for name, args in interp.calls if name == "create_ao_voltage_chan")
    assert create[1] == "Dev1/ao0" and create[3:5] == (0.0, 5.0)
    ao.write(0.0)
    name, args = interp.calls[-1]
    assert name == "write_analog_scalar_f64"
    _, auto_start, timeout, value = args
    assert (auto_start, timeout, value) == (False, 0.5, 0.0)


def test_watchdog_is_configured_to_drive_the_ao_to_zero(interp: RecordingInterpreter) -> None:
    wd = NidaqmxDriver().open_watchdog("cDAQ1", "cDAQ1Mod1/ao0", 1.0, 0.0)
    create = next(args for name, args in interp.calls if name == "create_watchdog_timer_task_ex")
    assert create[0] == "cDAQ1" and create[2] == 1.0
    states = next(args for name, args in interp.calls if name == "cfg_watchdog_ao_expir_states")
    _, channel, expire_v, output_type = states
    assert channel == "cDAQ1Mod1/ao0" and list(expire_v) == [0.0]
    assert list(output_type) == [nidaqmx.constants.WatchdogAOExpirState.VOLTAGE.value]
    wd.kick()
    assert interp.names()[-1] == "control_watchdog_task"
    wd.close()


def test_devices_and_version(interp: RecordingInterpreter) -> None:
    driver = NidaqmxDriver()
    assert driver.version() == "19.5.0"
    devices = driver.devices()
    assert [d.name for d in devices] == ["Dev1", "Dev2"]
    assert devices[0].product_type == "PCI-6024E"
    assert devices[0].serial == 0x1234ABC
    assert (devices[0].ai_channels, devices[0].ao_channels) == (16, 2)


def test_daq_errors_become_ours_with_the_code(interp: RecordingInterpreter) -> None:
    interp.raise_on["create_ai_voltage_chan"] = nidaqmx.errors.DaqError(
        "Physical channel specified does not exist on this device.\n\nChannel Name: Dev1/ai99",
        -200170,
    )
    with pytest.raises(DaqmxError) as info:
        NidaqmxDriver().open_ai("Dev1/ai99", "RSE", -10.0, 10.0, 0.5)
    assert info.value.code == -200170
    assert "\n" not in str(info.value)
    assert "clear_task" in interp.names()  # the half-made task was released


def test_a_missing_driver_is_driver_missing(monkeypatch: pytest.MonkeyPatch) -> None:
    def no_driver(*args: Any, **kwargs: Any) -> Any:
        raise nidaqmx.errors.DaqNotFoundError("Could not find an installation of NI-DAQmx.")

    monkeypatch.setattr(nidaqmx.utils, "_select_interpreter", no_driver)
    with pytest.raises(DriverMissingError, match="NI-DAQmx driver is not installed"):
        NidaqmxDriver().version()


def test_our_error_codes_are_nidaqmx_codes() -> None:
    from nidaqmx.error_codes import DAQmxErrors

    from tankctl.hal.daqmx import rig as daqmx

    for name in (
        "INVALID_DEVICE_ID",
        "DEV_ABSENT_OR_UNAVAILABLE",
        "DEV_CANNOT_BE_ACCESSED",
        "DEVICE_REMOVED",
        "PAL_DEVICE_NOT_FOUND",
        "PHYSICAL_CHAN_DOES_NOT_EXIST",
        "RESOURCE_ALREADY_RESERVED",
        "PAL_RESOURCE_RESERVED",
        "RESOURCE_RESERVED_WITH_CONFLICTING_SETTINGS",
        "INVALID_ATTRIBUTE_VALUE",
        "WRITE_FAILED_BECAUSE_WATCHDOG_EXPIRED",
        "WATCHDOG_TIMER_NOT_SUPPORTED",
    ):
        assert getattr(daqmx, name) == DAQmxErrors[name].value, name


def test_heartbeat_line_is_a_started_on_demand_do_task(interp: RecordingInterpreter) -> None:
    """One line per channel, started once, one software-timed write per edge: no counter
    output, no sample clock (those would keep toggling when the PC dies)."""
    do = NidaqmxDriver().open_do("Dev1/port0/line0", 0.5)
    create = next(args for name, args in interp.calls if name == "create_do_chan")
    assert create[1] == "Dev1/port0/line0"
    assert create[3] == nidaqmx.constants.LineGrouping.CHAN_PER_LINE.value
    assert "start_task" in interp.names()
    assert not [n for n in interp.names() if "co_" in n or "samp_clk" in n or "pulse" in n]
    do.write(True)
    name, args = interp.calls[-1]
    assert name == "write_digital_lines"
    _, samples, auto_start, timeout, _, data = args
    assert (samples, auto_start, timeout, list(data)) == (1, False, 0.5, [True])
    do.close()
    assert interp.calls[-1][0] == "clear_task"


def test_readback_line_is_an_on_demand_di_task(interp: RecordingInterpreter) -> None:
    di = NidaqmxDriver().open_di("Dev1/port0/line1", 0.5)
    create = next(args for name, args in interp.calls if name == "create_di_chan")
    assert create[1] == "Dev1/port0/line1"
    assert di.read() is True
    assert interp.calls[-1][0] == "read_digital_lines"
    di.close()
