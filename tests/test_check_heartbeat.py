"""``tankctl check --heartbeat``: K1 must pick up on the heartbeat and drop within its
timeout when it stops (line left high). On the fake driver (readback read and timed, or the
operator's answers injected on stdin) and on the virtual tank's relay."""

from __future__ import annotations

import dataclasses
import io
import subprocess
from pathlib import Path

import pytest
from fake_daqmx import FakeDriver

from tankctl.cli.commands import check
from tankctl.cli.main import build_parser
from tankctl.config import DaqmxHeartbeat, load_rig
from tankctl.hal.daqmx.rig import DaqmxRig
from tankctl.runtime.clock import VirtualClock

LINE, BACK = "Dev1/port0/line0", "Dev1/port0/line1"


def session(
    monkeypatch: pytest.MonkeyPatch,
    driver: FakeDriver,
    answers: str = "",
    readback: bool = False,
    extra: tuple[str, ...] = (),
) -> int:
    lab, path = load_rig("lab-tank")
    hb = DaqmxHeartbeat(line=LINE, readback_line=BACK if readback else "")
    cfg = dataclasses.replace(lab, hardware=dataclasses.replace(lab.hardware, heartbeat=hb))
    args = build_parser().parse_args(
        ["check", "--rig", "lab-tank", "--reads", "5", "--heartbeat", *extra]
    )
    check._check_flags(args, cfg)
    monkeypatch.setattr("sys.stdin", io.StringIO(answers))
    clock = VirtualClock()
    driver.clock = clock.now_ns
    driver.ai_override_v = 2.0
    return check._session(args, cfg, path, DaqmxRig(cfg, driver), clock, "19.5.0")


def lines(capsys: pytest.CaptureFixture[str]) -> list[str]:
    return capsys.readouterr().out.splitlines()


def test_the_operator_confirms_pick_up_and_drop(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    driver = FakeDriver()
    assert session(monkeypatch, driver, "yes\nyes\n") == 0
    out = lines(capsys)
    assert any("Did K1 pick up" in ln for ln in out) and any("Did K1 drop" in ln for ln in out)
    # (a question and the next line share a line here: the answer's newline is the terminal's)
    assert out[-2].endswith(
        "  heartbeat: K1 picked up and dropped (operator; heartbeat relay on Dev1/port0/line0)"
    )
    toggles = driver.do_history[1:-1]  # between the open's low and the close's low
    assert len(toggles) == 21 and toggles[-1] is True  # toggled, then left high
    assert toggles == [k % 2 == 0 for k in range(21)]
    assert driver.do_history[-1] is False and driver.call_names()[-1] == "do.close"
    assert driver.ao_v == 0.0 and set(driver.ao_history) == {0.0}  # never drove the pump


@pytest.mark.parametrize(
    ("answers", "why"),
    [("no\n", "did not pick up on the heartbeat"), ("yes\nno\n", "did not drop when the")],
)
def test_a_no_is_one_failure_line_and_exit_1(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], answers: str, why: str
) -> None:
    assert session(monkeypatch, FakeDriver(), answers) == 1
    failed = [ln for ln in lines(capsys) if "FAILED" in ln]
    assert len(failed) == 1 and why in failed[0]


