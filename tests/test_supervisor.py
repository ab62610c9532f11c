"""The supervisor: 0 V after the loop process dies without its exit path, never
otherwise; signals forwarded; a child that will not stop is killed after the grace time.

The child here is a small stand-in process that writes the same output register the
sim rig writes and, leaving through its "exit path", marks the heartbeat FINISHED as the
loop process does (the real loop process is in tests/test_fault_matrix.py and
tests/test_law_exits.py). Every case runs
twice: the child as a new interpreter (a command, as on Windows) and as a fork of the
supervisor running a function (what ``tankctl run`` does on POSIX)."""

from __future__ import annotations

import faulthandler
import json
import os
import runpy
import signal
import subprocess
import sys
import textwrap
from collections.abc import Callable
from pathlib import Path

import pytest

from tankctl.config import RigConfig
from tankctl.core.errors import EXIT_FAULT, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE
from tankctl.hal.sim.register import OutputRegister, read_register
from tankctl.runtime.heartbeat import mark_finished
from tankctl.runtime.supervisor import (
    ZeroOutputError,
    run_supervised,
    supervise,
    zero_output_after_crash,
)

CHILD = textwrap.dedent(
    """
    import os, signal, sys, time
    from tankctl.hal.sim.register import OutputRegister
    from tankctl.runtime.heartbeat import Heartbeat, mark_finished
    reg = OutputRegister.attach(sys.argv[1])
    mode, hb = sys.argv[2], sys.argv[3]
    if mode == "startup-exit0":  # os._exit before the rig is opened: nothing driven
        os._exit(0)
    beats = Heartbeat.attach(hb)
    beats.beat(-4)  # OPENING
    reg.store(5.0)  # the pump runs
    beats.beat(0)
    if mode == "exit0":
        reg.store(0.0)
        mark_finished(hb)
        sys.exit(0)
    if mode == "exit1":
        reg.store(0.0)
        mark_finished(hb)
        sys.exit(1)
    if mode == "exit1-live":  # a fault exit whose own 0 V write failed
        mark_finished(hb)
        sys.exit(1)
    if mode == "code3":
        os._exit(3)  # no exit path, a code tankctl never uses
    if mode in ("exit0-no-path", "exit2-no-path", "exit130-no-path"):
        os._exit(int(mode[4:].split("-")[0]))  # a law's os._exit: a code tankctl uses, no path
    if mode == "sysexit0-no-path":
        sys.exit(0)  # SystemExit escaped without the exit path
    if mode in ("segv", "kill"):
        os.kill(os.getpid(), signal.SIGSEGV if mode == "segv" else signal.SIGKILL)
    if mode == "polite":
        def stop(signum, frame):
            reg.store(0.0)
            print(f"stopping on {signal.Signals(signum).name}", flush=True)
            mark_finished(hb)
            sys.exit(130)
        signal.signal(signal.SIGTERM, stop)
    if mode == "stubborn":
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
    if mode in ("hang", "done-then-slow"):
        for k in range(5):
            beats.beat(k)
            time.sleep(0.01)
        if mode == "done-then-slow":  # 0 V, then a long log finish: not a hang
            reg.store(0.0)
            beats.done()
            time.sleep(1.5)
            mark_finished(hb)
            sys.exit(0)
    print("ready", flush=True)
    time.sleep(60)
    """
)


@pytest.fixture
def child(tmp_path: Path) -> Path:
    path = tmp_path / "child.py"
    path.write_text(CHILD)
    return path


def forked(script: Path, *argv: str) -> Callable[[], int]:
    """The stand-in child as a function for a fork (its sys.exit is the exit code)."""

    def body() -> int:
        faulthandler.disable()  # pytest's, inherited: the "segv" child would dump its stack
        sys.argv = [str(script), *argv]
        runpy.run_path(str(script), run_name="__main__")
        return 0

    return body


@pytest.fixture(params=["spawn", "fork"])
def start(request: pytest.FixtureRequest) -> Callable[..., list[str] | Callable[[], int]]:
    """How the supervisor starts the child: ``start(script, register, mode)``."""

    def make(script: Path, *argv: str) -> list[str] | Callable[[], int]:
        if request.param == "fork":
            return forked(script, *argv)
        return [sys.executable, str(script), *argv]

    return make


@pytest.fixture
def register(tmp_path: Path) -> Path:
    path = tmp_path / "ao.reg"
    OutputRegister.create(path).close()
    return path


@pytest.fixture
def heartbeat(tmp_path: Path) -> Path:
    from tankctl.runtime.heartbeat import Heartbeat

    path = tmp_path / "hb"
    Heartbeat.create(path).close()
    return path


