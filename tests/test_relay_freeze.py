"""A frozen, hung or killed PC, as software can make one, on the virtual tank with its
heartbeat relay (real-time runs of a few seconds each):

- SIGSTOP of the run's whole process group (supervisor, loop, log writer), then SIGCONT:
  the relay drops during the freeze at last edge + timeout; when the loop resumes it
  trips (0 V, TRIPPED, exit 1) with a fault event naming the relay, and the output
  register reads 0 V after every process is gone;
- ``hang@T`` (a read that never returns): the edges stop at T, the relay cuts the pump
  at T + timeout, long before the supervisor's hung-loop watchdog drives 0 V;
- SIGKILL of the whole group: nobody is left to write 0 V and the register (the AO)
  keeps its voltage, but the relay cut the pump a timeout after the last edge.

What the pump sees from outside is the register gated by the relay's file
(``tankctl.hal.sim.relayfile``)."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from mcap_check import read_validated

from tankctl.hal.sim.register import read_register
from tankctl.hal.sim.relayfile import read_relay_file, relay_path

PERIOD_S = 0.05
RIG = """\
name: sim-relay
hardware:
  backend: sim
  heartbeat: {{timeout_s: {timeout_s}}}
"""


def start_run(
    tmp_path: Path,
    tankctl_cmd: list[str],
    env: dict[str, str],
    *extra: str,
    period_s: float = PERIOD_S,
    timeout_s: float = 0.5,
) -> tuple[subprocess.Popen[str], Path, Path]:
    rig, cfg = tmp_path / "sim-relay.yaml", tmp_path / "run.yaml"
    rig.write_text(RIG.format(timeout_s=timeout_s))
    # Misses alone would trip after a freeze too: raise their limit so the relay is what
    # trips (its own path), as on a rig where the loop resumes in time.
    cfg.write_text("max_consecutive_misses: 1000000\nduration_s: 4\n")
    log, reg = tmp_path / "run.mcap", tmp_path / "ao.reg"
    proc = subprocess.Popen(
        [
            *tankctl_cmd,
            "run",
            "--config",
            str(cfg),
            "--rig",
            str(rig),
            "--period",
            str(period_s),
            "--setpoint",
            "40",
            "--no-console",
            "--log",
            str(log),
            "--sim-ao",
            str(reg),
            *extra,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**env, "PYTHONUNBUFFERED": "1"},
        start_new_session=True,  # its own process group, like a terminal's job
    )
    assert proc.stdout is not None
    assert "SIMULATED TANK" in proc.stdout.readline()
    return proc, log, reg


@pytest.mark.skipif(not hasattr(signal, "SIGSTOP"), reason="POSIX job control")
@pytest.mark.parametrize(("speed", "timeout_s"), [("1", 0.5), ("10", 3.0)])
def test_a_frozen_process_group_drops_the_relay_and_trips_at_0_v(
    tmp_path: Path,
    tankctl_cmd: list[str],
    subprocess_env: dict[str, str],
    speed: str,
    timeout_s: float,
) -> None:
    """At --speed 10 the model is on the run's clock: its 3 s are 0.3 s of wall time (more
    than this shared host's start-up hiccups) and the 1.2 s freeze is 12 s of run time."""
    duration = str(4 * float(speed))
    proc, log, reg = start_run(
        tmp_path,
        tankctl_cmd,
        subprocess_env,
        "--speed",
        speed,
        "--duration",
        duration,
        timeout_s=timeout_s,
    )
    assert proc.stdout is not None
    assert "level" in proc.stdout.readline()  # the loop runs (~1 s in)
    before = read_register(reg)
    assert before.writer_name == "loop" and before.u_v > 0.0  # filling: the pump runs
    os.killpg(proc.pid, signal.SIGSTOP)  # the whole run: supervisor, loop, writer
    time.sleep(1.2)  # longer than the relay's 0.5 s, shorter than the 2 s hung-loop limit
    os.killpg(proc.pid, signal.SIGCONT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, (out, err)
    assert "Traceback" not in err

    after = read_register(reg)  # every process is gone now
    assert after.u_v == 0.0 and after.writer_name == "loop"  # the loop's own 0 V

    topics = read_validated(log)
    events = topics["/tank/event"]
    drops = [e for e in events if e["details"].get("relay") == "dropped"]
    assert len(drops) == 1, events
    drop = drops[0]
    assert drop["kind"] == "fault" and "heartbeat relay (virtual tank) dropped" in drop["message"]
    trips = [e for e in events if e["kind"] == "mode" and e["details"].get("new") == "TRIPPED"]
    assert len(trips) == 1 and "heartbeat relay" in trips[0]["message"]

    samples = topics["/tank/sample"]
    ts = [s["t_s"] for s in samples]
    gap = max(range(1, len(ts)), key=lambda i: ts[i] - ts[i - 1])  # the freeze
    last_before, first_after = samples[gap - 1], samples[gap]
    frozen_s = first_after["t_s"] - last_before["t_s"]  # in run time, as it happened
    assert frozen_s >= 1.0 * float(speed)
    # The drop is dated when it happened: the last edge (right after the last write
    # before the freeze) + 0.5 s, not when the loop resumed.
    # The edge is dated when it happens: allow the write 50 ms of wall time after its
    # deadline on a loaded host (×speed in run time); the resume came >= 1 s later.
    late_s = PERIOD_S + 0.05 * float(speed)
    assert last_before["t_s"] + timeout_s <= drop["details"]["dropped_at_s"]
    assert drop["details"]["dropped_at_s"] < last_before["t_s"] + timeout_s + late_s
    assert all(s["u_v"] == 0.0 for s in samples[gap + 1 :])  # 0 V from the trip on
    assert all(s["mode"] == "TRIPPED" for s in samples[gap + 1 :])
    assert events[-1]["details"]["new"] == "STOPPED" and events[-1]["details"]["exit_code"] == 1


def test_a_hung_loop_loses_the_relay_long_before_the_supervisor_acts(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    proc, log, reg = start_run(tmp_path, tankctl_cmd, subprocess_env, "--fault", "hang@1")
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, err
    after = read_register(reg)
    assert after.writer_name == "supervisor" and after.u_v == 0.0  # the watchdog's 0 V
    relay = read_relay_file(relay_path(reg))
    assert relay.timeout_ns == 500_000_000 and relay.edges > 0
    cut_ns = relay.last_edge_ns + relay.timeout_ns  # no edge since the hang
    assert relay.held(after.t_ns) is False
    assert after.t_ns - cut_ns >= 1.0e9  # the relay acted >= 1 s before the 2 s watchdog
    samples = read_validated(log)["/tank/sample"]
    assert samples[-1]["t_s"] < 1.0 and samples[-1]["u_v"] > 0.0  # it hung while pumping


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="POSIX signals")
def test_a_killed_process_group_leaves_the_ao_but_the_relay_cuts_the_pump(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    proc, _, reg = start_run(tmp_path, tankctl_cmd, subprocess_env)
    assert proc.stdout is not None
    assert "level" in proc.stdout.readline()
    kill_ns = time.monotonic_ns()
    os.killpg(proc.pid, signal.SIGKILL)  # supervisor, loop and writer at once
    proc.wait(timeout=30)
    time.sleep(0.1)  # the group's other processes die with it
    ao = read_register(reg)
    assert ao.u_v > 0.0 and ao.writer_name == "loop"  # nobody wrote 0 V: the AO holds
    relay = read_relay_file(relay_path(reg))
    assert relay.last_edge_ns <= kill_ns + 50_000_000
    cut_ns = relay.last_edge_ns + relay.timeout_ns
    assert cut_ns <= kill_ns + relay.timeout_ns + 50_000_000  # within timeout (+ a cycle)
    assert relay.held(cut_ns) is False and relay.held(cut_ns - 1) is True


def test_no_false_trip_at_1_khz_in_real_time_with_the_log(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    """A real-time run at 1 kHz, logged, on this (shared, loaded) host: every cycle's edge
    reaches the relay, which never drops (the lock-step long runs are in
    tests/test_heartbeat_relay.py)."""
    proc, log, reg = start_run(tmp_path, tankctl_cmd, subprocess_env, period_s=0.001)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, (out, err)
    topics = read_validated(log)
    events = topics["/tank/event"]
    assert not [e for e in events if e["details"].get("relay") == "dropped"]
    assert not [e for e in events if e["details"].get("new") == "TRIPPED"]
    relay = read_relay_file(relay_path(reg))
    assert relay.edges == len(topics["/tank/sample"]) > 1000


@pytest.mark.skipif(not hasattr(os, "openpty"), reason="needs a POSIX pseudo-terminal")
def test_no_false_trip_at_100_hz_with_the_console_and_the_log(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    """The console on a pseudo-terminal (view process, keys, snapshots) and the log writer
    beside the loop, 3 s at 100 Hz in real time: the relay never drops."""
    from tankctl.cli.bench import _spawn_on_pty

    rig, cfg = tmp_path / "sim-relay.yaml", tmp_path / "run.yaml"
    rig.write_text(RIG.format(timeout_s=0.5))
    cfg.write_text("max_consecutive_misses: 1000000\n")
    log, reg = tmp_path / "run.mcap", tmp_path / "ao.reg"
    cmd = [
        *tankctl_cmd, "run", "--config", str(cfg), "--rig", str(rig), "--period", "0.01",
        "--setpoint", "40", "--duration", "3", "--log", str(log), "--sim-ao", str(reg),
    ]  # fmt: skip
    env = {**subprocess_env, "TERM": "xterm-256color"}
    assert _spawn_on_pty(cmd, env) == 0
    topics = read_validated(log)
    events = topics["/tank/event"]
    assert any(e["message"] == "console on" for e in events)
    assert not [e for e in events if e["details"].get("relay") == "dropped"]
    edges = read_relay_file(relay_path(reg)).edges
    assert edges == len(topics["/tank/sample"]) > 150  # one edge a cycle run (misses aside)
