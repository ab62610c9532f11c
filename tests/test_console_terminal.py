"""The key reader on a real pseudo-terminal: cbreak mode, suspend/quit keys off,
keys delivered from its own thread, the mode restored exactly. And the driver's
guard against a failing render."""

from __future__ import annotations

import io
import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from rich.console import Console

from tankctl.console import layout
from tankctl.console.terminal import KeyReader, console_possible, keys_possible

posix_only = pytest.mark.skipif(sys.platform == "win32", reason="POSIX terminals only")


@posix_only
def test_key_reader_on_a_pty_sets_cbreak_and_restores_it() -> None:
    import termios

    master, slave = os.openpty()
    stdin = os.fdopen(slave, "rb", buffering=0)
    before = termios.tcgetattr(slave)
    got: list[str] = []
    done = threading.Event()

    def on_key(key: str) -> None:
        got.append(key)
        if key == "q":
            done.set()

    reader = KeyReader(on_key, stdin)
    reader.start()
    try:
        mode = termios.tcgetattr(slave)
        lflag, cc = mode[3], mode[6]
        assert not lflag & termios.ICANON and not lflag & termios.ECHO
        assert lflag & termios.ISIG  # Ctrl-C still raises SIGINT: the safe stop
        off = bytes([os.fpathconf(slave, "PC_VDISABLE") % 256])
        assert cc[termios.VSUSP] == off and cc[termios.VQUIT] == off
        os.write(master, b"s45\r\x1b[A\x1a q")
        assert done.wait(5), got
    finally:
        reader.stop()
    assert got == ["s", "4", "5", "enter", "up", "ctrl-z", " ", "q"]
    assert termios.tcgetattr(slave) == before
    reader.restore()  # a second restore (atexit backstop) is harmless
    stdin.close()
    os.close(master)


def test_no_console_or_keys_without_a_terminal() -> None:
    assert not console_possible(io.StringIO())
    assert not keys_possible(io.StringIO())
    r, w = os.pipe()
    with os.fdopen(r) as rf, os.fdopen(w, "w") as wf:
        assert not console_possible(wf) and not keys_possible(rf)


@posix_only
def test_a_terminal_that_is_not_ours_is_left_alone() -> None:
    # A pty that is not this process's controlling terminal: we are not its
    # foreground process group, so no console and no key reading (SIGTTIN/SIGTTOU).
    master, slave = os.openpty()
    try:
        with os.fdopen(os.dup(slave), "w") as f:
            assert not console_possible(f)
            assert not keys_possible(f)
    finally:
        os.close(master)
        os.close(slave)


def test_a_failing_render_never_reaches_the_run(monkeypatch: pytest.MonkeyPatch) -> None:
    from tankctl.console.live import ConsoleDriver
    from tankctl.console.snapshot import static_from
    from tankctl.runtime.assembly import build_runtime
    from tankctl.runtime.clock import VirtualClock
    from tankctl.runtime.lockstep import sim_plan

    plan = sim_plan(setpoint_pct=40.0, duration_s=1.0)
    runtime, _ = build_runtime(plan, clock=VirtualClock())
    out = io.StringIO()
    con = Console(file=out, width=100, height=30)
    driver = ConsoleDriver(
        runtime, static_from(runtime, "tuned", "", 1.0), console=con, keys=False, screen=False
    )

    def broken(*args: object, **kw: object) -> layout.Frame:
        raise ZeroDivisionError("boom")

    monkeypatch.setattr(layout, "render", broken)
    driver.live.start()
    driver.render_once()
    driver.render_once()
    driver.live.stop()
    assert driver.error == "ZeroDivisionError: boom"
    assert "console render failed: ZeroDivisionError: boom" in out.getvalue()
    assert "console error: ZeroDivisionError: boom" in driver.farewell()
    assert runtime.run().exit_code == 0


def test_piped_output_gets_the_status_lines(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    args = ["run", "--setpoint", "40", "--speed", "max", "--duration", "5"]
    out = subprocess.run(
        [*tankctl_cmd, *args, "--log", str(tmp_path / "piped.mcap")],
        capture_output=True,
        text=True,
        env=subprocess_env,
        timeout=60,
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("tankctl ") and "SIMULATED TANK (fopdt)" in out.stdout
    assert "\x1b[" not in out.stdout  # no escape sequences: not the console
    assert "run ended: finished (exit 0)" in out.stdout


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="per-thread nice is Linux's")
def test_render_thread_alone_runs_at_a_lower_priority() -> None:
    import time

    from tankctl.console.live import RENDER_NICE, ConsoleDriver
    from tankctl.console.snapshot import static_from
    from tankctl.runtime.assembly import build_runtime
    from tankctl.runtime.clock import VirtualClock
    from tankctl.runtime.lockstep import sim_plan

    plan = sim_plan(setpoint_pct=40.0, duration_s=1.0)
    runtime, _ = build_runtime(plan, clock=VirtualClock())
    con = Console(file=io.StringIO(), width=100, height=30)
    driver = ConsoleDriver(
        runtime, static_from(runtime, "tuned", "", 1.0), console=con, keys=False, screen=False
    )
    main_nice = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())
    driver.start()
    try:
        deadline = time.monotonic() + 10
        while driver.frames < 1:
            assert time.monotonic() < deadline, "no frame drawn"
            time.sleep(0.01)
        assert driver.render_tid is not None
        assert os.getpriority(os.PRIO_PROCESS, driver.render_tid) == max(main_nice, RENDER_NICE)
        assert os.getpriority(os.PRIO_PROCESS, threading.get_native_id()) == main_nice
    finally:
        driver.stop()


def test_a_dead_view_process_is_reported_and_the_run_goes_on(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from tankctl.console.live import ConsoleDriver
    from tankctl.console.snapshot import static_from
    from tankctl.console.view import ViewProcess
    from tankctl.runtime.assembly import build_runtime
    from tankctl.runtime.clock import VirtualClock
    from tankctl.runtime.lockstep import sim_plan

    plan = sim_plan(setpoint_pct=40.0, duration_s=5.0)
    runtime, _ = build_runtime(plan, clock=VirtualClock())
    view = ViewProcess()
    driver = ConsoleDriver(runtime, static_from(runtime, "tuned", "", 1.0), keys=False, view=view)
    view.start(driver.static)
    assert view.proc is not None
    view.proc.kill()
    view.proc.wait()
    for _ in range(3):  # the pipe may take a write or two to report the broken end
        driver.send_once()
    assert driver.error is not None and "view process gone" in driver.error
    view.stop()
    assert "\x1b[?1049l" in capsys.readouterr().out  # alternate screen left for it
    assert runtime.run().exit_code == 0