@pytest.mark.parametrize(("mode", "code"), [("exit0", EXIT_OK), ("exit1", EXIT_FAULT)])
def test_a_child_that_ran_its_exit_path_is_left_alone(
    start: Callable[..., list[str] | Callable[[], int]],
    child: Path,
    register: Path,
    heartbeat: Path,
    mode: str,
    code: int,
) -> None:
    lines: list[str] = []
    outcome = supervise(
        start(child, str(register), mode, str(heartbeat)),
        rig=RigConfig(),
        log_path=None,
        register=register,
        say=lines.append,
        heartbeat=heartbeat,
    )
    assert outcome.exit_code == code and not outcome.crashed and not lines
    snap = read_register(register)
    assert snap.writer_name == "loop" and snap.u_v == 0.0  # the child's own 0 V


@pytest.mark.parametrize(
    ("mode", "how"),
    [
        ("segv", "was killed by SIGSEGV"),
        ("kill", "was killed by SIGKILL"),  # what the OOM killer does
        ("code3", "exited with code 3 without its exit path"),
        # A code tankctl uses proves nothing without the handshake (a law's os._exit).
        ("exit0-no-path", "exited with code 0 without its exit path"),
        ("exit2-no-path", "exited with code 2 without its exit path"),
        ("exit130-no-path", "exited with code 130 without its exit path"),
        ("sysexit0-no-path", "exited with code 0 without its exit path"),
    ],
)
def test_a_dead_child_gets_0_V_from_the_supervisor(
    start: Callable[..., list[str] | Callable[[], int]],
    child: Path,
    register: Path,
    heartbeat: Path,
    tmp_path: Path,
    mode: str,
    how: str,
) -> None:
    lines: list[str] = []
    outcome = supervise(
        start(child, str(register), mode, str(heartbeat)),
        rig=RigConfig(),
        log_path=tmp_path / "never-written.mcap",
        register=register,
        say=lines.append,
        heartbeat=heartbeat,
    )
    assert outcome.crashed and outcome.exit_code == EXIT_FAULT
    snap = read_register(register)
    assert snap.u_v == 0.0 and snap.writer_name == "supervisor"
    (line,) = lines
    assert how in line and "virtual output register at 0 V" in line and "no log" in line
    assert outcome.zero_latency_us is not None


def test_a_fault_exit_with_the_output_still_live_is_zeroed(
    start: Callable[..., list[str] | Callable[[], int]],
    child: Path,
    register: Path,
    heartbeat: Path,
) -> None:
    lines: list[str] = []
    outcome = supervise(
        start(child, str(register), "exit1-live", str(heartbeat)),
        rig=RigConfig(),
        log_path=None,
        register=register,
        say=lines.append,
        heartbeat=heartbeat,
    )
    assert outcome.exit_code == EXIT_FAULT and not outcome.crashed  # the child's code
    snap = read_register(register)
    assert snap.u_v == 0.0 and snap.writer_name == "supervisor"
    assert lines == [
        "tankctl run: the loop process ended on a fault; supervisor: virtual output register at 0 V"
    ]


def test_a_child_that_exits_while_starting_up_is_a_usage_error(
    start: Callable[..., list[str] | Callable[[], int]],
    child: Path,
    register: Path,
    heartbeat: Path,
) -> None:
    """os._exit(0) before the rig was opened (a law's __init__ in the loop process): one
    line naming the law, exit 2, and 0 V anyway."""
    lines: list[str] = []
    outcome = supervise(
        start(child, str(register), "startup-exit0", str(heartbeat)),
        rig=RigConfig(),
        log_path=None,
        register=register,
        say=lines.append,
        heartbeat=heartbeat,
        law="my_law:Law",
    )
    assert outcome.crashed and outcome.exit_code == EXIT_USAGE
    (line,) = lines
    assert "exited with code 0 without its exit path while starting up" in line, line
    assert "the control law my_law:Law ended the process" in line
    assert read_register(register).u_v == 0.0


def test_an_unreadable_log_gets_a_note_beside_it(
    start: Callable[..., list[str] | Callable[[], int]],
    child: Path,
    register: Path,
    heartbeat: Path,
    tmp_path: Path,
) -> None:
    log = tmp_path / "run.mcap"
    log.write_bytes(b"not an mcap file")
    lines: list[str] = []
    supervise(
        start(child, str(register), "kill", str(heartbeat)),
        rig=RigConfig(),
        log_path=log,
        register=register,
        say=lines.append,
        heartbeat=heartbeat,
    )
    note = json.loads((tmp_path / "run.mcap.supervisor.json").read_text())
    assert "SIGKILL" in note["message"] and note["zeroed"] is True
    assert "note in" in lines[0] and log.read_bytes() == b"not an mcap file"


