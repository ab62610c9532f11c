"""The DAQmx heartbeat line over the fake driver (tests/fake_daqmx.py): opened last and low,
one write per cycle right after the AO write, toggling; low and released last on every way
out; required/auto/off; the readback line trips the loop when K1 drops."""

from __future__ import annotations

import dataclasses

import pytest
from fake_daqmx import FakeDriver, daq_error

from tankctl.config import DaqmxHeartbeat, load_rig
from tankctl.hal.daqmx.heartbeat import DaqmxRelay, HeartbeatWriteError
from tankctl.hal.daqmx.rig import DaqmxRig, DaqmxUnavailableError
from tankctl.hal.relay import RelayState
from tankctl.runtime.assembly import build_runtime
from tankctl.runtime.clock import VirtualClock
from tankctl.runtime.lockstep import sim_plan

LAB = load_rig("lab-tank")[0]
LINE = "Dev1/port0/line0"
BACK = "Dev1/port0/line1"


def lab_with(**heartbeat: object) -> DaqmxRig:
    hb = dataclasses.replace(DaqmxHeartbeat(line=LINE), **heartbeat)
    cfg = dataclasses.replace(LAB, hardware=dataclasses.replace(LAB.hardware, heartbeat=hb))
    return DaqmxRig(cfg, FakeDriver(plant=load_rig("sim")[0].hardware.plant))  # type: ignore[union-attr]


def driver_of(rig: DaqmxRig) -> FakeDriver:
    assert isinstance(rig._driver, FakeDriver)
    return rig._driver


def run_loop(rig: DaqmxRig, duration_s: float = 2.0):
    """The real loop (virtual clock) with the daqmx rig over the fake driver."""
    plan = sim_plan(setpoint_pct=40, duration_s=duration_s, period_s=0.1)
    plan = dataclasses.replace(plan, rig=rig.rig, log_path=None)
    runtime, _ = build_runtime(plan, clock=VirtualClock(), rig=rig)
    runtime.publisher.kept = []
    return runtime, runtime.run()


def test_the_loop_writes_the_line_once_per_cycle_after_the_ao_and_clears_it_last() -> None:
    rig = lab_with()
    runtime, result = run_loop(rig)
    driver = driver_of(rig)
    assert result.exit_code == 0 and result.samples == 21
    names = driver.call_names()
    assert names.count("open_do") == 1 and "open_di" not in names
    cycle = [n for n in names if n in ("ai.read", "ao.write", "do.write")]
    first = cycle.index("ai.read")
    # every cycle: read, write, then exactly one heartbeat write
    body = cycle[first : first + 3 * result.samples]
    assert body == ["ai.read", "ao.write", "do.write"] * result.samples
    toggles = driver.do_history[1 : 1 + result.samples]  # after the initial low
    assert toggles == [k % 2 == 0 for k in range(result.samples)]  # high, low, high, ...
    assert driver.do_history[0] is False and driver.do_history[-1] is False
    assert names[-2:] == ["do.write", "do.close"]  # low, then released: the last calls
    assert names.index("ao.close") < names.index("do.close")
    assert driver.ao_v == 0.0 and all(t.closed for t in driver.open_tasks)
    assert runtime.status().heartbeat_relay == RelayState.TOGGLING  # no readback: not seen


def test_no_edge_without_a_successful_ao_write() -> None:
    rig = lab_with()
    driver = driver_of(rig)
    runtime, _ = build_runtime(
        dataclasses.replace(sim_plan(setpoint_pct=40, duration_s=1.0), rig=rig.rig, log_path=None),
        clock=VirtualClock(),
        rig=rig,
    )
    original = rig.write
    calls = {"n": 0}

    def failing_write(u_v: float) -> None:  # the 4th cycle's AO write fails
        calls["n"] += 1
        if calls["n"] == 4:
            driver.fail["ao.write"] = daq_error(-200045)
        original(u_v)

    rig.write = failing_write  # type: ignore[method-assign]
    result = runtime.run()
    assert result.exit_code == 1
    assert driver.do_history[1:-1] == [True, False, True]  # 3 good writes, 3 edges, no 4th
    assert driver.do_history[-1] is False and driver.call_names()[-1] == "do.close"


