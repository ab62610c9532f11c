"""The heartbeat watchdog relay (issue: the pump stops when the PC stops).

The virtual tank's relay model on the run's clock, the trip it causes, the rig file's
``hardware.heartbeat`` and its check against the period. The DAQmx heartbeat line is
in tests/test_daqmx_heartbeat.py; a frozen process group in tests/test_relay_freeze.py.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from tankctl.config import FaultSpec, RigConfig, SimHeartbeat, load_file, load_rig
from tankctl.core.errors import ConfigError
from tankctl.hal.relay import RelayState, SimRelay
from tankctl.hal.sim.plants import make_plant
from tankctl.hal.sim.rig import SimRig
from tankctl.log.schema import SAMPLE_INDEX
from tankctl.runtime.assembly import build_runtime
from tankctl.runtime.clock import VirtualClock
from tankctl.runtime.lockstep import sim_plan, simulate
from tankctl.runtime.loop import Command
from tankctl.runtime.plan import plan_run
from tankctl.runtime.scripted import ScheduledCommands


def relay_rig(timeout_s: float = 0.5) -> RigConfig:
    rig = load_rig("sim")[0]
    hw = dataclasses.replace(rig.hardware, heartbeat=SimHeartbeat(timeout_s))
    return dataclasses.replace(rig, hardware=hw)


# --- the rig file ------------------------------------------------------------------------------


def test_the_lab_rig_ships_with_the_heartbeat_required() -> None:
    hb = load_rig("lab-tank")[0].hardware.heartbeat
    assert hb is not None
    assert (hb.line, hb.mode, hb.timeout_s, hb.readback_line) == (
        "Dev1/port0/line0",
        "required",
        0.5,
        "",
    )


@pytest.mark.parametrize(
    ("heartbeat", "match"),
    [
        ("{mode: required}", r"heartbeat\.line must name the digital line"),
        ("{line: P0.0}", r"must be a physical line DEVICE/portP/lineL"),
        ("{line: Dev1/port0/line0, readback_line: Dev1/port0/line0}", "must not be the"),
        ("{line: Dev1/port0/line0, mode: sometimes}", r"mode: expected one of"),
        ("{line: Dev1/port0/line0, timeout_s: 0}", r"timeout_s: expected a finite number"),
        ("{line: Dev1/port0/line0, period: 1}", r"heartbeat\.period: unknown key"),
    ],
)
def test_a_bad_heartbeat_is_one_line(tmp_path: Path, heartbeat: str, match: str) -> None:
    p = tmp_path / "rig.yaml"
    p.write_text(f"hardware: {{backend: daqmx, heartbeat: {heartbeat}}}\n")
    with pytest.raises(ConfigError, match=match) as err:
        load_file(RigConfig, p)
    assert "\n" not in str(err.value)


def test_a_sim_relay_takes_only_its_timeout(tmp_path: Path) -> None:
    p = tmp_path / "rig.yaml"
    p.write_text("hardware: {backend: sim, heartbeat: {timeout_s: 0.5}}\n")
    hb = load_file(RigConfig, p).hardware.heartbeat
    assert hb == SimHeartbeat(0.5)
    p.write_text("hardware: {backend: sim, heartbeat: {line: Dev1/port0/line0}}\n")
    with pytest.raises(ConfigError, match=r"heartbeat\.line: unknown key"):
        load_file(RigConfig, p)


ARGS = {"duration_s": 1.0, "setpoint_pct": 10.0, "speed": "max", "log_enabled": False}


def test_the_timeout_must_be_three_periods(tmp_path: Path) -> None:
    p = tmp_path / "rig.yaml"
    p.write_text("hardware: {backend: sim, heartbeat: {timeout_s: 0.25}}\n")
    with pytest.raises(ConfigError, match=r"shorter than 3 periods \(0.3 s at --period 0.1\)"):
        plan_run(rig=str(p), period_s=0.1, **ARGS)  # type: ignore[arg-type]
    plan = plan_run(rig=str(p), period_s=0.05, **ARGS)  # type: ignore[arg-type]
    assert plan.rig.hardware.heartbeat == SimHeartbeat(0.25)


# --- the model ---------------------------------------------------------------------------------


def test_the_relay_drops_a_timeout_after_the_last_edge_and_latches() -> None:
    relay = SimRelay(0.5)
    relay.sync(200_000_000)
    assert relay.edge() and relay.last_edge_ns == 200_000_000
    assert relay.powered(699_999_999)
    assert not relay.powered(700_000_000)
    assert relay.dropped_at_ns == 700_000_000 and relay.state is RelayState.DROPPED
    relay.sync(900_000_000)
    assert not relay.edge()  # latched: edges do not bring it back
    assert relay.powered(600_000_000) and not relay.powered(800_000_000)
    assert "dropped at 0.700 s" in relay.drop_detail()
    assert relay.rearm() is None and relay.edge() and relay.state is RelayState.HELD


def test_an_edge_after_the_timeout_finds_the_relay_dropped() -> None:
    clock = [0]
    relay = SimRelay(0.5, lambda: clock[0])
    relay.sync(0)
    assert relay.edge()
    clock[0] = 600_000_000  # the write came 0.6 s late (a slow read): too late for K1
    assert not relay.edge() and relay.dropped_at_ns == 500_000_000


def test_the_plant_sees_the_drop_when_it_happened_not_when_the_loop_resumed() -> None:
    """A freeze: the last edge at 1.0 s, the next read at 4.0 s. The plant catches up with
    the pump on until 1.5 s (edge + timeout) and off after it."""
    rig_cfg = relay_rig()
    rig = SimRig(rig_cfg, 0.1, seed=3)
    rig.open()
    ref = make_plant(rig_cfg.hardware.plant, 0.1)  # type: ignore[union-attr]
    for k in range(11):  # cycles at 0.0 .. 1.0 s, 4 V
        rig.read(k * 100_000_000)
        rig.write(4.0)
        assert rig.relay is not None and rig.relay.edge()
    for _ in range(10):
        ref.step(4.0)
    for n in range(10, 40):  # steps starting at 1.0 .. 3.9 s
        ref.step(4.0 if n * 0.1 < 1.5 - 1e-9 else 0.0)
    rig.read(4_000_000_000)
    assert rig.plant is not None
    assert rig.plant.level_v == pytest.approx(ref.level_v, abs=1e-12)
    assert rig.relay is not None and rig.relay.dropped_at_ns == 1_500_000_000
    assert not rig.relay.edge()


# --- the loop ----------------------------------------------------------------------------------


def slow_read_plan(period_s: float = 0.1, duration_s: float = 30.0):
    # A read at 10 s takes 0.8 s: 8 deadlines missed (fewer than the 10 that trip on their
    # own), the edge comes 0.9 s after the last one: the relay drops at 10.4 s.
    faults = [FaultSpec(kind="slow_read", t_s=10.0, duration_s=0.05, value=0.8)]
    return sim_plan(
        rig=relay_rig(),
        setpoint_pct=40,
        duration_s=duration_s,
        period_s=period_s,
        faults=faults,
    )


def test_a_dropped_relay_trips_the_loop_at_0_v_exit_1() -> None:
    run = simulate(slow_read_plan())
    assert run.result.exit_code == 1 and run.result.trips == 1
    drops = [e for e in run.events if e["details"].get("relay") == "dropped"]
    assert len(drops) == 1  # once, not once a cycle
    assert "heartbeat relay" in drops[0]["message"] and drops[0]["kind"] == "fault"
    assert drops[0]["details"]["dropped_at_s"] == pytest.approx(10.4)
    t, u, mode = run.samples["t_s"], run.samples["u_v"], run.samples["mode"]
    after = t > 10.05
    assert (u[after] == 0.0).all() and (mode[after] == "TRIPPED").all()
    assert run.runtime.rig.u_v == 0.0  # type: ignore[attr-defined]
    assert run.runtime.status().heartbeat_relay == "dropped"


def test_without_the_relay_the_same_hiccup_rides_through() -> None:
    plan = dataclasses.replace(slow_read_plan(), rig=load_rig("sim")[0])
    run = simulate(plan)
    assert run.result.exit_code == 0 and run.result.trips == 0
    assert run.runtime.status().heartbeat_relay == "off"


def test_acknowledge_re_arms_the_relay() -> None:
    """After the drop, ack re-arms the modelled relay: MANUAL at 0 V, then AUTO runs the
    pump again with the relay held; the run ends without a trip latched (exit 0)."""
    commands = ScheduledCommands(
        [(15.0, Command("ack", source="test")), (16.0, Command("auto", source="test"))]
    )
    runtime, _ = build_runtime(slow_read_plan(), clock=VirtualClock(), commands=commands)
    commands.bind(lambda: runtime.t_s)
    runtime.publisher.kept = []
    result = runtime.run()
    events = list(runtime.publisher.recent_events)
    assert any("re-armed by test" in e.message for e in events)
    assert result.exit_code == 0 and result.trips == 1
    kept = runtime.publisher.kept
    u = {row[SAMPLE_INDEX["t_s"]]: row[SAMPLE_INDEX["u_v"]] for row in kept}
    assert u[15.5] == 0.0 and u[20.0] > 0.0  # MANUAL 0 V, then the law drives it again
    assert runtime.status().heartbeat_relay == "held"


@pytest.mark.parametrize(("period_s", "duration_s"), [(0.01, 600.0), (0.001, 60.0)])
def test_no_false_trip_over_a_long_run(period_s: float, duration_s: float) -> None:
    rig = relay_rig(0.5)
    plan = sim_plan(rig=rig, setpoint_pct=40, duration_s=duration_s, period_s=period_s)
    run = simulate(plan)
    assert run.result.exit_code == 0 and run.result.trips == 0
    assert run.runtime.rig.relay.edges == run.result.samples  # type: ignore[attr-defined]
    assert run.runtime.status().heartbeat_relay == "held"


def test_the_live_state_carries_the_relay_and_validates() -> None:
    import jsonschema

    from tankctl.console.foxglove import FoxgloveStream
    from tankctl.log.schema import MessageEncoder, State, json_schema

    run = simulate(slow_read_plan(duration_s=12.0))
    stream = FoxgloveStream(run.runtime, sdk=object(), relay=False, gains_name="x")
    state = stream.state(12.0)
    assert state.heartbeat_relay == "dropped"
    message = json.loads(MessageEncoder().encode(state))
    jsonschema.validate(message, json_schema(State))
    assert json_schema(State)["properties"]["heartbeat_relay"]["type"] == "string"


def test_the_console_shows_the_relay_in_both_processes() -> None:
    """In the loop's process the console reads the runtime; in the log writer's process
    (no runtime there) it takes the state from the events the loop logged."""
    from tankctl.console.snapshot import compose, static_from, take
    from tankctl.console.trend import TrendBuffer

    run = simulate(slow_read_plan(duration_s=12.0))
    rt = run.runtime
    static = static_from(rt, "x", "", 1.0)
    assert take(rt, static, TrendBuffer()).heartbeat_relay == "dropped"
    fields = ("mode", "controller", "gains", "setpoint_pct", "manual_u_v", "alarms")
    parts = {f: getattr(rt.status(), f) for f in fields}
    events = list(rt.publisher.recent_events)
    args = {"sample": None, "stats": None, "misses": 0, "dropped": 0, "log_bytes": 0}
    at = next(i for i, e in enumerate(events) if e.details.get("relay") == "dropped")
    before = compose(static, TrendBuffer(), recent_events=events[:at], **parts, **args)
    after = compose(static, TrendBuffer(), recent_events=events, **parts, **args)
    assert (before.heartbeat_relay, after.heartbeat_relay) == ("held", "dropped")


def test_a_lock_step_plan_checks_the_timeout_too() -> None:
    with pytest.raises(ConfigError, match="shorter than 3 periods"):
        sim_plan(rig=relay_rig(0.2), setpoint_pct=40, duration_s=1.0, period_s=0.1)
