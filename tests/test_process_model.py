"""One process model on every OS (docs/architecture.md, "Processes"): in a real-time
``tankctl run`` the log writer and the command reader are started interpreters
(``python -m``), never forks; with ``--foxglove`` the stream runs in the writer; the
loop's process holds the loop thread alone. Crash semantics on that path: a loop
killed with SIGKILL loses at most the cycle in progress, with ``--foxglove`` too.

Real supervised runs on the virtual tank (Linux ``/proc`` is read to see the
processes); the pump voltage from the ``--sim-ao`` register after every process is
gone; every log read back with the standard mcap reader."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from mcap_check import read_validated

from tankctl.hal.sim.register import read_register

pytestmark = pytest.mark.skipif(
    not Path("/proc/self/task").is_dir(), reason="reads the processes from Linux /proc"
)


def _children(pid: int) -> list[int]:
    out: list[int] = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        out += [int(p) for p in (task / "children").read_text().split()]
    return sorted(out)


def _cmdline(pid: int) -> list[str]:
    return Path(f"/proc/{pid}/cmdline").read_bytes().decode().split("\0")


def _threads(pid: int) -> int:
    return len(list(Path(f"/proc/{pid}/task").iterdir()))


def _start(
    tmp_path: Path, cmd: list[str], env: dict[str, str], *extra: str
) -> tuple[subprocess.Popen[str], Path, Path]:
    log, reg = tmp_path / "run.mcap", tmp_path / "ao.reg"
    proc = subprocess.Popen(
        [*cmd, "run", "--period", "0.05", "--setpoint", "40", "--no-console", "--log",
         str(log), "--sim-ao", str(reg), *extra],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**env, "PYTHONUNBUFFERED": "1"},
    )  # fmt: skip
    assert proc.stdout is not None
    seen = []
    for line in proc.stdout:
        seen.append(line)
        if line.startswith("t="):  # a status line: the writer drains
            break
    proc.first_lines = seen  # type: ignore[attr-defined]
    return proc, log, reg


def test_the_writer_and_the_reader_are_started_interpreters_and_the_loop_is_alone(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    pytest.importorskip("foxglove", reason="foxglove-sdk is not installed")
    fifo = tmp_path / "cmds"
    os.mkfifo(fifo)
    proc, log, reg = _start(
        tmp_path, tankctl_cmd, subprocess_env, "--foxglove", "0", "--commands", str(fifo)
    )
    try:
        loop_pid = read_register(reg).pid
        kids = {pid: _cmdline(pid) for pid in _children(loop_pid)}
        modules = sorted(c[c.index("-m") + 1] for c in kids.values() if "-m" in c)
        threads = {pid: _threads(pid) for pid in kids}
        loop_threads = _threads(loop_pid)
        block = next(iter(kids.values()))[-2]  # the shared block's name, in argv
        with open(fifo, "w") as f:
            f.write("stop\n")
        _out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert modules == ["tankctl.log.commandreader", "tankctl.log.writerbody"], kids
    assert loop_threads == 1  # the loop thread alone, --foxglove and --commands given
    writer = next(pid for pid, c in kids.items() if "tankctl.log.writerbody" in c)
    assert threads[writer] > 1  # the Foxglove server's threads are in the writer's process
    assert proc.returncode == 0, err
    assert any(line.startswith("foxglove ws://127.0.0.1:") for line in proc.first_lines)  # type: ignore[attr-defined]
    assert read_register(reg).u_v == 0.0
    assert not (Path("/dev/shm") / block).exists()  # the shared block's name is removed
    topics = read_validated(log)
    assert topics["/tank/sample"] and topics["/tank/event"][-1]["details"]["new"] == "STOPPED"


@pytest.mark.parametrize("foxglove", [False, True], ids=["plain", "foxglove"])
def test_a_killed_loop_loses_at_most_the_cycle_in_progress(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str], foxglove: bool
) -> None:
    if foxglove:
        pytest.importorskip("foxglove", reason="foxglove-sdk is not installed")
    extra = ("--foxglove", "0") if foxglove else ()
    proc, log, reg = _start(tmp_path, tankctl_cmd, subprocess_env, *extra)
    loop_pid = read_register(reg).pid
    time.sleep(0.3)  # a few more cycles in the ring (real time is what is tested)
    os.kill(loop_pid, signal.SIGKILL)
    _out, err = proc.communicate(timeout=30)
    assert proc.returncode == 1, err
    after = read_register(reg)
    assert after.u_v == 0.0 and after.writer_name == "supervisor"
    topics = read_validated(log)  # finished by the supervisor
    samples = topics["/tank/sample"]
    produced = after.writes - 2  # minus the 0 V at open and the supervisor's store
    assert produced - 1 <= len(samples) <= produced
    ks = [s["k"] for s in samples]
    assert ks == sorted(set(ks))
    assert topics["/tank/event"][-1]["details"]["new"] == "STOPPED"
