"""A user law that ends the process, forks or returns a non-number (docs/laws-custom.md,
docs/safety.md): whatever it does, the pump is at 0 V once every process is gone (read
from the virtual tank's output register, ``--sim-ao``), the log is finished, and the exit
code and one line say what happened.

Each case is a real ``tankctl run`` (supervisor, forked loop process) on the virtual tank,
lock-step unless it needs the log writer process (real time at 10x)."""

from __future__ import annotations

import subprocess
import textwrap
from pathlib import Path
from typing import Any

import pytest
from mcap_check import read_validated

from tankctl.core.errors import EXIT_FAULT, EXIT_USAGE
from tankctl.hal.sim.register import read_register

LAWS = textwrap.dedent(
    """
    import os, sys, time

    N = 50  # cycles at 5 V before the law misbehaves


    class _Full:
        def __init__(self, limits):
            self.n = 0

        def update(self, x):
            self.n += 1
            if self.n > N:
                return self.bad()
            return 5.0


    class Exit0(_Full):
        def bad(self):
            os._exit(0)


    class Exit2(_Full):
        def bad(self):
            os._exit(2)


    class Exit130(_Full):
        def bad(self):
            os._exit(130)


    class SysExit0(_Full):
        def bad(self):
            sys.exit(0)


    class GenExit(_Full):
        def bad(self):
            raise GeneratorExit


    class Base(_Full):
        def bad(self):
            raise BaseException("odd")


    class Fork(_Full):
        def bad(self):
            if self.n == N + 1:
                pid = os.fork()
                if pid == 0:  # the copy would go on as a second loop
                    return 0.0
            return 5.0


    class ForkExit(_Full):
        def bad(self):
            if self.n == N + 1 and os.fork() == 0:
                time.sleep(30)  # a long-lived copy, then sys.exit through the loop
                sys.exit(0)
            return 5.0


    class Str(_Full):
        def bad(self):
            return "4.5"


    class Nothing(_Full):
        def bad(self):
            return None


    class InitSysExit:
        def __init__(self, limits):
            sys.exit(0)

        def update(self, x):
            return 5.0


    class InitExit:
        def __init__(self, limits):
            os._exit(0)

        def update(self, x):
            return 5.0


    class InitExitInLoop:
        # Built fine while the run is planned, then os._exit in the loop process (a law
        # that behaves differently the second time): the supervisor's handshake sees it.
        built = 0

        def __init__(self, limits):
            type(self).built += 1
            if type(self).built > 1:
                os._exit(0)

        def update(self, x):
            return 5.0


    class ResetExit(_Full):
        def reset(self):  # called on MANUAL -> AUTO, outside update
            sys.exit(0)


    class PosixExitInLoop(InitExitInLoop):
        # posix._exit is not the os._exit swapped while a law is built: only the handshake
        # can tell.
        def __init__(self, limits):
            type(self).built += 1
            if type(self).built > 1:
                import posix
                posix._exit(0)
    """
)


@pytest.fixture
def lab(tmp_path: Path) -> Path:
    (tmp_path / "bad_laws.py").write_text(LAWS)
    (tmp_path / "exits_on_import.py").write_text("import sys\nsys.exit(0)\n")
    (tmp_path / "os_exits_on_import.py").write_text("import os\nos._exit(0)\n")
    for name in ("exits_on_import", "os_exits_on_import"):
        (tmp_path / f"{name}.py").write_text(
            (tmp_path / f"{name}.py").read_text() + "class Law:\n    def update(self, x): ...\n"
        )
    return tmp_path


def run_law(
    lab: Path, cmd: list[str], env: dict[str, str], law: str, *extra: str
) -> tuple[subprocess.CompletedProcess[str], Path, Path]:
    log, reg = lab / "run.mcap", lab / "ao.reg"
    speed = ["--speed", "max"] if "--speed" not in extra else []
    done = subprocess.run(
        [*cmd, "run", "--controller", law, "--setpoint", "40", "--duration", "20",
         "--no-console", "--log", str(log), "--sim-ao", str(reg), *speed, *extra],
        cwd=lab, env={**env, "PYTHONPATH": str(lab)}, capture_output=True, text=True,
        timeout=120,
    )  # fmt: skip
    return done, log, reg


