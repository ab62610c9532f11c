"""``tankctl devices``, ``tankctl check`` and ``run --rig lab-tank``: one line when NI-DAQmx
is missing, the check session on the sim (subprocess) and on the fake driver (in-process:
Ctrl-C, sensor faults, calibration)."""

from __future__ import annotations

import io
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from fake_daqmx import FakeDevice, FakeDriver

from tankctl.cli.commands import check
from tankctl.cli.commands.devices import render
from tankctl.cli.main import build_parser
from tankctl.config import load_rig
from tankctl.core.units import ma_to_v
from tankctl.hal.daqmx.rig import DaqmxRig
from tankctl.runtime.clock import VirtualClock

ROOT = Path(__file__).resolve().parent.parent
BLOCK_NIDAQMX = (
    "import sys; sys.modules['nidaqmx'] = None; "  # as if the ni extra were not installed
    "from tankctl.cli.main import main; raise SystemExit(main())"
)
NI_COMMANDS = [
    ["devices"],
    ["check", "--rig", "lab-tank"],
    ["run", "--rig", "lab-tank", "--setpoint", "40", "--no-console"],
]


def driver_present() -> bool:
    try:
        from tankctl.hal.daqmx.driver import load_driver

        load_driver()
    except Exception:
        return False
    return True


def one_line(out: subprocess.CompletedProcess[str]) -> str:
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert "Traceback" not in out.stderr and out.stdout == ""
    return lines[0]


@pytest.mark.parametrize("args", NI_COMMANDS, ids=lambda a: a[0])
def test_without_the_ni_extra_one_line_and_exit_2(
    tmp_path: Path, subprocess_env: dict[str, str], args: list[str]
) -> None:
    log = tmp_path / "never.mcap"
    extra = ["--log", str(log)] if args[0] == "run" else []
    out = subprocess.run(
        [sys.executable, "-c", BLOCK_NIDAQMX, *args, *extra],
        capture_output=True,
        text=True,
        env=subprocess_env,
        timeout=60,
    )
    assert out.returncode == 2
    line = one_line(out)
    assert line == (
        f"tankctl {args[0]}: NI-DAQmx support is not installed: pip install nidaqmx "
        "(the 'ni' extra), then the NI-DAQmx driver"
    )
    assert not log.exists()


@pytest.mark.skipif(driver_present(), reason="the NI-DAQmx driver is installed here")
@pytest.mark.parametrize("args", NI_COMMANDS, ids=lambda a: a[0])
def test_without_the_ni_driver_one_line_and_exit_2(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str], args: list[str]
) -> None:
    pytest.importorskip("nidaqmx")
    log = tmp_path / "never.mcap"
    extra = ["--log", str(log)] if args[0] == "run" else []
    out = subprocess.run(
        [*tankctl_cmd, *args, *extra],
        capture_output=True,
        text=True,
        env=subprocess_env,
        timeout=60,
    )
    assert out.returncode == 2
    line = one_line(out)
    assert line.startswith(f"tankctl {args[0]}: the NI-DAQmx driver is not installed: ")
    assert "python -m nidaqmx installdriver" in line
    assert not log.exists()


def test_devices_lists_name_product_serial() -> None:
    driver = FakeDriver(
        devices=[
            FakeDevice(),
            FakeDevice(name="Dev2", product_type="USB-6211", serial=0, simulated=True),
        ]
    )
    assert render(driver) == [
        "NI-DAQmx 19.5.0: 2 device(s)",
        "  Dev1         PCI-6024E        serial 1234ABC    ai 16  ao 2",
        "  Dev2         USB-6211         no serial         ai 16  ao 2  NI MAX simulated",
    ]
    assert "none found" in render(FakeDriver(devices=[]))[1]


# --- check against the virtual tank (as a user runs it) -----------------------------------


def run_check(
    tankctl_cmd: list[str], env: dict[str, str], *args: str, stdin: str = ""
) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*tankctl_cmd, "check", *args],
        input=stdin,
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )


