"""Keys → commands, key decoding, and the driver's use of a real runtime."""

from __future__ import annotations

import io

import pytest
from rich.console import Console

from tankctl.console.keys import Current, KeyHandler, Limits
from tankctl.console.live import ConsoleDriver
from tankctl.console.snapshot import observe, static_from, take
from tankctl.console.terminal import decode
from tankctl.runtime.assembly import build_runtime
from tankctl.runtime.clock import VirtualClock
from tankctl.runtime.lockstep import sim_plan
from tankctl.runtime.loop import Command, Runtime
from tankctl.runtime.plan import RunPlan

LIMITS = Limits(0.0, 80.0, 0.0, 5.0, ("ntsmc", "tsmc", "smc", "pid"))
AUTO = Current(setpoint_pct=40.0, manual_u_v=0.0, mode="AUTO")
MANUAL = Current(setpoint_pct=40.0, manual_u_v=2.0, mode="MANUAL")


class FakeTime:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def handler() -> tuple[KeyHandler, FakeTime]:
    clock = FakeTime()
    return KeyHandler(LIMITS, now=clock), clock


def cmd(kind: str, value: float | str | None = None) -> Command:
    return Command(kind, value, "console")


def feed(h: KeyHandler, keys: str | list[str], cur: Current = AUTO) -> list[Command]:
    out: list[Command] = []
    for k in keys:
        out += h.feed(k, cur)
    return out


@pytest.mark.parametrize(
    ("key", "expected"),
    [
        ("up", cmd("setpoint", 41.0)),
        ("+", cmd("setpoint", 41.0)),
        ("down", cmd("setpoint", 39.0)),
        ("-", cmd("setpoint", 39.0)),
        ("pgup", cmd("setpoint", 45.0)),
        (">", cmd("setpoint", 45.0)),
        ("pgdn", cmd("setpoint", 35.0)),
        ("<", cmd("setpoint", 35.0)),
        ("m", cmd("manual")),
        ("a", cmd("auto")),
        ("k", cmd("ack")),
    ],
)
def test_single_keys(key: str, expected: Command) -> None:
    h, _ = handler()
    assert h.feed(key, AUTO) == [expected]


def test_held_key_steps_from_the_value_asked_for_until_it_is_stale() -> None:
    h, clock = handler()
    # The loop has not applied the first step yet: the shown setpoint is still 40.
    assert feed(h, ["up", "up", "up"]) == [cmd("setpoint", v) for v in (41.0, 42.0, 43.0)]
    clock.t += 5.0  # long after: step from what the runtime shows
    assert h.feed("up", AUTO) == [cmd("setpoint", 41.0)]


def test_steps_clamp_to_the_allowed_range_and_say_so() -> None:
    h, _ = handler()
    near = Current(setpoint_pct=78.0, manual_u_v=0.0, mode="AUTO")
    assert h.feed("pgup", near) == [cmd("setpoint", 80.0)]
    assert "limited to 80 %" in h.notice
    assert h.feed("up", near) == []  # still pending at 80: nothing more to send
    assert "upper limit (80 %)" in h.notice
    low = Current(setpoint_pct=0.0, manual_u_v=0.0, mode="AUTO")
    h2, _ = handler()
    assert h2.feed("down", low) == [] and "lower limit" in h2.notice


def test_typed_setpoint_with_backspace_enter_and_esc() -> None:
    h, _ = handler()
    assert feed(h, ["s", "4", "7", "backspace", "5"]) == []
    assert "setpoint % (0..80" in h.prompt_line() and h.prompt_line().endswith("> 45_")
    assert h.feed("enter", AUTO) == [cmd("setpoint", 45.0)]
    assert h.prompt is None
    assert feed(h, ["s", "9", "esc"]) == [] and "cancelled" in h.notice


def test_typed_values_out_of_range_go_to_the_runtime_to_be_refused() -> None:
    h, _ = handler()
    assert feed(h, [*"s95", "enter"]) == [cmd("setpoint", 95.0)]
    out = feed(h, [*"s4x", "enter"])
    assert out == [cmd("invalid", "setpoint '4x': not a number")]
    assert feed(h, ["s", "enter"]) == [] and "empty" in h.notice


def test_manual_output_keys() -> None:
    h, _ = handler()
    assert h.feed("right", AUTO) == [] and "MANUAL" in h.notice
    assert feed(h, ["right", "right"], MANUAL) == [cmd("output", 2.1), cmd("output", 2.2)]
    assert h.feed("left", MANUAL) == [cmd("output", 2.1)]
    assert feed(h, [*"o3.5", "enter"], MANUAL) == [cmd("output", 3.5)]
    top = Current(setpoint_pct=40.0, manual_u_v=5.0, mode="MANUAL")
    h2, _ = handler()
    assert h2.feed("right", top) == [] and "already at 5 V" in h2.notice


def test_controller_by_digit_or_name() -> None:
    h, _ = handler()
    assert feed(h, ["c", "4"]) == [cmd("controller", "pid")]
    assert feed(h, [*"cSMC", "enter"]) == [cmd("controller", "smc")]
    assert h.feed("c", AUTO) == []
    assert "1 ntsmc  2 tsmc  3 smc  4 pid" in h.prompt_line()


