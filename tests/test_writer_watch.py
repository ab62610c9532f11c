"""The writer side is watched (issue 25, D5, D12): a stopped or killed log writer stops
the loop at 0 V within a bounded time, the log names the process, no process is left
behind; a ``stop`` from the command FIFO reaches the loop whatever the writer does.

Real ``tankctl run`` processes (supervised, the virtual tank), the pump voltage read
from the ``--sim-ao`` register after every process is gone. Times are printed, not
asserted tighter than the design's bounds (``WRITER_STALL_S`` plus a check)."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path
from typing import Any

import pytest
from mcap_check import read_validated

from tankctl.hal.sim.register import read_register
from tankctl.log.writerprocess import WRITER_STALL_S

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="the writer process needs fork")


def _children(pid: int) -> list[int]:
    out: list[int] = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        text = (task / "children").read_text().split()
        out += [int(p) for p in text]
    return sorted(out)


def _holds(pid: int, path: Path) -> bool:
    """Whether process ``pid`` has ``path`` open (the log writer holds the log)."""
    try:
        fds = list(Path(f"/proc/{pid}/fd").iterdir())
    except OSError:
        return False
    for fd in fds:
        try:
            if Path(os.readlink(fd)) == path:
                return True
        except OSError:
            continue
    return False


def _gone(pid: int, *, zombie_ok: bool = False) -> bool:
    """No such process (reaped), not a zombie left behind; ``zombie_ok``: dead, waiting
    for init to reap it (an orphan whose parent, the loop, was killed)."""
    deadline = time.monotonic() + 5.0
    while True:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            return True
        if state == "X" or (zombie_ok and state == "Z"):
            return True
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)


def start(
    tmp_path: Path, cmd: list[str], env: dict[str, str], *extra: str
) -> tuple[subprocess.Popen[str], Path, Path, int, int]:
    log, reg = tmp_path / "run.mcap", tmp_path / "ao.reg"
    proc = subprocess.Popen(
        [*cmd, "run", "--period", "0.05", "--setpoint", "40", "--no-console", "--log",
         str(log), "--sim-ao", str(reg), *extra],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**env, "PYTHONUNBUFFERED": "1"},
    )  # fmt: skip
    assert proc.stdout is not None
    assert "SIMULATED TANK" in proc.stdout.readline()
    assert "level" in proc.stdout.readline()  # a status line: the writer drains
    loop_pid = read_register(reg).pid
    writer = [p for p in _children(loop_pid) if _holds(p, log.resolve())]
    assert len(writer) == 1
    return proc, log, reg, loop_pid, writer[0]


def _wait_zero(reg: Path, timeout_s: float) -> float | None:
    """Seconds until the register reads 0 V, or None."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        if read_register(reg).u_v == 0.0:
            return time.monotonic() - t0
        time.sleep(0.005)
    return None


