"""An API session's lifetime (docs/api.md): SIGTERM and SIGHUP, a session never closed
(script end, garbage collection), commands after close(), a second thread, and values
that are not numbers. The pump voltage is read from the virtual tank's output register
(``sim_ao``) after the script's process is gone; every log is read back."""

from __future__ import annotations

import gc
import signal
import subprocess
import sys
import textwrap
import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap_check import read_validated

import tankctl
from tankctl.api.session import SessionClosedError, SessionThreadError
from tankctl.core.errors import EXIT_INTERRUPTED
from tankctl.hal.sim.register import read_register

SCRIPT = textwrap.dedent(
    """
    import sys
    import tankctl

    mode, reg = sys.argv[1], sys.argv[2]
    opts = dict(speed="1", period_s=0.05, log=reg + ".mcap", sim_ao=reg)

    def body(rig, seconds):
        ready = False
        for t in rig.clock(seconds):
            rig.set_output_v(5.0)  # the pump runs flat out
            if t > 0.3 and not ready:  # a loaded machine may skip cycles: no exact window
                ready = True
                print("ready", flush=True)

    if mode == "with":
        with tankctl.open_rig("sim", **opts) as rig:
            body(rig, 60)
    elif mode == "no-with":  # entered by hand, never closed
        rig = tankctl.open_rig("sim", **opts)
        rig.__enter__()
        body(rig, 60)
    elif mode == "never-closed":  # the script just ends
        rig = tankctl.open_rig("sim", **opts)
        rig.__enter__()
        body(rig, 0.6)
        print("script ends", flush=True)
    """
)