def last_stop(log: Path) -> dict[str, Any]:
    events = read_validated(log)["/tank/event"]
    stop = events[-1]
    assert stop["kind"] == "mode" and stop["details"]["new"] == "STOPPED", events[-3:]
    return stop


def one_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.startswith("tankctl run:")]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.mark.parametrize(
    ("law", "extra"),
    [
        ("Exit0", ()),
        ("Exit2", ()),
        ("Exit130", ()),
        # real time: the log writer is a process of its own, the log finished from outside
        ("Exit0", ("--speed", "5", "--period", "0.1")),  # 20 ms cycles: load rarely trips it
    ],
)
def test_os_exit_in_update_gets_0_v_and_a_finished_log_from_the_supervisor(
    lab: Path,
    tankctl_cmd: list[str],
    subprocess_env: dict[str, str],
    law: str,
    extra: tuple[str, ...],
) -> None:
    done, log, reg = run_law(lab, tankctl_cmd, subprocess_env, f"bad_laws:{law}", *extra)
    assert done.returncode == EXIT_FAULT, done.stderr
    line = one_line(done.stderr)
    code = {"Exit0": 0, "Exit2": 2, "Exit130": 130}[law]
    assert f"exited with code {code} without its exit path" in line, line
    assert f"the control law bad_laws:{law}, or code it called, ended the process" in line
    snap = read_register(reg)
    assert snap.u_v == 0.0 and snap.writer_name == "supervisor"
    stop = last_stop(log)
    assert stop["details"]["source"] == "supervisor" and stop["details"]["exit_code"] == 1


@pytest.mark.parametrize(
    ("law", "what"),
    [
        ("SysExit0", "SystemExit(0)"),
        ("GenExit", "GeneratorExit"),
        ("Base", "BaseException(odd)"),
    ],
)
def test_a_law_that_raises_systemexit_or_any_baseexception_stops_the_run_at_0_v(
    lab: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str], law: str, what: str
) -> None:
    done, log, reg = run_law(lab, tankctl_cmd, subprocess_env, f"bad_laws:{law}")
    assert done.returncode == EXIT_FAULT, done.stderr
    assert "Traceback" not in done.stderr
    snap = read_register(reg)
    assert snap.u_v == 0.0 and snap.writer_name == "loop"  # the loop's own exit path
    stop = last_stop(log)
    assert f"the control law bad_laws:{law} ended the process ({what})" in stop["message"]
    assert stop["t_s"] < 10  # at cycle 51, not "finished" at the end
    samples = read_validated(log)["/tank/sample"]
    assert len(samples) == 50 and samples[-1]["u_v"] == 5.0


@pytest.mark.parametrize("law", ["Fork", "ForkExit"])
def test_a_law_that_forks_trips_and_its_copy_never_runs_the_loop(
    lab: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str], law: str
) -> None:
    done, log, reg = run_law(lab, tankctl_cmd, subprocess_env, f"bad_laws:{law}")
    assert done.returncode == EXIT_FAULT, done.stderr  # finished while TRIPPED
    snap = read_register(reg)
    assert snap.u_v == 0.0 and snap.writer_name == "loop"
    topics = read_validated(log)
    events = topics["/tank/event"]
    messages = [e["message"] for e in events]
    assert any("the control law forked a process" in m for m in messages), messages
    assert not any("supervisor" in m for m in messages), messages  # no false "supervisor died"
    assert events[-1]["message"].startswith("STOPPED: finished while TRIPPED")
    samples = topics["/tank/sample"]
    ks = [s["k"] for s in samples]
    assert ks == sorted(set(ks))  # one loop: no cycle twice
    assert all(s["u_v"] == 0.0 for s in samples[50:])  # tripped from the fork on
    assert len(samples) == 201  # the parent went on to the end