def test_the_readback_times_the_drop(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    driver = FakeDriver()
    driver.k1_timeout_ns = 500_000_000  # a retriggerable 0.5 s watchdog relay
    assert session(monkeypatch, driver, readback=True, extra=("--yes",)) == 0
    out = lines(capsys)
    assert not any("Did K1" in ln for ln in out)  # nothing asked: it was read back
    assert (
        "  heartbeat: K1 picked up, and dropped 0.500 s after the last edge (timeout 0.5 s)" in out
    )


def test_a_relay_held_by_the_level_fails(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    driver = FakeDriver()
    driver.readback = True  # K1 wired to the level: the line left high keeps it held
    assert session(monkeypatch, driver, readback=True) == 1
    failed = [ln for ln in lines(capsys) if "FAILED" in ln]
    assert failed == [
        "  FAILED: heartbeat: K1 still held 0.6 s after the last edge (timeout 0.5 s): it "
        "follows the level, not the edges, or its timeout is longer than the rig file says"
    ]


def test_a_relay_that_never_picks_up_fails(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    driver = FakeDriver()
    driver.readback = False
    assert session(monkeypatch, driver, readback=True) == 1
    failed = [ln for ln in lines(capsys) if "FAILED" in ln]
    assert len(failed) == 1 and "did not pick up" in failed[0]


def test_yes_cannot_answer_for_the_operator() -> None:
    from tankctl.core.errors import UsageError

    lab = load_rig("lab-tank")[0]
    args = build_parser().parse_args(["check", "--heartbeat", "--yes"])
    with pytest.raises(UsageError, match="only the operator can say"):
        check._check_flags(args, lab)


def test_on_the_virtual_tank_and_a_rig_without_relay(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    rig = tmp_path / "r.yaml"
    rig.write_text("name: r\nhardware: {backend: sim, heartbeat: {timeout_s: 0.5}}\n")
    out = subprocess.run(
        [*tankctl_cmd, "check", "--rig", str(rig), "--heartbeat"],
        capture_output=True,
        text=True,
        env=subprocess_env,
        timeout=60,
    )
    assert out.returncode == 0, out
    assert "heartbeat: K1 picked up, and dropped 0.500 s after the last edge" in out.stdout
    out = subprocess.run(
        [*tankctl_cmd, "check", "--rig", "sim", "--heartbeat"],
        capture_output=True,
        text=True,
        env=subprocess_env,
        timeout=60,
    )
    assert out.returncode == 2 and out.stderr.count("\n") == 1
    assert "drives no heartbeat relay" in out.stderr


def test_the_output_test_holds_the_relay_with_an_edge_after_each_write(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """``check --output-test`` drives the pump through K1 as a run does: one edge after each
    write, so the VFD has its enable during the test; 0 V and the line low after it."""
    driver = FakeDriver()
    lab, path = load_rig("lab-tank")
    args = build_parser().parse_args(
        ["check", "--rig", "lab-tank", "--reads", "5", "--output-test", "1.0", "--hold", "1"]
    )
    clock = VirtualClock()
    driver.ai_override_v = 2.0
    assert check._session(args, lab, path, DaqmxRig(lab, driver), clock, "19.5.0") == 0
    names = [n for n in driver.call_names() if n in ("ao.write", "do.write")]
    first = names.index("ao.write", names.index("do.write"))  # after the open's low
    driving = names[first:]
    assert driving[: 2 * 11] == ["ao.write", "do.write"] * 11  # 1 s at 0.1 s: 11 writes
    assert driver.do_history[1:12] == [k % 2 == 0 for k in range(11)]
    assert driver.ao_v == 0.0 and driver.do_history[-1] is False


def test_a_relay_that_drops_ends_the_output_test_at_0_v() -> None:
    from tankctl.runtime.rigcheck import OutputTestAborted, output_test

    driver = FakeDriver()
    lab = load_rig("lab-tank")[0]
    hb = DaqmxHeartbeat(line=LINE, readback_line=BACK)
    cfg = dataclasses.replace(lab, hardware=dataclasses.replace(lab.hardware, heartbeat=hb))
    rig = DaqmxRig(cfg, driver)
    rig.open()
    clock = VirtualClock()
    driver.clock = clock.now_ns
    driver.k1_timeout_ns = 500_000_000
    driver.ai_override_v = 2.0
    real_read = rig.read

    def read(t_ns: int):  # K1's contact opens 0.5 s into the test (a wiring fault)
        if clock.now_ns() >= 500_000_000:
            driver.k1_timeout_ns = 0
        return real_read(t_ns)

    rig.read = read  # type: ignore[method-assign]
    with pytest.raises(OutputTestAborted, match="heartbeat relay on Dev1/port0/line0 dropped"):
        output_test(rig, clock, 1.0, 2.0, lambda line: None)
    assert driver.ao_v == 0.0
    rig.close()


def test_on_the_virtual_tank_the_output_test_runs_the_pump_through_the_relay(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from tankctl.config import SimHeartbeat
    from tankctl.hal.sim.rig import SimRig

    sim = load_rig("sim")[0]
    cfg = dataclasses.replace(
        sim, hardware=dataclasses.replace(sim.hardware, heartbeat=SimHeartbeat(0.5))
    )
    args = build_parser().parse_args(
        ["check", "--reads", "50", "--output-test", "2.5", "--hold", "20", "--yes"]
    )
    clock = VirtualClock()
    rig = SimRig(cfg, args.interval, spend=clock.spend, clock=clock.now_ns)
    assert check._session(args, cfg, Path("sim.yaml"), rig, clock, "") == 0
    assert rig.relay is not None and rig.relay.dropped_at_ns is None  # held throughout
    assert rig.true_level_v > 0.3  # the pump filled the tank: the relay gave it power
