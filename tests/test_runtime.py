"""The control loop in lock-step: order, deadlines, modes, commands, every exit at 0 V."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from tankctl.config import FaultSpec
from tankctl.core.errors import EXIT_FAULT, EXIT_INTERRUPTED, EXIT_OK
from tankctl.hal import Reading
from tankctl.hal.sim.rig import SimRig
from tankctl.runtime.assembly import build_runtime
from tankctl.runtime.clock import VirtualClock
from tankctl.runtime.lockstep import sim_plan, simulate
from tankctl.runtime.loop import Command, Commands, Runtime

TIMING = {"lateness_us", "cycle_us", "read_us", "law_us", "write_us", "publish_us"}


class RecordingRig:
    """Wraps the sim rig and records every call, to check order and the final 0 V."""

    def __init__(self, inner: SimRig):
        self.inner = inner
        self.backend = inner.backend
        self.description = inner.description
        self.calls: list[tuple[str, Any]] = []
        self.raise_on_read_at: int | None = None
        self.exc: BaseException = RuntimeError("boom")

    def open(self) -> None:
        self.calls.append(("open", None))
        self.inner.open()

    def read(self, t_ns: int) -> Reading:
        self.calls.append(("read", t_ns))
        if self.raise_on_read_at is not None and t_ns >= self.raise_on_read_at:
            raise self.exc
        return self.inner.read(t_ns)

    def write(self, u_v: float) -> None:
        self.calls.append(("write", u_v))
        self.inner.write(u_v)

    def safe(self) -> None:
        self.calls.append(("safe", 0.0))
        self.inner.safe()

    def close(self) -> None:
        self.calls.append(("close", None))
        self.inner.close()

    @property
    def output_v(self) -> float:
        return self.inner.u_v


def make(
    duration_s: float = 60.0, commands: Commands | None = None, **kw: Any
) -> tuple[Runtime, RecordingRig]:
    plan = sim_plan(setpoint_pct=kw.pop("setpoint_pct", 40.0), duration_s=duration_s, **kw)
    clock = VirtualClock()
    from tankctl.runtime.assembly import make_rig

    inner = make_rig(plan, clock)
    assert isinstance(inner, SimRig)
    rig = RecordingRig(inner)
    runtime, _ = build_runtime(plan, clock=clock, commands=commands, rig=rig)
    runtime.publisher.kept = []
    return runtime, rig


def samples(runtime: Runtime) -> list[tuple[Any, ...]]:
    return runtime.publisher.kept or []


def events(runtime: Runtime) -> list[str]:
    return [f"{e.kind}: {e.message}" for e in runtime.publisher.recent_events]


def test_one_sample_per_cycle_and_fixed_order() -> None:
    runtime, rig = make(duration_s=10.0)
    result = runtime.run()
    assert result.exit_code == EXIT_OK
    assert result.samples == 101 == len(samples(runtime))  # t = 0.0 .. 10.0
    assert [s[1] for s in samples(runtime)] == list(range(101))
    kinds = [c[0] for c in rig.calls]
    assert kinds[0] == "open"
    body = kinds[1 : 1 + 2 * 101]
    assert body[::2] == ["read"] * 101 and body[1::2] == ["write"] * 101
    assert kinds[-2:] == ["safe", "close"]
    assert rig.output_v == 0.0
    reads = [c[1] for c in rig.calls if c[0] == "read"]
    assert reads == [k * 100_000_000 for k in range(101)]  # absolute deadlines


def test_the_open_writes_zero_first() -> None:
    runtime, rig = make(duration_s=0.0)
    runtime.run()
    assert rig.inner.writes >= 2  # safe() at open, one cycle, safe() at the end


def test_lockstep_is_bit_identical_for_the_same_seed() -> None:
    def run(seed: int) -> list[tuple[Any, ...]]:
        runtime, _ = make(duration_s=120.0, seed=seed)
        runtime.run()
        from tankctl.log.schema import SAMPLE_FIELDS

        keep = [i for i, f in enumerate(SAMPLE_FIELDS) if f not in TIMING]
        return [tuple(s[i] for i in keep) for s in samples(runtime)]

    a, b, c = run(5), run(5), run(6)
    assert a == b
    assert a != c


def test_slow_read_skips_to_the_next_deadline_without_catch_up_burst() -> None:
    runtime, rig = make(
        duration_s=30.0,
        faults=[FaultSpec(kind="slow_read", t_s=10.0, duration_s=0.05, value=0.35)],
    )
    result = runtime.run()
    ks = [s[1] for s in samples(runtime)]
    # the read at k=100 spends 0.35 s: deadlines 101..103 are missed; the loop waits for 104
    assert 100 in ks and 104 in ks and all(k not in ks for k in (101, 102, 103))
    assert result.misses == 3
    s104 = next(s for s in samples(runtime) if s[1] == 104)
    assert s104[13] == 0.0  # it slept to its own deadline
    reads = [c[1] for c in rig.calls if c[0] == "read"]
    assert len(reads) == len(set(reads))  # never a cycle twice for one deadline
    assert any("3 deadline(s) missed" in e for e in events(runtime))


def test_consecutive_misses_trip_the_pump() -> None:
    runtime, _ = make(
        duration_s=20.0,
        faults=[FaultSpec(kind="slow_read", t_s=5.0, duration_s=5.0, value=0.25)],
    )
    runtime.max_consecutive_misses = 4
    result = runtime.run()
    assert result.trips == 1
    assert result.exit_code == EXIT_FAULT  # ended while TRIPPED
    after = [s for s in samples(runtime) if s[0] > 5.0]
    assert after and all(s[6] == 0.0 for s in after[1:])
    assert any("consecutive missed deadlines" in e for e in events(runtime))


def test_nan_reading_trips_in_the_same_cycle_and_never_reaches_the_pump() -> None:
    runtime, rig = make(duration_s=20.0, faults=[FaultSpec(kind="nan", t_s=10.0, duration_s=1.0)])
    result = runtime.run()
    first_bad = next(s for s in samples(runtime) if s[0] >= 10.0)
    assert first_bad[10] == "TRIPPED" and first_bad[6] == 0.0
    writes = [c[1] for c in rig.calls if c[0] == "write"]
    assert all(math.isfinite(u) and 0.0 <= u <= 5.0 for u in writes)
    assert result.exit_code == EXIT_FAULT


def test_unexpected_exception_drives_zero_and_exits_1() -> None:
    runtime, rig = make(duration_s=60.0)
    rig.raise_on_read_at = 5_000_000_000
    result = runtime.run()
    assert result.exit_code == EXIT_FAULT
    assert "RuntimeError: boom" in result.reason
    assert rig.calls[-2][0] == "safe" and rig.output_v == 0.0


def test_keyboard_interrupt_drives_zero_and_exits_130() -> None:
    runtime, rig = make(duration_s=60.0)
    rig.raise_on_read_at = 5_000_000_000
    rig.exc = KeyboardInterrupt()
    result = runtime.run()
    assert result.exit_code == EXIT_INTERRUPTED
    assert rig.calls[-2][0] == "safe" and rig.output_v == 0.0


def test_write_error_is_fatal_and_safe() -> None:
    runtime, rig = make(duration_s=60.0, faults=[FaultSpec(kind="write_error", t_s=3.0)])
    result = runtime.run()
    assert result.exit_code == EXIT_FAULT
    assert "simulated write error" in result.reason
    assert rig.output_v == 0.0
    assert any(e.startswith("fault:") for e in events(runtime))


def test_law_exception_trips() -> None:
    runtime, _ = make(
        duration_s=30.0, faults=[FaultSpec(kind="law_error", t_s=10.0, duration_s=1.0)]
    )
    result = runtime.run()
    bad = next(s for s in samples(runtime) if s[0] >= 10.0)
    assert bad[10] == "TRIPPED" and bad[6] == 0.0
    assert result.trips == 1


def test_stop_command_ends_the_run_at_zero() -> None:
    commands = Commands()
    runtime, rig = (
        make(duration_s=None, commands=commands, setpoint_pct=40.0)
        if False
        else make(duration_s=1e6, commands=commands)
    )
    commands.put(Command("stop", source="test"))
    result = runtime.run()
    assert result.exit_code == EXIT_OK and result.samples == 1
    assert rig.output_v == 0.0


class ScriptedCommands(Commands):
    """Commands that appear at given simulated times (what an operator would type)."""

    def __init__(self, runtime_ref: list[Runtime], script: list[tuple[float, Command]]):
        super().__init__()
        self.ref = runtime_ref
        self.script = sorted(script, key=lambda x: x[0])

    def empty(self) -> bool:
        return not (self.script and self.ref[0].t_s >= self.script[0][0])

    def drain(self, limit: int | None = None) -> list[Command]:
        out: list[Command] = []
        while self.script and self.ref[0].t_s >= self.script[0][0] and len(out) != limit:
            out.append(self.script.pop(0)[1])
        return out


def scripted(script: list[tuple[float, Command]], duration_s: float = 400.0, **kw: Any) -> Runtime:
    ref: list[Runtime] = []
    commands = ScriptedCommands(ref, script)
    runtime, _ = make(duration_s=duration_s, commands=commands, **kw)
    ref.append(runtime)
    runtime.run()
    return runtime


def at(runtime: Runtime, t_s: float) -> tuple[Any, ...]:
    return next(s for s in samples(runtime) if s[0] >= t_s - 1e-9)


def test_setpoint_commands_and_refusal_above_h() -> None:
    rt = scripted(
        [
            (100.0, Command("setpoint", 45.0)),
            (150.0, Command("setpoint", 85.0)),
            (160.0, Command("setpoint", -1.0)),
        ]
    )
    assert at(rt, 100.0)[2] == pytest.approx(45.0)
    assert at(rt, 200.0)[2] == pytest.approx(45.0)
    ev = events(rt)
    assert any("setpoint 40 → 45 %" in e for e in ev)
    assert any("setpoint refused" in e and "above the H alarm" in e for e in ev)
    assert any("setpoint refused" in e and "outside 0..100" in e for e in ev)


def test_manual_auto_is_bumpless() -> None:
    rt = scripted(
        [
            (300.0, Command("manual")),
            (310.0, Command("output", 3.0)),
            (350.0, Command("auto")),
        ]
    )
    before = at(rt, 299.9)
    first_manual = at(rt, 300.0)
    assert first_manual[10] == "MANUAL" and first_manual[6] == pytest.approx(before[6], abs=0.05)
    assert at(rt, 320.0)[6] == 3.0
    last_manual = at(rt, 349.9)
    first_auto = at(rt, 350.0)
    assert first_auto[10] == "AUTO"
    assert first_auto[6] == pytest.approx(last_manual[6], abs=1e-6)


@pytest.mark.parametrize(("old", "new"), [("pid", "ntsmc"), ("ntsmc", "pid")])
def test_law_switch_is_bumpless_where_the_law_has_an_integral(old: str, new: str) -> None:
    rt = scripted([(300.0, Command("controller", new))], controller=old)
    before, after = at(rt, 299.9), at(rt, 300.0)
    assert before[11] == old and after[11] == new
    assert after[6] == pytest.approx(before[6], abs=1e-6)
    assert any(f"controller {old} → {new}" in e for e in events(rt))


def test_trip_needs_cause_cleared_and_acknowledge() -> None:
    rt = scripted(
        [(11.0, Command("ack")), (30.0, Command("ack")), (40.0, Command("auto"))],
        duration_s=300.0,
        faults=[FaultSpec(kind="open_wire", t_s=10.0, duration_s=10.0)],
    )
    ev = events(rt)
    assert any("acknowledge refused: the sensor signal is still bad" in e for e in ev)
    assert at(rt, 25.0)[10] == "TRIPPED" and at(rt, 25.0)[6] == 0.0
    assert at(rt, 30.0)[10] == "MANUAL" and at(rt, 35.0)[6] == 0.0
    assert at(rt, 40.0)[10] == "AUTO"
    assert at(rt, 299.0)[3] == pytest.approx(40.0, abs=1.0)


def test_open_wire_holds_output_during_persistence_then_trips() -> None:
    runtime, _ = make(duration_s=300.0, faults=[FaultSpec(kind="open_wire", t_s=200.0)])
    runtime.run()
    s_before = at(runtime, 199.9)
    held = [s for s in samples(runtime) if 200.0 <= s[0] < 200.5 - 1e-9]
    assert held and all(s[6] == s_before[6] and s[10] == "AUTO" for s in held)
    tripped = at(runtime, 200.5)
    assert tripped[10] == "TRIPPED" and tripped[6] == 0.0


def test_default_gains_regulate_ntsmc() -> None:
    run = simulate(sim_plan(controller="ntsmc", setpoint_pct=40.0, duration_s=600.0))
    s = run.samples
    last = s["t_s"] >= 500.0
    assert np.max(np.abs(s["level_pct"][last] - 40.0)) < 0.5
    assert np.all((s["u_v"] >= 0.0) & (s["u_v"] <= 5.0))


def test_a_command_flood_is_applied_a_few_a_cycle_and_summarised() -> None:
    """Issue 16: 1,000 queued setpoints are not drained in one cycle (one event each) but
    COMMANDS_PER_CYCLE a cycle, with one event when the flood starts and one when it ends."""
    from tankctl.runtime.loop import COMMANDS_PER_CYCLE

    commands = Commands(capacity=2000)
    for i in range(1000):
        assert commands.put(Command("setpoint", 30.0 + (i % 20), source="file"))
    runtime, _ = make(duration_s=200.0, commands=commands)
    result = runtime.run()
    assert result.exit_code == EXIT_OK and result.misses == 0
    ev = events(runtime)
    flood = [e for e in ev if "command flood" in e]
    assert len(flood) == 2, flood
    assert "command flood over: 1000 commands applied, 1000 events left out" in flood[1]
    from_file = [e for e in runtime.publisher.recent_events if e.details.get("source") == "file"]
    assert from_file == []  # no per-line events
    # the setpoint column shows the commands arriving COMMANDS_PER_CYCLE a cycle
    # (cycle 0 ends with the run's own setpoint, 40 %, applied after the commands)
    n = COMMANDS_PER_CYCLE
    got = (samples(runtime)[1][2], samples(runtime)[2][2])
    assert got == pytest.approx((30.0 + (2 * n - 1) % 20, 30.0 + (3 * n - 1) % 20))
    assert runtime.setpoint_pct == 30.0 + (999 % 20)


def test_a_full_inbox_holds_the_source_not_the_loop() -> None:
    commands = Commands(capacity=2)
    assert commands.put(Command("ack")) and commands.put(Command("ack"))
    assert not commands.put(Command("ack"), timeout=0.0)  # the source waits (here: gives up)
    assert len(commands.drain(1)) == 1
    assert commands.put(Command("ack"), timeout=0.0)  # room again
    assert len(commands.drain()) == 2 and commands.empty()