def test_zero_output_dispatch(monkeypatch: pytest.MonkeyPatch) -> None:
    from fake_daqmx import FakeDriver

    import tankctl.hal.daqmx.rig as daqmx
    from tankctl.config import load_rig

    with pytest.raises(ZeroOutputError, match="no output register"):
        zero_output_after_crash(RigConfig(), None)
    lab = load_rig("lab-tank")[0]
    # No NI driver here: the supervisor says so in one line (its caller prints it).
    with pytest.raises(ZeroOutputError, match=r"DAQmx: "):
        zero_output_after_crash(lab, None)
    # With a driver (the fake at the lowest seam), the AO the dead loop left at 4.2 V goes to 0.
    driver = FakeDriver(ao_v=4.2)
    monkeypatch.setattr(daqmx, "load_driver", lambda: driver)
    note = zero_output_after_crash(lab, None)
    assert driver.ao_v == 0.0 and ("ao.write", 0.0) in driver.calls
    assert "0 V written" in note


SUPERVISOR = textwrap.dedent(
    """
    import runpy, sys
    from pathlib import Path
    from tankctl.config import RigConfig
    from tankctl.runtime.heartbeat import Heartbeat
    from tankctl.runtime.supervisor import supervise
    child, reg, mode, how = sys.argv[1:5]
    hb = reg + ".hb"
    Heartbeat.create(hb).close()

    def body():
        sys.argv = [child, reg, mode, hb]
        runpy.run_path(child, run_name="__main__")
        return 0

    outcome = supervise(
        body if how == "fork" else [sys.executable, child, reg, mode, hb], rig=RigConfig(),
        log_path=None, register=Path(reg), grace_s=1.0, heartbeat=Path(hb),
    )
    sys.exit(outcome.exit_code)
    """
)


def run_supervisor(
    tmp_path: Path, child: Path, register: Path, mode: str, sig: int, how: str
) -> tuple[subprocess.CompletedProcess[str], str]:
    script = tmp_path / "supervisor.py"
    script.write_text(SUPERVISOR)
    proc = subprocess.Popen(
        [sys.executable, str(script), str(child), str(register), mode, how],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    assert proc.stdout.readline().strip() == "ready"  # the child runs (stdout is shared)
    proc.send_signal(sig)  # to the supervisor alone
    out, err = proc.communicate(timeout=30)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err), err


@pytest.mark.parametrize("how", ["spawn", "fork"])
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_stop_signals_to_the_supervisor_reach_the_child(
    tmp_path: Path, child: Path, register: Path, sig: int, how: str
) -> None:
    done, err = run_supervisor(tmp_path, child, register, "polite", sig, how)
    assert done.returncode == EXIT_INTERRUPTED, err
    assert "stopping on SIGTERM" in done.stdout  # forwarded as a graceful stop
    assert read_register(register).writer_name == "loop"  # the child's exit path, no crash


@pytest.mark.parametrize("how", ["spawn", "fork"])
def test_a_child_that_ignores_the_stop_is_killed_after_the_grace_time(
    tmp_path: Path, child: Path, register: Path, how: str
) -> None:
    done, err = run_supervisor(tmp_path, child, register, "stubborn", signal.SIGTERM, how)
    assert done.returncode == EXIT_INTERRUPTED
    assert "did not stop within the grace time and was killed" in err
    snap = read_register(register)
    assert snap.writer_name == "supervisor" and snap.u_v == 0.0