def start(tmp_path: Path, mode: str, env: dict[str, str]) -> tuple[subprocess.Popen[str], Path]:
    script, reg = tmp_path / "script.py", tmp_path / "ao.reg"
    script.write_text(SCRIPT)
    proc = subprocess.Popen(
        [sys.executable, str(script), mode, str(reg)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
        env=env,
    )
    assert proc.stdout is not None and proc.stderr is not None
    line = proc.stdout.readline().strip()
    if line != "ready":
        proc.kill()
        out, err = proc.communicate()
        raise AssertionError(f"{line!r}, exit {proc.returncode}: {out} {err}")
    return proc, reg


def finished_at_0_v(reg: Path) -> dict[str, Any]:
    snap = read_register(reg)
    assert snap.u_v == 0.0 and snap.writer_name == "loop"  # the loop's own exit path
    topics = read_validated(Path(str(reg) + ".mcap"))
    assert max(s["u_v"] for s in topics["/tank/sample"]) == 5.0  # it did run at 5 V
    stop = topics["/tank/event"][-1]
    assert stop["kind"] == "mode" and stop["details"]["new"] == "STOPPED"
    return stop


@pytest.mark.parametrize("mode", ["with", "no-with"])
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_sigterm_or_sighup_stops_a_session_at_0_v_with_the_log_finished(
    tmp_path: Path, subprocess_env: dict[str, str], mode: str, sig: int
) -> None:
    proc, reg = start(tmp_path, mode, subprocess_env)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == EXIT_INTERRUPTED, err
    assert "Traceback" not in err
    stop = finished_at_0_v(reg)
    name = "SIGTERM" if sig == signal.SIGTERM else "hang-up (SIGHUP)"
    assert stop["message"] == f"STOPPED: terminated ({name}); output 0 V"


def test_a_session_never_closed_is_stopped_when_the_script_ends(
    tmp_path: Path, subprocess_env: dict[str, str]
) -> None:
    proc, reg = start(tmp_path, "never-closed", subprocess_env)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert "script ends" in out
    stop = finished_at_0_v(reg)
    assert "session never closed: stopped by its finalizer" in stop["message"]


def test_a_session_nobody_refers_to_is_stopped_by_its_finalizer(tmp_path: Path) -> None:
    log = tmp_path / "gc.mcap"
    rig = tankctl.open_rig("sim", speed="max", log=log)
    rig.__enter__()
    for _ in zip(rig.clock(2), range(5), strict=False):
        rig.set_output_v(4.0)
    thread = rig._lifetime.thread if rig._lifetime is not None else None
    assert thread is not None and thread.is_alive()
    del rig
    gc.collect()
    thread.join(timeout=30)
    assert not thread.is_alive()
    topics = read_validated(log)
    assert topics["/tank/sample"][-1]["u_v"] == 0.0
    assert "session never closed" in topics["/tank/event"][-1]["message"]


def test_every_command_after_close_raises(tmp_path: Path) -> None:
    with tankctl.open_rig("sim", speed="max", log=tmp_path / "c.mcap") as rig:
        for _ in rig.clock(1):
            rig.set_output_v(3.0)
    commands = {
        "set_output_v": lambda: rig.set_output_v(1.0),
        "set_setpoint_pct": lambda: rig.set_setpoint_pct(30.0),
        "clock": lambda: rig.clock(1),
        "level_pct": rig.level_pct,
        "level_v": rig.level_v,
        "level_rate_v_per_s": rig.level_rate_v_per_s,
    }
    for name, command in commands.items():
        with pytest.raises(SessionClosedError, match="the session is closed"):
            command()
        assert name  # each one refused
    assert rig.mode == "STOPPED" and rig.result is not None  # how it ended stays readable
    assert read_validated(tmp_path / "c.mcap")["/tank/sample"][-1]["u_v"] == 0.0


def test_a_second_thread_is_refused_and_changes_nothing(tmp_path: Path) -> None:
    errors: list[BaseException] = []

    def other(rig: tankctl.RigSession) -> None:
        for command in (lambda: rig.set_output_v(5.0), lambda: rig.clock(1), rig.level_pct):
            try:
                command()
            except SessionThreadError as exc:
                errors.append(exc)

    with tankctl.open_rig("sim", speed="max", log=tmp_path / "t.mcap") as rig:
        for t in rig.clock(3):
            rig.set_output_v(2.0)
            if t == 1.0:
                thread = threading.Thread(target=other, args=(rig,))
                thread.start()
                thread.join()
    assert len(errors) == 3 and "belongs to the thread that opened it" in str(errors[0])
    u = [s["u_v"] for s in read_validated(tmp_path / "t.mcap")["/tank/sample"]]
    assert set(u[:-1]) == {2.0} and u[-1] == 0.0  # never 5 V, every cycle answered once


@pytest.mark.parametrize("bad", ["3.0", None, True, [1.0]])
def test_outputs_that_are_not_numbers_are_a_type_error(tmp_path: Path, bad: object) -> None:
    with tankctl.open_rig("sim", speed="max", log=tmp_path / "n.mcap") as rig:
        for _ in rig.clock(1):
            rig.set_output_v(np.float32(2.5))  # numpy numbers are numbers
            with pytest.raises(TypeError, match="set_output_v: expected a number"):
                rig.set_output_v(bad)  # type: ignore[arg-type]
            with pytest.raises(TypeError, match="set_setpoint_pct: expected a number"):
                rig.set_setpoint_pct(bad)  # type: ignore[arg-type]
    u = [s["u_v"] for s in read_validated(tmp_path / "n.mcap")["/tank/sample"]]
    assert set(u[:-1]) == {2.5}  # the refused value never reached the pump


def test_the_signal_handlers_are_put_back_on_close(tmp_path: Path) -> None:
    before = signal.getsignal(signal.SIGTERM)
    with tankctl.open_rig("sim", speed="max", log=tmp_path / "h.mcap") as rig:
        assert signal.getsignal(signal.SIGTERM) is not before  # the session's own
        for _ in rig.clock(0.5):
            rig.set_output_v(1.0)
    assert signal.getsignal(signal.SIGTERM) is before
