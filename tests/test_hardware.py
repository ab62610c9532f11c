"""Opt-in tests against NI-DAQmx and a real or NI MAX simulated device: ``pytest --hardware``.

The rig file is ``$TANKCTL_HW_RIG`` (default ``lab-tank``); for an NI MAX simulated
PCI-6024E named Dev1 the shipped lab-tank.yaml works as is. The contract suite in
test_rig_contract.py also runs on the device (its ``daqmx-hw`` cases). A simulated
device's AI returns a test signal, not a tank: the closed loop may trip on NE43 or
alarms there, which is the safety doing its job; what must hold is that the loop
runs its 30 s on the driver, every sample is logged with its read/write times, no
read or write fails, and the run ends at 0 V.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from mcap_check import read_validated

pytestmark = pytest.mark.hardware

RIG = os.environ.get("TANKCTL_HW_RIG", "lab-tank")


def test_closed_loop_30_s(tmp_path: Path) -> None:
    import numpy as np

    from tankctl.runtime.assembly import build_runtime, plan_run

    log = tmp_path / "hw.mcap"
    plan = plan_run(rig=RIG, controller="ntsmc", setpoint_pct=40.0, duration_s=30.0, log=str(log))
    runtime, _ = build_runtime(plan)
    result = runtime.run()
    data = read_validated(log)
    samples = data["/tank/sample"]
    events = [f"{e['kind']}: {e['message']}" for e in data["/tank/event"]]
    assert result.exit_code in (0, 1), result.reason
    driver_faults = [e for e in events if e.startswith("fault:") and "channel " in e]
    assert not driver_faults and not any("read error" in e for e in events)
    assert len(samples) >= 290  # 301 unless deadlines were missed (counted, logged)
    assert "output 0 V" in events[-1]
    read_us = np.array([s["read_us"] for s in samples])
    write_us = np.array([s["write_us"] for s in samples])
    print(
        f"\n{runtime.rig.description}: read p50/p99/max {np.percentile(read_us, 50):.0f}/"
        f"{np.percentile(read_us, 99):.0f}/{read_us.max():.0f} µs, write p50/p99/max "
        f"{np.percentile(write_us, 50):.0f}/{np.percentile(write_us, 99):.0f}/"
        f"{write_us.max():.0f} µs, misses {result.misses}, exit {result.exit_code}"
    )


def test_force_zero_output_after_a_killed_process() -> None:
    from tankctl.config import DaqmxHardware, load_rig
    from tankctl.hal.daqmx.rig import force_zero_output

    hw = load_rig(RIG)[0].hardware
    assert isinstance(hw, DaqmxHardware)
    # A process that drives 1 V and dies without cleaning up (the E Series keeps 1 V).
    killer = (
        "import os; from tankctl.config import load_rig; "
        "from tankctl.hal.daqmx.rig import DaqmxRig; "
        "from tankctl.hal.daqmx.driver import load_driver; "
        f"r = DaqmxRig(load_rig({RIG!r})[0], load_driver()); r.open(); r.write(1.0); os._exit(9)"
    )
    assert subprocess.run([sys.executable, "-c", killer], timeout=60).returncode == 9
    note = force_zero_output(hw)
    assert note.startswith(f"{hw.ao_physical}: 0 V written")


def test_tankctl_devices_lists_the_rig_device() -> None:
    from tankctl.config import DaqmxHardware, load_rig

    hw = load_rig(RIG)[0].hardware
    assert isinstance(hw, DaqmxHardware)
    out = subprocess.run(
        [sys.executable, "-m", "tankctl", "devices"], capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0, out.stderr
    assert any(line.split()[:1] == [hw.device] for line in out.stdout.splitlines()[1:])


def test_tankctl_check_on_the_device() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "tankctl", "check", "--rig", RIG, "--reads", "100"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode in (0, 1), out.stderr  # 1: the signal is outside NE43 (simulated AI)
    assert out.stdout.rstrip().endswith("output 0 V, rig closed")