def test_an_exception_in_a_forked_child_ends_the_child_not_the_caller(
    register: Path, heartbeat: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """The fork runs the caller's code up to the fork twice: whatever the loop function
    does, its process ends there with a code (an escaped exception would go on to run
    the rest of the caller, here the test, a second time)."""

    def body() -> int:
        from tankctl.runtime.heartbeat import OPENING, Heartbeat

        Heartbeat.attach(heartbeat).beat(OPENING)  # the rig opens: from here 5 V may be live
        with OutputRegister.attach(register) as reg:
            reg.store(5.0)
        raise RuntimeError("a bug in the loop")

    lines: list[str] = []
    outcome = supervise(
        body,
        rig=RigConfig(),
        log_path=None,
        register=register,
        say=lines.append,
        heartbeat=heartbeat,
    )
    assert outcome.exit_code == EXIT_FAULT and outcome.crashed  # no handshake: a crash
    assert "RuntimeError: a bug in the loop" in capfd.readouterr().err  # the traceback
    snap = read_register(register)
    assert snap.u_v == 0.0 and snap.writer_name == "supervisor"  # exit 1 with 5 V: zeroed
    (line,) = lines
    assert "exited with code 1 without its exit path" in line, line


@pytest.mark.parametrize(("raised", "code"), [(SystemExit(2), 2), (KeyboardInterrupt(), 130)])
def test_a_forked_child_leaves_with_the_code_it_raised(
    register: Path, heartbeat: Path, raised: BaseException, code: int
) -> None:
    from tankctl.runtime.heartbeat import mark_finished

    def body() -> int:
        mark_finished(heartbeat)
        raise raised

    outcome = supervise(
        body, rig=RigConfig(), log_path=None, register=register, say=print, heartbeat=heartbeat
    )
    assert outcome.exit_code == code and outcome.child_returncode == code
    assert not outcome.crashed


def test_run_supervised_forks_the_loop_with_the_register(tmp_path: Path) -> None:
    """``tankctl run`` on the virtual tank: the planned loop runs in a forked child that
    gets the supervisor's output register; the register is removed afterwards."""
    seen = tmp_path / "seen.json"

    def loop(register: Path | None, heartbeat: Path) -> int:
        assert register is not None and heartbeat.exists()
        with OutputRegister.attach(register) as reg:
            reg.store(0.0)
        mark_finished(heartbeat)
        seen.write_text(
            json.dumps({"pid": os.getpid(), "register": str(register), "hb": str(heartbeat)})
        )
        return EXIT_OK

    code = run_supervised(["run"], rig=RigConfig(), log_path=None, sim_ao=None, loop=loop)
    assert code == EXIT_OK
    got = json.loads(seen.read_text())
    assert got["pid"] != os.getpid()  # a child, not this process
    assert not Path(got["register"]).exists()  # the supervisor's own files, cleaned up
    assert not Path(got["hb"]).exists()


def test_a_loop_that_stops_cycling_is_killed_and_zeroed(
    start: Callable[..., list[str] | Callable[[], int]],
    child: Path,
    register: Path,
    heartbeat: Path,
    tmp_path: Path,
) -> None:
    """Alive but hung (it beat five cycles, then nothing, pump at 5 V): the watchdog kills
    it after the stall limit and the supervisor drives 0 V, as after a crash."""
    lines: list[str] = []
    outcome = supervise(
        start(child, str(register), "hang", str(heartbeat)),
        rig=RigConfig(),
        log_path=tmp_path / "never-written.mcap",
        register=register,
        say=lines.append,
        heartbeat=heartbeat,
        stall_s=0.5,
    )
    assert outcome.crashed and outcome.exit_code == EXIT_FAULT
    assert outcome.child_returncode == -signal.SIGKILL
    snap = read_register(register)
    assert snap.u_v == 0.0 and snap.writer_name == "supervisor"
    (line,) = lines
    assert "stopped cycling (no cycle for " in line and "and was killed" in line, line
    assert "virtual output register at 0 V" in line


def test_a_loop_past_its_exit_path_is_not_watched(
    start: Callable[..., list[str] | Callable[[], int]],
    child: Path,
    register: Path,
    heartbeat: Path,
) -> None:
    """After 0 V and DONE the loop process may take longer than the limit to finish."""
    lines: list[str] = []
    outcome = supervise(
        start(child, str(register), "done-then-slow", str(heartbeat)),
        rig=RigConfig(),
        log_path=None,
        register=register,
        say=lines.append,
        heartbeat=heartbeat,
        stall_s=0.5,
    )
    assert outcome.exit_code == EXIT_OK and not outcome.crashed and not lines
    assert read_register(register).writer_name == "loop"


@pytest.mark.parametrize(("setpoint", "code"), [("40", EXIT_OK), ("400", EXIT_USAGE)])
def test_a_loop_process_started_as_a_new_interpreter_marks_its_clean_end(
    tmp_path: Path,
    heartbeat: Path,
    tankctl_cmd: list[str],
    subprocess_env: dict[str, str],
    setpoint: str,
    code: int,
) -> None:
    """The spawn path (the rig, Windows): ``tankctl run --no-supervisor --heartbeat``
    marks FINISHED after a run and after a one-line error of its own planning alike."""
    from tankctl.runtime.heartbeat import FINISHED, read_beat

    done = subprocess.run(
        [*tankctl_cmd, "run", "--no-supervisor", "--heartbeat", str(heartbeat), "--setpoint",
         setpoint, "--speed", "max", "--duration", "5", "--no-console", "--log",
         str(tmp_path / "run.mcap")],
        env=subprocess_env, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == code, done.stderr
    assert read_beat(heartbeat) == FINISHED