@pytest.mark.parametrize(("law", "shown"), [("Str", "'4.5' (str)"), ("Nothing", "None (NoneType)")])
def test_a_law_returning_a_non_number_trips_with_a_clear_event(
    lab: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str], law: str, shown: str
) -> None:
    done, log, reg = run_law(lab, tankctl_cmd, subprocess_env, f"bad_laws:{law}")
    assert done.returncode == EXIT_FAULT, done.stderr
    assert read_register(reg).u_v == 0.0
    faults = [e["message"] for e in read_validated(log)["/tank/event"] if e["kind"] == "fault"]
    assert faults == [f"control law failed: bad_laws:{law} returned {shown}, not a number"]


@pytest.mark.parametrize(
    ("law", "said"),
    [
        ("bad_laws:InitSysExit", "InitSysExit(limits) failed: it called sys.exit(0)"),
        ("bad_laws:InitExit", "InitExit(limits) failed: it called os._exit(0)"),
        ("exits_on_import:Law", "importing exits_on_import failed: it called sys.exit(0)"),
        ("os_exits_on_import:Law", "importing os_exits_on_import failed: it called os._exit(0)"),
    ],
)
def test_a_law_that_exits_at_import_or_in_init_is_one_line_and_exit_2(
    lab: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str], law: str, said: str
) -> None:
    done, log, reg = run_law(lab, tankctl_cmd, subprocess_env, law)
    assert done.returncode == EXIT_USAGE, done.stderr
    assert said in one_line(done.stderr)
    assert not log.exists() and not reg.exists()  # planning: nothing opened, nothing created


def test_os_exit_in_init_in_the_loop_process_is_one_line_and_exit_2(
    lab: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    done, _, reg = run_law(lab, tankctl_cmd, subprocess_env, "bad_laws:InitExitInLoop")
    assert done.returncode == EXIT_USAGE, done.stderr
    assert "InitExitInLoop(limits) failed: it called os._exit(0)" in one_line(done.stderr)
    assert read_register(reg).u_v == 0.0


def test_an_exit_past_every_check_while_the_loop_process_starts_is_one_line_and_exit_2(
    lab: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    done, _, reg = run_law(lab, tankctl_cmd, subprocess_env, "bad_laws:PosixExitInLoop")
    assert done.returncode == EXIT_USAGE, done.stderr
    line = one_line(done.stderr)
    assert "exited with code 0 without its exit path while starting up" in line, line
    assert "the control law bad_laws:PosixExitInLoop ended the process" in line
    snap = read_register(reg)
    assert snap.u_v == 0.0 and snap.writer_name == "supervisor"


def test_a_law_that_exits_in_reset_stops_the_run_at_0_v(
    lab: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """reset() runs on MANUAL -> AUTO, from the command, not from update: the same stop."""
    from tankctl.hal.sim.register import OutputRegister
    from tankctl.runtime.assembly import build_runtime
    from tankctl.runtime.clock import VirtualClock
    from tankctl.runtime.lockstep import sim_plan
    from tankctl.runtime.loop import Command
    from tankctl.runtime.scripted import ScheduledCommands

    monkeypatch.syspath_prepend(str(lab))
    plan = sim_plan(controller="bad_laws:ResetExit", setpoint_pct=40.0, duration_s=20.0)
    plan.log_path, plan.sim_ao_path = lab / "reset.mcap", lab / "ao.reg"
    OutputRegister.create(plan.sim_ao_path).close()
    commands = ScheduledCommands(
        [(1.0, Command("manual", 4.0, "test")), (2.0, Command("auto", None, "test"))]
    )
    runtime, _ = build_runtime(plan, clock=VirtualClock(), commands=commands)
    commands.bind(lambda: runtime.t_s)
    result = runtime.run()
    assert result.exit_code == EXIT_FAULT
    assert "the control law bad_laws:ResetExit ended the process (SystemExit(0))" in result.reason
    assert read_register(plan.sim_ao_path).u_v == 0.0
    assert last_stop(plan.log_path)["t_s"] == pytest.approx(2.0)