def test_required_refuses_to_open_without_the_line_and_leaves_nothing_reserved() -> None:
    rig = lab_with(line="Dev1/port0/line9")  # an E Series has 8 lines
    with pytest.raises(DaqmxUnavailableError, match=r"heartbeat line Dev1/port0/line9") as info:
        rig.open()
    assert "\n" not in str(info.value) and info.value.exit_code == 2
    driver = driver_of(rig)
    assert all(t.closed for t in driver.open_tasks) and driver.ao_v == 0.0


def test_auto_goes_on_without_the_line_and_says_so_once() -> None:
    rig = lab_with(line="Dev1/port0/line9", mode="auto")
    runtime, result = run_loop(rig)
    assert result.exit_code == 0 and rig.relay is None
    assert "heartbeat NOT AVAILABLE on Dev1/port0/line9" in rig.description
    said = [e for e in runtime.publisher.recent_events if "NOT AVAILABLE" in e.message]
    assert len(said) == 1
    assert "do.write" not in driver_of(rig).call_names()
    assert runtime.status().heartbeat_relay == RelayState.OFF


def test_off_opens_no_line() -> None:
    rig = lab_with(mode="off")
    run_loop(rig, 0.5)
    assert "open_do" not in driver_of(rig).call_names()


def test_the_readback_trips_the_loop_when_k1_drops() -> None:
    rig = lab_with(readback_line=BACK)
    driver = driver_of(rig)
    runtime, _ = build_runtime(
        dataclasses.replace(sim_plan(setpoint_pct=40, duration_s=3.0), rig=rig.rig, log_path=None),
        clock=VirtualClock(),
        rig=rig,
    )
    runtime.publisher.kept = []
    original = rig.read

    def read(t_ns: int):  # K1 drops at 1 s (its contact opens)
        if t_ns >= 1_000_000_000:
            driver.readback = False
        return original(t_ns)

    rig.read = read  # type: ignore[method-assign]
    result = runtime.run()
    assert result.exit_code == 1 and result.trips == 1
    drop = next(e for e in runtime.publisher.recent_events if e.details.get("relay") == "dropped")
    assert drop.kind == "fault" and f"heartbeat relay on {LINE} dropped" in drop.message
    assert f"readback {BACK} reads 0" in drop.message and drop.t_s == pytest.approx(1.0)
    assert driver.ao_v == 0.0 and driver.ao_history[-1] == 0.0
    assert ("open_di", BACK, 0.5) in driver.calls and driver.call_names()[-1] == "di.close"


def test_the_readback_gives_k1_its_timeout_to_pick_up() -> None:
    now = [0]
    driver = FakeDriver()
    driver.readback = False
    relay = DaqmxRelay.open(driver, DaqmxHeartbeat(line=LINE, readback_line=BACK), 0.5)
    relay._now = lambda: now[0]
    assert relay.edge() and relay.state is RelayState.TOGGLING  # picking up
    now[0] = 400_000_000
    assert relay.edge()
    now[0] = 500_000_000
    assert not relay.edge() and "did not pick up" in relay.drop_detail()
    assert relay.rearm() is None
    driver.readback = True
    assert relay.edge() and relay.state is RelayState.HELD


def test_a_failed_heartbeat_write_is_fatal_with_one_line() -> None:
    driver = FakeDriver()
    relay = DaqmxRelay.open(driver, DaqmxHeartbeat(line=LINE), 0.5)
    driver.fail["do.write"] = daq_error(-200045)
    with pytest.raises(HeartbeatWriteError, match=f"heartbeat relay on {LINE}: DAQmx -200045"):
        relay.edge()
    with pytest.raises(HeartbeatWriteError, match=r"driving .* low"):
        relay.stop()
    assert driver.call_names()[-1] == "do.close"  # released even so