def test_check_on_the_sim_reads_and_ends_at_zero(
    tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    out = run_check(tankctl_cmd, subprocess_env, "--rig", "sim", "--reads", "200")
    assert out.returncode == 0, out.stderr
    text = out.stdout
    assert "SIMULATED TANK (fopdt): opened, output 0 V" in text
    assert "level: 200 reads, OK" in text
    assert "noise 1." in text  # the sim's 2 mV rms, quantized
    assert "NE43: OK (200 of 200 inside 3.6-21 mA)" in text
    assert text.rstrip().endswith("output 0 V, rig closed")


def test_output_test_needs_a_confirmation_before_anything_opens(
    tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    out = run_check(tankctl_cmd, subprocess_env, "--output-test", "1.0", stdin="no\n")
    assert out.returncode == 2
    assert "--output-test not confirmed: nothing was opened or driven" in out.stderr
    assert "opened" not in out.stdout.replace("nothing was opened", "")
    out = run_check(
        tankctl_cmd, subprocess_env, "--output-test", "1.0", "--hold", "2", stdin="yes\n"
    )
    assert out.returncode == 0, out.stderr
    assert "pump 1.000 V" in out.stdout and "output test done: output 0 V" in out.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--output-test", "3"], "--output-test: expected 0 < V <= 2.5, got 3"),
        (["--output-test", "nan"], "--output-test: expected a finite number"),
        (["--reads", "0"], "--reads: expected 1..100000"),
        (["--calibrate"], "--calibrate needs --known-level"),
        (["--known-level", "50"], "need --calibrate"),
        (["--calibrate", "--known-level", "50", "--empty-v", "0.1"], "go together"),
        (["--rig", "nope"], "no rig named 'nope'"),
    ],
)
def test_check_bad_flags_one_line(
    tankctl_cmd: list[str], subprocess_env: dict[str, str], args: list[str], message: str
) -> None:
    out = run_check(tankctl_cmd, subprocess_env, *args)
    assert out.returncode == 2
    assert message in one_line(out)


# --- check over the daqmx backend with the fake driver (in-process) ---------------------


class InterruptingClock(VirtualClock):
    """Ctrl-C arrives at the n-th wait."""

    def __init__(self, at: int):
        super().__init__()
        self.at = at
        self.waits = 0

    def sleep_until(self, deadline_ns: int) -> None:
        self.waits += 1
        if self.waits == self.at:
            raise KeyboardInterrupt
        super().sleep_until(deadline_ns)


def session(argv: list[str], driver: FakeDriver, clock: VirtualClock | None = None) -> int:
    args = build_parser().parse_args(["check", "--rig", "lab-tank", *argv])
    cfg, path = load_rig("lab-tank")
    rig = DaqmxRig(cfg, driver)
    return check._session(args, cfg, path, rig, clock or VirtualClock(), "19.5.0")


def test_ctrl_c_during_the_output_test_ends_at_zero(capsys: pytest.CaptureFixture[str]) -> None:
    driver = FakeDriver()
    driver.ai_override_v = 2.0
    code = session(
        ["--reads", "10", "--output-test", "1.5", "--yes"], driver, InterruptingClock(at=10 + 5)
    )
    assert code == 130
    assert 1.5 in driver.ao_history  # it was driving ...
    assert driver.ao_v == 0.0  # ... and it ended at 0 V
    assert all(t.closed for t in driver.open_tasks)
    out = capsys.readouterr().out
    assert "interrupted" in out and out.rstrip().endswith("output 0 V, rig closed")


def test_check_on_hardware_reports_driver_channels_watchdog(
    capsys: pytest.CaptureFixture[str],
) -> None:
    driver = FakeDriver()
    driver.ai_override_v = 2.0
    assert session(["--reads", "5"], driver) == 0
    out = capsys.readouterr().out
    assert (
        "HARDWARE Dev1 (PCI-6024E), no watchdog, heartbeat on Dev1/port0/line0 (0.5 s): "
        "opened, output 0 V"
    ) in out
    assert "NI-DAQmx 19.5.0 · AI Dev1/ai0 DIFF -10..10 V · AO Dev1/ao0 0..5 V" in out
    assert "watchdog: not available on Dev1 (DAQmx -200662" in out


