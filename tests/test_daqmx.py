"""The daqmx backend over the fake driver: exact channel calls, error mapping, watchdog,
safe output, force_zero_output."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
from fake_daqmx import FakeDevice, FakeDriver, daq_error

from tankctl.config import DaqmxHardware, RigConfig, load_file, load_rig
from tankctl.core.errors import EXIT_FAULT, EXIT_USAGE, ConfigError, RigUnavailableError, WriteError
from tankctl.hal import Status
from tankctl.hal.daqmx.rig import (
    DaqmxRig,
    DaqmxUnavailableError,
    DaqmxWriteError,
    force_zero_output,
)

LAB = load_rig("lab-tank")[0]


def rig_with(driver: FakeDriver, **hw: object) -> DaqmxRig:
    cfg = dataclasses.replace(LAB, hardware=dataclasses.replace(LAB.hardware, **hw))
    return DaqmxRig(cfg, driver)


def open_error(driver: FakeDriver, **hw: object) -> DaqmxUnavailableError:
    rig = rig_with(driver, **hw)
    with pytest.raises(DaqmxUnavailableError) as info:
        rig.open()
    err = info.value
    assert err.exit_code == EXIT_USAGE
    assert "\n" not in str(err)
    assert all(t.closed for t in driver.open_tasks)  # nothing left reserved
    assert driver.ao_v == 0.0 or not driver.ao_history
    return err


# --- the exact calls --------------------------------------------------------------------------


def test_lab_tank_opens_exactly_these_channels_zero_first() -> None:
    driver = FakeDriver(ao_v=3.3)  # left at 3.3 V by a dead process
    rig = DaqmxRig(LAB, driver)
    rig.open()
    assert driver.calls == [
        ("device", "Dev1"),
        ("open_watchdog", "Dev1", "Dev1/ao0", 1.0, 0.0),
        ("open_ao", "Dev1/ao0", 0.0, 5.0, 0.5),
        ("ao.write", 0.0),
        ("open_ai", "Dev1/ai0", "DIFF", -10.0, 10.0, 0.5),
        ("open_do", "Dev1/port0/line0", 0.5),  # the heartbeat last, low
        ("do.write", False),
    ]
    assert driver.ao_v == 0.0
    assert rig.description == (
        "HARDWARE Dev1 (PCI-6024E), no watchdog, heartbeat on Dev1/port0/line0 (0.5 s)"
    )
    assert "not available on Dev1" in rig.watchdog_note and "-200662" in rig.watchdog_note


@pytest.mark.parametrize("terminal", ["RSE", "NRSE", "DIFF"])
def test_terminal_configuration_and_ranges_come_from_the_rig_file(terminal: str) -> None:
    driver = FakeDriver()
    rig_with(
        driver, terminal=terminal, ai_channel="ai3", ai_min_v=-5.0, ai_max_v=7.5, ao_channel="ao1"
    ).open()
    assert ("open_ai", "Dev1/ai3", terminal, -5.0, 7.5, 0.5) in driver.calls
    assert ("open_ao", "Dev1/ao1", 0.0, 5.0, 0.5) in driver.calls


def test_each_cycle_is_one_read_and_one_write_without_other_calls() -> None:
    driver = FakeDriver()
    rig = DaqmxRig(LAB, driver)
    rig.open()
    driver.calls.clear()
    driver.ai_override_v = 2.5
    r = rig.read(0)
    rig.write(3.0)
    assert driver.calls == [("ai.read",), ("ao.write", 3.0)]
    assert r.status == Status.OK and r.level_v == 2.5


def test_calibration_of_the_rig_file_is_applied() -> None:
    driver = FakeDriver()
    cfg = dataclasses.replace(
        LAB, scaling=dataclasses.replace(LAB.scaling, gain=1.25, offset_v=0.2)
    )
    rig = DaqmxRig(cfg, driver)
    rig.open()
    driver.ai_override_v = 2.2
    assert rig.read(0).level_v == pytest.approx(1.25 * (2.2 - 0.2))


def test_close_writes_zero_then_releases_watchdog_ao_ai() -> None:
    driver = FakeDriver(devices=[FakeDevice(has_watchdog=True)])
    rig = DaqmxRig(LAB, driver)
    rig.open()
    rig.write(4.0)
    driver.calls.clear()
    rig.close()
    assert driver.calls == [
        ("ao.write", 0.0),
        ("wd.close",),
        ("ao.close",),
        ("ai.close",),
        ("do.write", False),  # the heartbeat line low and released last, after 0 V
        ("do.close",),
    ]
    assert driver.ao_v == 0.0 and not rig.is_open


def test_close_still_releases_everything_when_zero_cannot_be_written() -> None:
    driver = FakeDriver()
    rig = DaqmxRig(LAB, driver)
    rig.open()
    rig.write(2.0)
    driver.fail["ao.write"] = daq_error(-200045)
    with pytest.raises(DaqmxWriteError, match="could not write 0 V"):
        rig.close()
    assert all(t.closed for t in driver.open_tasks)


# --- error mapping ----------------------------------------------------------------------------


def test_absent_device() -> None:
    err = open_error(FakeDriver(devices=[FakeDevice(name="Dev2")]))
    assert err.code == -200220
    assert "device 'Dev1' is not there" in str(err)
    assert "DAQmx -200220" in str(err) and "tankctl devices" in str(err)


def test_missing_channel() -> None:
    driver = FakeDriver()
    err = open_error(driver, ai_channel="ai16")
    assert err.code == -200170
    assert str(err).startswith("AI channel Dev1/ai16 does not exist on Dev1 (DAQmx -200170)")
    assert set(driver.ao_history) == {0.0}  # only 0 V ever reached the AO


@pytest.mark.parametrize("code", [-50103, -200022])
def test_resource_reserved_by_another_program(code: int) -> None:
    driver = FakeDriver(ao_v=1.5)
    driver.fail["open_ao"] = daq_error(code)
    err = open_error(driver)
    assert err.code == code
    assert "AO channel Dev1/ao0 is in use by another program" in str(err)
    assert "NI MAX test panel" in str(err)
    assert driver.ao_history == []  # nothing written by us: the other program owns it


def test_a_setting_the_device_refuses() -> None:
    err = open_error(FakeDriver(devices=[FakeDevice(terminals=("DIFF",))]), terminal="RSE")
    assert err.code == -200077
    assert "AI channel Dev1/ai0: the device refuses a setting of the rig file" in str(err)


def test_another_product_under_the_device_name_is_refused() -> None:
    driver = FakeDriver(devices=[FakeDevice(product_type="USB-6211")])
    err = open_error(driver)
    assert "Dev1 is a USB-6211, the rig file expects a PCI-6024E" in str(err)
    assert driver.calls == [("device", "Dev1")]
    rig_with(FakeDriver(devices=[FakeDevice(product_type="USB-6211")]), product_type="").open()


def test_read_failure_is_a_read_error_reading_with_the_code() -> None:
    driver = FakeDriver()
    rig = DaqmxRig(LAB, driver)
    rig.open()
    driver.fail["ai.read"] = daq_error(-200279, "Task Name: _unnamedTask<0>")
    r = rig.read(0)
    assert r.status == Status.READ_ERROR
    assert r.message == (
        "AI channel Dev1/ai0: DAQmx -200279: "
        "The application is not able to keep up with the hardware acquisition."
    )


def test_write_failure_is_a_fatal_write_error_with_the_code() -> None:
    driver = FakeDriver()
    rig = DaqmxRig(LAB, driver)
    rig.open()
    driver.fail["ao.write"] = daq_error(-200045)
    with pytest.raises(WriteError) as info:
        rig.write(2.0)
    assert isinstance(info.value, DaqmxWriteError) and info.value.code == -200045
    assert info.value.exit_code == EXIT_FAULT
    assert "device 'Dev1' is not there" in str(info.value)


def test_nothing_outside_the_limits_or_not_finite_reaches_the_driver() -> None:
    driver = FakeDriver()
    rig = DaqmxRig(LAB, driver)
    rig.open()
    for u in (-1e9, -0.0, 1e-12, 4.999, 5.0001, 1e300, math.nan, math.inf, -math.inf):
        rig.write(u)
    assert all(0.0 <= v <= 5.0 for v in driver.ao_history)  # the fake refuses non-finite


# --- watchdog ---------------------------------------------------------------------------------


def cdaq_driver() -> FakeDriver:
    return FakeDriver(
        devices=[
            FakeDevice(name="cDAQ1Mod1", product_type="NI 9263", ai_channels=0, ao_channels=4),
            FakeDevice(name="cDAQ1Mod2", product_type="NI 9201", ao_channels=0),
            FakeDevice(name="cDAQ1", product_type="cDAQ-9174", has_watchdog=True),
        ]
    )


def test_watchdog_on_a_cdaq_chassis_is_armed_and_kicked_every_read() -> None:
    driver = cdaq_driver()
    rig = rig_with(
        driver,
        device="cDAQ1Mod1",
        product_type="NI 9263",
        ai_channel="ai0",
        watchdog_device="cDAQ1",
        watchdog_timeout_s=0.5,
        heartbeat=None,
    )
    # ai on another module: this rig uses one device name, so give the module its AI.
    driver.devices_[0].ai_channels = 1
    rig.open()
    assert ("open_watchdog", "cDAQ1", "cDAQ1Mod1/ao0", 0.5, 0.0) in driver.calls
    assert driver.call_names().index("open_watchdog") < driver.call_names().index("open_ao")
    assert rig.description.endswith("watchdog 0.5 s, heartbeat off: the relay is not driven")
    driver.calls.clear()
    rig.read(0)
    rig.read(1)
    assert driver.calls == [("wd.kick",), ("ai.read",), ("wd.kick",), ("ai.read",)]


def test_an_expired_watchdog_is_fatal_and_safe_clears_it_to_write_zero() -> None:
    driver = FakeDriver(devices=[FakeDevice(has_watchdog=True)])
    rig = DaqmxRig(LAB, driver)
    rig.open()
    rig.write(3.0)
    assert driver.watchdog is not None
    driver.watchdog.expire()
    assert driver.ao_v == 0.0  # the hardware did it
    with pytest.raises(DaqmxWriteError, match=r"watchdog expired .* set the pump to 0 V"):
        rig.write(3.0)
    rig.safe()
    assert ("wd.clear_expiration",) in driver.calls and driver.ao_history[-1] == 0.0


def test_watchdog_off_is_not_tried_and_required_refuses_a_device_without_one() -> None:
    driver = FakeDriver()
    rig_with(driver, watchdog="off").open()
    assert "open_watchdog" not in driver.call_names()
    err = open_error(FakeDriver(), watchdog="required")
    assert "required by the rig file but not available" in str(err)
    assert err.code == -200662


def test_a_failed_kick_is_a_read_error() -> None:
    driver = FakeDriver(devices=[FakeDevice(has_watchdog=True)])
    rig = DaqmxRig(LAB, driver)
    rig.open()
    driver.fail["wd.kick"] = daq_error(-200045)
    assert rig.read(0).status == Status.READ_ERROR


# --- force_zero_output (for the supervisor) -----------------------------------------------


def test_force_zero_output_writes_only_zero_and_releases() -> None:
    driver = FakeDriver(ao_v=4.2)
    note = force_zero_output(LAB.hardware, driver)  # type: ignore[arg-type]
    assert driver.calls == [
        ("open_ao", "Dev1/ao0", 0.0, 5.0, 0.5),
        ("ao.write", 0.0),
        ("ao.close",),
    ]
    assert driver.ao_v == 0.0 and note == "Dev1/ao0: 0 V written"


def test_force_zero_output_waits_for_the_dead_process_to_release_the_channel() -> None:
    driver = FakeDriver(ao_v=4.2)
    driver.reserved = {"Dev1/ao0"}
    driver.reserved_for = 3
    sleeps: list[float] = []
    note = force_zero_output(LAB.hardware, driver, sleep=sleeps.append)  # type: ignore[arg-type]
    assert sleeps == [0.2, 0.2, 0.2]
    assert driver.ao_v == 0.0 and "attempt 4" in note


def test_force_zero_output_gives_up_with_one_line() -> None:
    driver = FakeDriver(ao_v=4.2)
    driver.reserved = {"Dev1/ao0"}
    with pytest.raises(RigUnavailableError, match="in use by another program") as info:
        force_zero_output(LAB.hardware, driver, attempts=3, sleep=lambda s: None)  # type: ignore[arg-type]
    assert isinstance(info.value, DaqmxUnavailableError) and info.value.code == -50103
    assert driver.ao_v == 4.2  # honest: nothing could be written


def test_force_zero_output_after_the_watchdog_expired() -> None:
    driver = FakeDriver(devices=[FakeDevice(has_watchdog=True)])
    DaqmxRig(LAB, driver).open()
    assert driver.watchdog is not None
    driver.watchdog.expire()
    note = force_zero_output(LAB.hardware, driver)  # type: ignore[arg-type]
    assert "watchdog expired, the device holds 0 V" in note


# --- rig file validation ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("hardware", "message"),
    [
        ("{backend: daqmx, ai_min_v: -5, ai_max_v: 5}", "cannot see the NE43 fault signals"),
        ("{backend: daqmx, ai_min_v: 0, ai_max_v: 10}", "cannot see the NE43 fault signals"),
        (
            "{backend: daqmx, terminal: PSEUDO}",
            "hardware.terminal: expected one of RSE, NRSE, DIFF",
        ),
        ("{backend: daqmx, device: ' '}", "hardware.device must name a device"),
        ("{backend: daqmx, ao_max_v: 4}", "output limits 0..5 V are outside the AO range 0..4 V"),
        ("{backend: daqmx, watchdog: maybe}", "hardware.watchdog: expected one of auto, off"),
        ("{backend: daqmx, plant: {model: fopdt}}", "hardware.plant: unknown key"),
        ("{backend: nidaq}", "hardware.backend: expected one of sim, daqmx, got 'nidaq'"),
    ],
)
def test_bad_daqmx_rig_files_get_one_line(tmp_path: Path, hardware: str, message: str) -> None:
    p = tmp_path / "rig.yaml"
    p.write_text(f"hardware: {hardware}\n")
    with pytest.raises(ConfigError) as info:
        load_file(RigConfig, p)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_lab_tank_rig_file() -> None:
    hw = LAB.hardware
    assert isinstance(hw, DaqmxHardware)
    assert (hw.device, hw.ai_physical, hw.ao_physical) == ("Dev1", "Dev1/ai0", "Dev1/ao0")
    assert (hw.ai_min_v, hw.ai_max_v) == (-10.0, 10.0)
    assert (LAB.output.u_min_v, LAB.output.u_max_v) == (0.0, 5.0)