def test_stop_needs_confirmation() -> None:
    h, _ = handler()
    assert h.feed("q", AUTO) == []
    assert "[y/N]" in h.prompt_line()
    assert h.feed("n", AUTO) == [] and h.notice == "stop cancelled"
    assert feed(h, ["q", "y"]) == [cmd("stop")]
    assert feed(h, ["q", "enter"]) == []  # only y stops


def test_suspend_keys_explain_themselves_and_unknown_keys_do_nothing() -> None:
    h, _ = handler()
    assert h.feed("ctrl-z", AUTO) == [] and "Ctrl-Z is off" in h.notice
    assert h.feed("z", AUTO) == [] and "does nothing" in h.notice


@pytest.mark.parametrize(
    ("data", "keys"),
    [
        ("\x1b[A\x1b[B\x1b[C\x1b[D", ["up", "down", "right", "left"]),
        ("\x1bOA\x1bOB", ["up", "down"]),
        ("\x1b[5~\x1b[6~", ["pgup", "pgdn"]),
        ("\x1b[1;2A", ["up"]),
        ("s45\r", ["s", "4", "5", "enter"]),
        ("\n\x7f\x08", ["enter", "backspace", "backspace"]),
        ("\x1b", ["esc"]),
        ("\x1b[", ["esc"]),
        ("q\x1a\x1c\x03", ["q", "ctrl-z", "ctrl-\\", "ctrl-c"]),
        ("\x1b[99X+", ["+"]),
    ],
)
def test_decode(data: str, keys: list[str]) -> None:
    assert decode(data) == keys


# --- the driver on a real runtime (lock-step, no terminal) --------------------------------


def lockstep_runtime(duration_s: float = 30.0) -> tuple[RunPlan, Runtime]:
    plan = sim_plan(setpoint_pct=40.0, duration_s=duration_s)
    runtime, _ = build_runtime(plan, clock=VirtualClock())
    return plan, runtime


def test_snapshot_of_a_finished_run_and_the_driver_frame() -> None:
    plan, runtime = lockstep_runtime()
    runtime.run()
    static = static_from(runtime, plan.gains.name, "", plan.speed)
    assert static.backend == "sim" and static.setpoint_max_pct == 80.0
    con = Console(file=io.StringIO(), width=120, height=40, record=True, color_system=None)
    driver = ConsoleDriver(runtime, static, console=con, keys=False, screen=False)
    observe(driver.trend, runtime)
    snap = take(runtime, static, driver.trend)
    assert snap.started and snap.mode == "STOPPED" and snap.t_s == pytest.approx(30.0)
    assert snap.controller == "ntsmc" and "h1" in snap.gains
    assert snap.events[0].message.startswith("STOPPED")  # newest first
    con.print(driver.frame())
    text = con.export_text()
    assert " STOPPED " in text and "SIMULATED TANK (fopdt)" in text
    assert "log none (not logged)" in text
    assert "keys off" in text


def test_driver_keys_reach_the_runtime_inbox() -> None:
    plan, runtime = lockstep_runtime()
    static = static_from(runtime, plan.gains.name, "", plan.speed)
    con = Console(file=io.StringIO(), width=100, height=30)
    driver = ConsoleDriver(runtime, static, console=con, keys=False, screen=False)
    for key in ["up", "m", "q", "y"]:
        driver.on_key(key)
    assert runtime.commands.drain() == [cmd("setpoint", 41.0), cmd("manual"), cmd("stop")]
    driver.on_key("ctrl-c")
    result = runtime.run()
    assert result.exit_code == 130 and "Ctrl-C" in result.reason


def test_hardware_run_over_the_fake_driver_shows_the_hardware_banner() -> None:
    """The real DAQmx backend over the fake driver (tests/fake_daqmx.py): the console
    names the device and never says SIMULATED."""
    from fake_daqmx import FakeDriver

    from tankctl.config import FopdtPlant, load_rig
    from tankctl.hal.daqmx.rig import DaqmxRig

    lab = load_rig("lab-tank")[0]
    plan = sim_plan(rig=lab, setpoint_pct=40.0, duration_s=10.0)
    rig = DaqmxRig(lab, FakeDriver(plant=FopdtPlant(), period_s=plan.run.period_s))
    runtime, _ = build_runtime(plan, clock=VirtualClock(), rig=rig)
    assert runtime.run().exit_code == 0
    static = static_from(runtime, plan.gains.name, "", 1.0)
    assert static.backend == "daqmx"
    con = Console(file=io.StringIO(), width=120, height=40, record=True, color_system=None)
    con.print(ConsoleDriver(runtime, static, console=con, keys=False, screen=False).frame())
    first = con.export_text().splitlines()[0]
    assert first.startswith(f" {rig.description} ") and rig.description.startswith("HARDWARE ")
    assert "SIMULATED" not in con.export_text()


def test_d_toggles_the_details_view_and_sends_nothing() -> None:
    h, _ = handler()
    assert h.details is False
    assert h.feed("d", AUTO) == [] and h.details is True
    assert h.feed("d", AUTO) == [] and h.details is False
    assert h.notice == ""