def test_a_broken_loop_fails_the_check(capsys: pytest.CaptureFixture[str]) -> None:
    driver = FakeDriver()
    driver.ai_override_v = ma_to_v(0.0)
    assert session(["--reads", "5"], driver) == 1
    out = capsys.readouterr().out
    assert "level: 5 reads, SENSOR_FAULT" in out
    assert "0.00 mA below 3.6 mA: broken loop?" in out
    assert driver.ao_v == 0.0


# --- calibration --------------------------------------------------------------------------


@pytest.fixture
def rig_copy(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    (tmp_path / "hardware").mkdir()
    path = tmp_path / "hardware" / "lab-tank.yaml"
    shutil.copy(ROOT / "hardware" / "lab-tank.yaml", path)
    monkeypatch.setenv("TANKCTL_HOME", str(tmp_path))
    return path


def test_calibrate_from_two_given_points_rewrites_only_the_scaling(
    rig_copy: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    before = rig_copy.read_text()
    out = run_check(
        tankctl_cmd,
        subprocess_env,
        "--rig",
        str(rig_copy),
        "--calibrate",
        "--known-level",
        "50",
        "--empty-v",
        "0.020",
        "--known-v",
        "2.470",
        "--yes",
    )
    assert out.returncode == 0, out.stderr
    after = rig_copy.read_text()
    changed = [
        (a, b) for a, b in zip(before.splitlines(), after.splitlines(), strict=True) if a != b
    ]
    assert changed == [
        ("  gain: 1.0", "  gain: 1.02041"),
        ("  offset_v: 0.0", "  offset_v: 0.0200"),
    ]
    assert (rig_copy.parent / "lab-tank.yaml.bak").read_text() == before
    scaling = load_rig(str(rig_copy))[0].scaling
    assert (scaling.gain, scaling.offset_v) == (1.02041, 0.02)
    assert "scaling set to gain 1.02041, offset 0.02 V" in out.stdout


@pytest.mark.parametrize(
    ("empty", "known", "message"),
    [
        ("0.5", "0.4", "must be above the empty reading"),
        ("0.0", "0.5", "far from the nominal I/V"),
    ],
)
def test_calibrate_refuses_bad_points_and_keeps_the_file(
    rig_copy: Path,
    tankctl_cmd: list[str],
    subprocess_env: dict[str, str],
    empty: str,
    known: str,
    message: str,
) -> None:
    before = rig_copy.read_text()
    args = ["--rig", str(rig_copy), "--calibrate", "--known-level", "50"]
    out = run_check(
        tankctl_cmd, subprocess_env, *args, "--empty-v", empty, "--known-v", known, "--yes"
    )
    assert out.returncode == 2
    assert message in one_line(out)
    assert rig_copy.read_text() == before


def test_calibrate_interactively_measures_both_points(
    rig_copy: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    driver = FakeDriver()
    levels = iter([0.010, 2.010])

    class Operator(io.StringIO):
        """Presses Enter once the tank is at the next calibration point."""

        def readline(self, *args: Any) -> str:
            driver.ai_override_v = next(levels, None)
            return "\n" if driver.ai_override_v is not None else "yes\n"

    monkeypatch.setattr(sys, "stdin", Operator())
    args = build_parser().parse_args(
        ["check", "--rig", str(rig_copy), "--reads", "5", "--calibrate", "--known-level", "40"]
    )
    cfg, path = load_rig(str(rig_copy))
    assert check._session(args, cfg, path, DaqmxRig(cfg, driver), VirtualClock(), "19.5.0") == 0
    scaling = load_rig(str(rig_copy))[0].scaling
    assert (scaling.gain, scaling.offset_v) == (1.0, 0.01)
    assert driver.ao_v == 0.0
    assert "calibration 2/2: bring the tank to the known level 40 %" in capsys.readouterr().out
