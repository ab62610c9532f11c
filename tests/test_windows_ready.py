"""What of the Windows paths can be checked on Linux (issue 16; docs/hardening.md).

- the spawn (non-fork) supervisor path: the loop as a new interpreter, the path
  Windows (and the NI rig) takes, with the heartbeat and register in a temp folder;
- the msvcrt key reader's decoding (with a scripted ``getwch``);
- no POSIX-only module imported at import time anywhere in the package;
- the loop stops at 0 V when its (spawning) supervisor dies.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from mcap_check import read_validated

from tankctl.config import RigConfig
from tankctl.console.terminal import windows_keys
from tankctl.hal.sim.register import read_register
from tankctl.runtime.supervisor import clean_stale, owner_pid, run_supervised

ROOT = Path(__file__).resolve().parent.parent


def scripted(*chars: str) -> Iterator[str]:
    yield from chars


@pytest.mark.parametrize(
    ("presses", "keys"),
    [
        (("\xe0", "H"), ["up"]),
        (("\x00", "P"), ["down"]),
        (("\xe0", "Q"), ["pgdn"]),
        (("\xe0", ";"), []),  # F1: not a key the console uses
        (("a",), ["a"]),
        (("\r",), ["enter"]),
        (("\x1b",), ["esc"]),
    ],
)
def test_msvcrt_key_decoding(presses: tuple[str, ...], keys: list[str]) -> None:
    feed = scripted(*presses)
    assert windows_keys(lambda: next(feed)) == keys
    assert next(feed, None) is None  # one press consumed exactly


def test_no_posix_only_module_is_imported_at_import_time(tmp_path: Path) -> None:
    """Every tankctl module imports with fcntl, termios, pty, tty and resource absent
    (as on Windows)."""
    code = (
        "import sys, pkgutil, importlib\n"
        "for m in ('fcntl', 'termios', 'pty', 'tty', 'resource', 'pwd', 'grp'):\n"
        "    sys.modules[m] = None\n"
        "import tankctl\n"
        "names = [m.name for m in pkgutil.walk_packages(tankctl.__path__, 'tankctl.')]\n"
        "for name in names:\n"
        "    if name != 'tankctl.__main__':  # that one runs the CLI\n"
        "        importlib.import_module(name)\n"
        "print(len(names))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert int(out.stdout) > 50


def test_the_spawn_path_with_temp_folder_files(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capfd: pytest.CaptureFixture[str]
) -> None:
    """``run_supervised`` without a fork: the child is ``tankctl run --no-supervisor``
    with the supervisor's heartbeat, register and pid; its files live in the given temp
    folder (where /dev/shm is not, as on Windows), stale ones there are removed first,
    and none are left after."""
    monkeypatch.setenv("TANKCTL_HOME", str(ROOT))
    folder = tmp_path / "temp"
    folder.mkdir()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = folder / f"tankctl-hb-{dead.pid}-old.beat"
    stale.write_bytes(b"x")
    live = folder / f"tankctl-ao-{os.getppid()}-other.reg"  # a live process's: kept
    live.write_bytes(b"x")
    log = tmp_path / "run.mcap"
    argv = ["run", "--speed", "max", "--duration", "20", "--setpoint", "40", "--no-console"]
    code = run_supervised(
        argv, rig=RigConfig(), log_path=log, sim_ao=None, loop=None, temp_folder=folder
    )
    out = capfd.readouterr().out
    assert code == 0, out
    assert "run ended: finished (exit 0)" in out
    assert len(read_validated(log)["/tank/sample"]) == 201
    assert sorted(p.name for p in folder.iterdir()) == [live.name]  # ours and the stale gone


def _finished(log: Path) -> bool:
    data = log.read_bytes() if log.exists() else b""
    return data.endswith(b"\x89MCAP0\r\n") and len(data) > 16


def test_owner_pid_and_stale_cleaning(tmp_path: Path) -> None:
    assert owner_pid(Path("/dev/shm/tankctl-hb-1234-abcd.beat")) == 1234
    assert owner_pid(Path("/tmp/tankctl-ao-77-x_y.reg")) == 77
    assert owner_pid(Path("/tmp/run.mcap")) is None
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp_path / f"tankctl-ao-{dead.pid}-z.reg").write_bytes(b"")
    mine = tmp_path / f"tankctl-hb-{os.getpid()}-z.beat"
    mine.write_bytes(b"")
    removed = clean_stale([tmp_path])
    assert [p.name for p in removed] == [f"tankctl-ao-{dead.pid}-z.reg"]
    assert mine.exists()


def test_a_spawned_loop_stops_when_its_supervisor_dies(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    """The spawn path's loop (``--supervisor-pid``): the supervisor here is a stand-in
    process that starts the loop and is then killed; the loop sees it gone (its parent
    check, and PR_SET_PDEATHSIG on Linux), writes 0 V and ends its log."""
    reg, log = tmp_path / "ao.reg", tmp_path / "run.mcap"
    loop = [*tankctl_cmd, "run", "--period", "0.05", "--setpoint", "40", "--no-console"]
    loop += ["--no-supervisor", "--log", str(log), "--sim-ao", str(reg)]
    stand_in = (
        "import os, subprocess, sys, time\n"
        f"cmd = {loop!r} + ['--supervisor-pid', str(os.getpid())]\n"
        "p = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)\n"
        "print(p.pid, flush=True)\n"
        "assert 'SIMULATED TANK' in p.stdout.readline()\n"
        "assert 'level' in p.stdout.readline()\n"
        "print('running', flush=True)\n"
        "time.sleep(60)\n"
    )
    sup = subprocess.Popen(
        [sys.executable, "-c", stand_in], stdout=subprocess.PIPE, text=True, env=subprocess_env
    )
    assert sup.stdout is not None
    loop_pid = int(sup.stdout.readline())
    assert sup.stdout.readline().strip() == "running"
    assert read_register(reg).u_v > 0.0
    killed_ns = time.monotonic_ns()
    os.kill(sup.pid, signal.SIGKILL)
    sup.wait()
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and not _finished(log):  # (a zombie may linger)
        time.sleep(0.05)
    assert loop_pid > 0
    after = read_register(reg)
    assert after.u_v == 0.0 and after.writer_name == "loop"
    assert (after.t_ns - killed_ns) / 1e9 < 1.0
    last = read_validated(log)["/tank/event"][-1]
    assert last["details"]["new"] == "STOPPED" and "the supervisor (pid" in last["message"]