def test_a_stopped_writer_stops_the_loop_at_0_v_and_is_killed_not_orphaned(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    proc, log, reg, loop_pid, writer = start(tmp_path, tankctl_cmd, subprocess_env)
    assert read_register(reg).u_v > 0.0  # filling: the pump runs
    os.kill(writer, signal.SIGSTOP)
    to_zero_s = _wait_zero(reg, WRITER_STALL_S + 5.0)
    out, err = proc.communicate(timeout=30)
    print(f"stopped writer: 0 V after {to_zero_s} s")
    assert to_zero_s is not None and to_zero_s <= WRITER_STALL_S + 1.0
    assert proc.returncode == 1, err
    assert "Traceback" not in err
    after = read_register(reg)
    assert after.u_v == 0.0 and after.writer_name == "loop"
    assert _gone(writer) and _gone(loop_pid)
    assert f"log writer process (pid {writer}) stopped draining" in out
    topics = read_validated(log)  # finished by the loop's exit path
    events = topics["/tank/event"]
    faults = [e for e in events if e["kind"] == "fault"]
    assert len(faults) == 1  # one event, not two (D12)
    assert f"pid {writer}" in faults[0]["message"]
    details = faults[0]["details"]
    # the 2 s the writer was stopped are in the ring: rescued into the file, in order
    assert details["rescued_from_ring"] >= 20
    ks = [s["k"] for s in topics["/tank/sample"]]
    assert len(ks) == details["samples_in_log"] and ks == sorted(set(ks))
    made = int(out.split("samples ")[1].split()[0])
    assert made == len(ks) + details["lost"]
    print(f"stopped writer: {details['rescued_from_ring']} samples rescued, {details['lost']} lost")
    assert events[-1]["details"]["new"] == "STOPPED"
    # the killed writer never writes into the finished file afterwards
    size = log.stat().st_size
    time.sleep(0.2)
    assert log.stat().st_size == size


def test_a_fifo_stop_reaches_the_loop_while_the_writer_is_stopped(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    fifo = tmp_path / "ctl"
    os.mkfifo(fifo)
    proc, log, reg, loop_pid, writer = start(
        tmp_path, tankctl_cmd, subprocess_env, "--commands", str(fifo)
    )
    reader = [p for p in _children(loop_pid) if p != writer]
    assert len(reader) == 1  # the command reader, a process of its own
    os.kill(writer, signal.SIGSTOP)
    assert read_register(reg).u_v > 0.0
    with open(fifo, "w") as f:
        f.write("stop\n")
    to_zero_s = _wait_zero(reg, 5.0)
    _, err = proc.communicate(timeout=30)
    print(f"FIFO stop with the writer stopped: 0 V after {to_zero_s} s")
    # one period (0.05 s), the reader's poll (≤ 0.02 s) and a loaded machine's slack;
    # the writer's own stall limit (2 s) is far above this
    assert to_zero_s is not None and to_zero_s < 1.0
    assert proc.returncode == 1, err  # stopped, but the writer had to be killed
    assert read_register(reg).u_v == 0.0
    assert _gone(writer) and _gone(reader[0]) and _gone(loop_pid)
    events = read_validated(log)["/tank/event"]
    assert any(
        e["message"] == "stop requested" and e["details"]["source"] == "file" for e in events
    )
    assert any(f"pid {writer}" in e["message"] for e in events if e["kind"] == "fault")


def test_a_killed_writer_is_one_fault_event_and_the_lost_samples_are_counted(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    proc, log, reg, _, writer = start(tmp_path, tankctl_cmd, subprocess_env)
    os.kill(writer, signal.SIGKILL)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 1, err
    assert read_register(reg).u_v == 0.0
    topics = read_validated(log)
    faults = [e for e in topics["/tank/event"] if e["kind"] == "fault"]
    assert len(faults) == 1 and "SIGKILL" in faults[0]["message"]
    details: dict[str, Any] = faults[0]["details"]
    in_log = len(topics["/tank/sample"])
    assert details["samples_in_log"] == in_log
    # the summary's count of samples the loop made = in the log + lost (+ dropped: 0)
    made = int(out.split("samples ")[1].split()[0])
    lost = int(out.split("lost ")[1].split()[0])
    assert lost == details["lost"] and made == in_log + lost


def test_a_loop_killed_while_its_writer_is_stopped_leaves_no_process_behind(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    """The loop dies (SIGKILL) with its writer stopped: the supervisor drives 0 V, kills
    the stopped writer (it would otherwise wait forever and write later), finishes the log
    and exits 1; the finished file never changes after."""
    proc, log, reg, loop_pid, writer = start(tmp_path, tankctl_cmd, subprocess_env)
    os.kill(writer, signal.SIGSTOP)
    os.kill(loop_pid, signal.SIGKILL)
    t0 = time.monotonic()
    _, err = proc.communicate(timeout=60)
    took_s = time.monotonic() - t0
    print(f"loop killed, writer stopped: the supervisor ended after {took_s:.1f} s")
    assert proc.returncode == 1, err
    after = read_register(reg)
    assert after.u_v == 0.0 and after.writer_name == "supervisor"
    assert _gone(writer, zombie_ok=True)  # killed, not left stopped
    topics = read_validated(log)
    assert topics["/tank/event"][-1]["details"]["new"] == "STOPPED"
    size = log.stat().st_size
    time.sleep(0.2)
    assert log.stat().st_size == size


def test_sigterm_with_the_writer_stopped_ends_promptly_and_names_the_writer(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    """D5: a SIGTERM with the writer stopped took 45 s, exited 130 and blamed the loop."""
    proc, log, reg, loop_pid, writer = start(tmp_path, tankctl_cmd, subprocess_env)
    os.kill(writer, signal.SIGSTOP)
    proc.send_signal(signal.SIGTERM)  # to the supervisor: forwarded to the loop
    t0 = time.monotonic()
    to_zero_s = _wait_zero(reg, 10.0)
    out, err = proc.communicate(timeout=60)
    took_s = time.monotonic() - t0
    print(f"SIGTERM, writer stopped: 0 V after {to_zero_s} s, exit after {took_s:.1f} s")
    assert to_zero_s is not None and to_zero_s < 1.0
    assert proc.returncode == 130, err
    assert took_s < 15.0  # the stall limit at the end (5 s), not the supervisor's grace
    ended = next(line for line in out.splitlines() if line.startswith("run ended"))
    assert "terminated (SIGTERM)" in ended and f"log writer process (pid {writer})" in ended
    assert read_register(reg).u_v == 0.0
    assert _gone(writer) and _gone(loop_pid)
    assert read_validated(log)["/tank/event"][-1]["details"]["new"] == "STOPPED"
