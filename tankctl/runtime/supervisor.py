"""Crash-safe output: the loop runs in a child process; this small parent drives the
pump to 0 V if the child dies without running its own exit path (docs/safety.md).

An NI E-Series analog output keeps its last voltage when the process that wrote
it dies (SIGKILL, segfault, the OOM killer), so a pump left at 5 V would keep
running. ``tankctl run`` therefore plans the run (every check, before anything
is opened), starts the loop in a child process and waits. On POSIX the child is
a fork of the planned process for the virtual tank (no second interpreter start,
no second planning; the fork happens before numpy or any thread exists); on the
rig (whose driver library this process has loaded to check it) and off POSIX it
is ``tankctl run --no-supervisor`` with the same arguments. Then:

- the child ends through its own exit path (0 V written, log closed): it says so
  in the heartbeat file as its last act (``FINISHED``, the clean-end handshake);
  the supervisor returns the child's code; after a runtime fault (1) it writes 0 V
  once more from outside, in case the loop's own write failed with the device;
- the child ends any other way — a signal, ``os._exit`` with any code (a control
  law may call it), an exception that escaped: whatever its exit code, the
  supervisor drives 0 V from outside (``zero_output_after_crash``), adds what it
  did to the log (``tankctl.log.recover``: the log is finished, the raw file kept
  as ``.broken``), prints one line, and exits 1 — or 2 when the child ended while
  starting up, before it opened the rig (a law's ``os._exit`` at import or in its
  ``__init__``).

Signals: a terminal's Ctrl-C reaches the whole foreground process group, child
included; the supervisor survives it and, if the child is still running a second
later, forwards SIGTERM (a graceful stop the loop treats like Ctrl-C; a SIGINT
sent to the supervisor alone ends up there). SIGTERM and SIGHUP to the supervisor are forwarded as
SIGTERM. A child that has not stopped ``grace_s`` after the first stop signal is
killed and the output driven to 0 V (exit 130). The child stays in the
terminal's process group so a console in it can read the keyboard.

The supervisor killed alone: the loop sees it (``tankctl.runtime.parentwatch``), writes 0 V,
logs why and ends (docs/hardening.md). Not covered here: the supervisor killed with
SIGKILL together with the child (``kill -9 -PGID``; their temp files are removed by
the next run), a dead PC, a hung driver that keeps the device
reserved. Those need hardware: a relay in the VFD enable circuit held by a
heartbeat, or the DAQmx watchdog where the device has one (docs/safety.md, "What
software does not cover").
"""

from __future__ import annotations

import contextlib
import functools
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any, NoReturn

from tankctl.config import RigConfig, SimHardware
from tankctl.core.errors import EXIT_FAULT, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE, RigError
from tankctl.runtime.heartbeat import (
    DONE,
    FINISHED,
    NOT_STARTED,
    OPENING,
    STALL_MIN_S,
    read_beat,
)

CHILD_EXIT_CODES = frozenset({EXIT_OK, EXIT_FAULT, EXIT_USAGE, EXIT_INTERRUPTED})
"""Codes the loop process ends with after its own exit path (the handshake says when it
took that path; a code alone proves nothing: ``os._exit(0)`` skips it)."""

_STOP_SIGNALS = ("SIGINT", "SIGTERM", "SIGHUP")
SIGINT_FORWARD_DELAY_S = 1.0
"""A SIGINT or SIGHUP the child did not act on within this is forwarded as SIGTERM."""


class _StopRequested(Exception):
    pass


class ZeroOutputError(RigError):
    """The supervisor could not drive the output to 0 V."""


def zero_output_after_crash(rig: RigConfig, register: Path | None) -> str:
    """Drive the pump to 0 V from outside the dead loop process; say how.

    Dispatch by backend. Raises ``ZeroOutputError`` when it could not.
    """
    hw = rig.hardware
    if isinstance(hw, SimHardware):
        from tankctl.hal.sim.register import SUPERVISOR, OutputRegister, RegisterError

        if register is None:
            raise ZeroOutputError("the virtual tank has no output register")
        try:
            with OutputRegister.attach(register) as reg:
                reg.store(0.0, SUPERVISOR)
                if reg.read().u_v != 0.0:
                    raise ZeroOutputError("the output register did not take 0 V")
        except RegisterError as exc:
            raise ZeroOutputError(str(exc)) from None
        return "virtual output register at 0 V"
    # DAQmx: open the AO channel in a fresh task (the driver released the dead child's
    # task when its process ended; force_zero_output retries while it is still
    # reserved), write 0 V once and close it.
    from tankctl.hal.daqmx.rig import force_zero_output

    try:
        return force_zero_output(hw)
    except Exception as exc:
        raise ZeroOutputError(f"DAQmx: {type(exc).__name__}: {exc}") from None


class ForkedChild:
    """The loop process as a fork of this one, with the parts of ``Popen`` that
    ``supervise`` uses (poll, wait, send_signal, kill, pid, returncode)."""

    def __init__(self, body: Callable[[], int]) -> None:
        for stream in (sys.stdout, sys.stderr):  # or the child repeats what is buffered
            with contextlib.suppress(Exception):
                stream.flush()
        pid = _posix("fork")()
        if pid == 0:
            _run_forked(body)
        self.pid: int = pid
        self.returncode: int | None = None

    def poll(self) -> int | None:
        if self.returncode is None:
            pid, status = os.waitpid(self.pid, _posix("WNOHANG"))
            if pid:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        if timeout is None:
            while self.returncode is None:
                # EINTR is retried by Python; a handler that raises breaks out.
                _, status = os.waitpid(self.pid, 0)
                self.returncode = os.waitstatus_to_exitcode(status)
            return self.returncode
        deadline = time.monotonic() + timeout
        delay_s = 0.0005
        while (code := self.poll()) is None:
            left_s = deadline - time.monotonic()
            if left_s <= 0:
                raise subprocess.TimeoutExpired("tankctl run (loop process)", timeout)
            time.sleep(min(delay_s, left_s))
            delay_s = min(delay_s * 2, 0.05)
        return code

    def send_signal(self, signum: int) -> None:
        if self.returncode is None:  # not reaped: the pid is still the child's
            os.kill(self.pid, signum)

    def kill(self) -> None:
        self.send_signal(getattr(signal, "SIGKILL"))  # noqa: B009 - POSIX only, like fork


def _posix(name: str) -> Any:
    """``os.<name>`` that exists on POSIX only (ForkedChild is never made elsewhere:
    ``can_fork``); by name, so ``mypy --platform win32`` checks the rest of the module."""
    return getattr(os, name)


def _run_forked(body: Callable[[], int]) -> NoReturn:
    """The forked child: run ``body`` and leave with its code, never returning into the
    parent's code path (an exception that escaped would run the parent's caller twice)."""
    code = EXIT_FAULT
    try:
        code = body()
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else EXIT_FAULT
    except KeyboardInterrupt:
        code = EXIT_INTERRUPTED
    except BaseException:
        with contextlib.suppress(Exception):
            traceback.print_exc()
    finally:
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        os._exit(code)


def can_fork() -> bool:
    return os.name == "posix" and hasattr(os, "fork")


@dataclass
class Outcome:
    exit_code: int
    child_returncode: int
    crashed: bool
    line: str = ""
    """The one line printed after a crash."""
    zero_latency_us: float | None = None
    """From noticing the dead child to 0 V written."""


def _terminal_mode() -> Callable[[], None]:
    """The terminal's mode now, and a function that puts it back.

    The console sets the keyboard to no echo, no line editing; a loop killed with
    SIGKILL cannot undo that, so the supervisor does. Only in the foreground (a
    background process changing the mode would be stopped by SIGTTOU). Windows has
    no termios (and its console leaves no mode behind)."""
    restore: Callable[[], None] = lambda: None  # noqa: E731
    if sys.platform != "win32":
        try:
            import termios

            fd = sys.stdin.fileno()
            saved = termios.tcgetattr(fd) if os.isatty(fd) else None
        except Exception:  # no stdin, or termios.error
            saved = None
        if saved is not None:
            from tankctl.core.tty import is_foreground

            def restore() -> None:
                with contextlib.suppress(Exception):
                    if is_foreground(fd):
                        termios.tcsetattr(fd, termios.TCSADRAIN, saved)

    return restore


def _how(returncode: int) -> str:
    if returncode < 0:
        try:
            return f"was killed by {signal.Signals(-returncode).name}"
        except ValueError:
            return f"was killed by signal {-returncode}"
    return f"exited with code {returncode}"


def _unclean_exit(returncode: int, beat: int | None, law: str | None) -> tuple[str, int]:
    """What a loop process that ended without the handshake did, and the run's exit code.

    By the last beat: before ``OPENING`` the rig was never opened (it ended while starting
    up, e.g. a law's ``os._exit`` at import or in ``__init__``: a usage error, 2); later,
    a runtime fault (1)."""
    if returncode < 0:
        return _how(returncode), EXIT_FAULT
    exited = f"exited with code {returncode} without its exit path"
    if beat in (NOT_STARTED, None):
        cause = (
            f": the control law {law} ended the process (os._exit at its import or in "
            "its __init__?)"
            if law
            else ""
        )
        return f"{exited} while starting up, before the rig was opened{cause}", EXIT_USAGE
    if beat == DONE:
        exited += " (after 0 V, before the log was finished)"
    elif beat == OPENING:
        exited += " while opening the rig"
    if law:
        exited += f": the control law {law}, or code it called, ended the process (os._exit?)"
    return exited, EXIT_FAULT


def shared_folder() -> Path | None:
    """Memory (/dev/shm) where there is one, else None: the temp folder."""
    shm = Path("/dev/shm")
    return shm if shm.is_dir() and os.access(shm, os.W_OK) else None


def _shared_file(prefix: str, suffix: str, folder: Path | None = None) -> Path:
    """A new file named for this process (``<prefix><pid>-<random><suffix>``) in memory
    where there is one, else in the temp folder. The pid in the name tells a stale file
    (its run is dead) from a live one."""
    fd, name = tempfile.mkstemp(
        prefix=f"{prefix}{os.getpid()}-", suffix=suffix, dir=folder or shared_folder()
    )
    os.close(fd)
    return Path(name)


_TEMP_NAME = re.compile(r"^tankctl-(?:hb|ao)-(\d+)-[^/\\]*\.(?:beat|reg)$")
_BLOCK_NAME = re.compile(r"^tankctl-shm-(\d+)-[0-9a-f]+$")
"""A loop process's shared block (``core.sharedmem``), named for that process."""


def owner_pid(path: Path) -> int | None:
    """The pid in the name of one of the run's temp files (the supervisor's heartbeat and
    register, a loop process's shared block), or None."""
    match = _TEMP_NAME.match(path.name) or _BLOCK_NAME.match(path.name)
    return int(match.group(1)) if match else None


def clean_stale(folders: Sequence[Path | None] = ()) -> list[Path]:
    """Remove heartbeat and register temp files and shared blocks left by runs that are
    dead (a supervisor killed with its loop, a loop killed before its writer started).
    Returns what was removed."""
    from tankctl.runtime.parentwatch import pid_alive

    removed = []
    for folder in folders or (shared_folder(), Path(tempfile.gettempdir())):
        if folder is None or not folder.is_dir():
            continue
        try:
            candidates = [
                *folder.glob("tankctl-hb-*.beat"),
                *folder.glob("tankctl-ao-*.reg"),
                *folder.glob("tankctl-shm-*"),
            ]
        except OSError:
            continue
        for path in candidates:
            pid = owner_pid(path)
            if pid is not None and pid != os.getpid() and not pid_alive(pid):
                with contextlib.suppress(OSError):
                    path.unlink()
                    removed.append(path)
                with contextlib.suppress(OSError):  # the sim relay's file beside a register
                    path.with_name(path.name + ".relay").unlink()
    return removed


def supervise(
    child: Sequence[str] | Callable[[], int],
    *,
    rig: RigConfig,
    log_path: Path | None,
    register: Path | None,
    grace_s: float = 15.0,
    say: Callable[[str], None] | None = None,
    env: dict[str, str] | None = None,
    heartbeat: Path,
    stall_s: float = STALL_MIN_S,
    law: str | None = None,
) -> Outcome:
    """Run ``child`` and wait for it: a command (``tankctl run --no-supervisor ...``)
    or a function run in a fork of this process whose return value is the exit code.

    ``heartbeat`` is a file the child's loop beats every cycle (a loop that stops cycling
    for ``stall_s`` is killed and the output driven to 0 V) and marks ``FINISHED`` when it
    leaves through its exit path; without that mark every end is a crash. ``law``: a user
    law's name, named in the line when the process ended without its exit path."""
    say = say or (lambda line: print(line, file=sys.stderr, flush=True))
    restore_terminal = _terminal_mode()
    proc: subprocess.Popen[bytes] | ForkedChild
    proc = ForkedChild(child) if callable(child) else subprocess.Popen(list(child), env=env)
    killed_why: list[tuple[str, int]] = []
    """Why the supervisor killed the child, if it did, and the exit code that means."""
    stop_watchdog = _start_watchdog(proc, heartbeat, stall_s, killed_why)
    stop_requested: list[float] = []
    blocking = [False]

    forward_at: list[float] = []
    """When to forward SIGTERM to the child (still running then)."""

    def on_stop(signum: int, frame: FrameType | None) -> None:
        now = time.monotonic()
        if not stop_requested:
            stop_requested.append(now)
        # A terminal's Ctrl-C or hang-up reaches the child too: give it a moment to stop on
        # its own (so the log names the real cause); SIGTERM, or a signal to us alone, is
        # forwarded as SIGTERM.
        group_signal = signum in (signal.SIGINT, getattr(signal, "SIGHUP", signal.SIGINT))
        delay = min(SIGINT_FORWARD_DELAY_S, grace_s / 2) if group_signal else 0.0
        forward_at[:] = [min([now + delay, *forward_at])]
        if blocking[0]:  # waitpid would resume after this handler: break out, start the grace
            blocking[0] = False
            raise _StopRequested

    restore = []
    for name in _STOP_SIGNALS:
        signum = getattr(signal, name, None)
        if signum is not None:
            restore.append((signum, signal.signal(signum, on_stop)))
    try:
        while proc.returncode is None:
            try:
                if stop_requested:
                    now = time.monotonic()
                    if forward_at and forward_at[0] <= now:
                        forward_at.clear()
                        if proc.poll() is None and os.name == "posix":
                            proc.send_signal(signal.SIGTERM)
                    left_s = stop_requested[0] + grace_s - now
                    if forward_at:
                        left_s = min(left_s, forward_at[0] - now)
                    try:
                        proc.wait(timeout=max(left_s, 0.0))
                    except subprocess.TimeoutExpired:
                        if forward_at or stop_requested[0] + grace_s > time.monotonic():
                            continue  # time to forward, not yet to kill
                        raise
                else:
                    blocking[0] = True
                    proc.wait()
            except _StopRequested:
                pass
            except subprocess.TimeoutExpired:
                # It ignored a stop that was asked for: 130, as a stop.
                killed_why.append(
                    ("did not stop within the grace time and was killed", EXIT_INTERRUPTED)
                )
                proc.kill()
                proc.wait()
            finally:
                blocking[0] = False
        stop_watchdog()
        returncode = proc.returncode
        killed = killed_why[0] if killed_why and returncode < 0 else None
        beat = read_beat(heartbeat)
        if beat == FINISHED:  # the handshake: its own exit path ran to the end
            if returncode == EXIT_FAULT or returncode not in CHILD_EXIT_CODES:
                _confirm_zero(rig, register, say)
            if returncode in CHILD_EXIT_CODES:
                return Outcome(returncode, returncode, crashed=False)
            how, code = killed or (_how(returncode), EXIT_FAULT)
            line = f"tankctl run: the loop process (pid {proc.pid}) {how} after its exit path"
            with contextlib.suppress(OSError):
                say(line)
            return Outcome(code, returncode, crashed=False, line=line)
        killed = killed or _unclean_exit(returncode, beat, law)
        return _after_crash(
            proc.pid, returncode, rig, log_path, register, killed, say, restore_terminal
        )
    finally:
        stop_watchdog()
        for signum, handler in restore:
            signal.signal(signum, handler)


def _start_watchdog(
    proc: subprocess.Popen[bytes] | ForkedChild,
    heartbeat: Path,
    stall_s: float,
    killed_why: list[tuple[str, int]],
) -> Callable[[], None]:
    """Watch the loop's heartbeat in a thread; kill a loop that stopped cycling. Returns
    a function that stops the watch (idempotent)."""
    from tankctl.runtime.heartbeat import Heartbeat, StallWatch

    beats = Heartbeat.attach(heartbeat)
    watch = StallWatch(stall_s)
    done = threading.Event()

    def run() -> None:
        while not done.wait(watch.poll_s):
            stalled_s = watch.observe(beats.read(), time.monotonic())
            if watch.finished:
                return
            if stalled_s is not None:
                why = f"stopped cycling (no cycle for {stalled_s:.1f} s) and was killed"
                killed_why.append((why, EXIT_FAULT))
                with contextlib.suppress(OSError):
                    proc.kill()  # the main thread's wait then returns: 0 V from here
                return

    thread = threading.Thread(target=run, name="tankctl-watchdog", daemon=True)
    thread.start()

    def stop() -> None:
        if not done.is_set():
            done.set()
            thread.join()
            beats.close()

    return stop


def _confirm_zero(rig: RigConfig, register: Path | None, say: Callable[[str], None]) -> None:
    """After a runtime fault (exit 1) the loop's own 0 V may have failed with the device
    (it then said "could not write 0 V"): write 0 V once more from a fresh task. The sim's
    register can be read back, so it is only written when it is not already at 0 V."""
    backend: str = rig.hardware.backend
    if backend == "sim" and register is not None:
        from tankctl.hal.sim.register import RegisterError, read_register

        with contextlib.suppress(RegisterError):
            if read_register(register).u_v == 0.0:
                return
    try:
        how = zero_output_after_crash(rig, register)
    except ZeroOutputError as exc:
        how = f"COULD NOT DRIVE 0 V ({exc}): SWITCH THE PUMP OFF BY HAND"
    else:
        if backend != "sim":
            return  # the expected case on hardware: a redundant 0 V, nothing to report
    with contextlib.suppress(OSError):
        say(f"tankctl run: the loop process ended on a fault; supervisor: {how}")


def _after_crash(
    pid: int,
    returncode: int,
    rig: RigConfig,
    log_path: Path | None,
    register: Path | None,
    killed: tuple[str, int],
    say: Callable[[str], None],
    restore_terminal: Callable[[], None],
) -> Outcome:
    noticed = time.monotonic_ns()
    try:
        how_zero = zero_output_after_crash(rig, register)
        zeroed = True
    except ZeroOutputError as exc:
        how_zero = f"COULD NOT DRIVE 0 V ({exc}): SWITCH THE PUMP OFF BY HAND"
        zeroed = False
    latency_us = (time.monotonic_ns() - noticed) / 1000.0
    how, code = killed
    what = f"the loop process (pid {pid}) {how}"
    done = f"supervisor: {how_zero}" + (f" {latency_us:.0f} µs later" if zeroed else "")
    log_note = _note_in_log(log_path, what, done, pid, returncode, code, latency_us, zeroed)
    line = f"tankctl run: {what}; {done}; {log_note}"
    restore_terminal()  # after 0 V: the console's keyboard mode died with the loop
    with contextlib.suppress(OSError):  # the terminal may be gone (SIGHUP); 0 V came first
        say(line)
    return Outcome(
        code, returncode, crashed=True, line=line, zero_latency_us=latency_us if zeroed else None
    )


def _note_in_log(
    log_path: Path | None,
    what: str,
    done: str,
    pid: int,
    returncode: int,
    code: int,
    latency_us: float,
    zeroed: bool,
) -> str:
    if log_path is None or not log_path.exists():
        return "no log to finish"
    import json

    from tankctl.core.errors import TankctlError
    from tankctl.log.recover import Note, recover_in_place
    from tankctl.log.writerlock import wait_for_writer

    # A log writer process outlives the loop: it drains what the loop stored, flushes
    # and exits (releasing the file's lock); recover what it wrote, not half of it. One
    # that is stopped (SIGSTOP) or never finishes is killed: none is left behind.
    wait_for_writer(log_path, kill_stalled=True)

    wall = time.time_ns()
    details = {
        "source": "supervisor",
        "pid": pid,
        "returncode": returncode,
        "zeroed": zeroed,
        "zero_latency_us": latency_us,
    }
    notes = [
        Note(wall, "fault", f"{what}; {done}", details),
        Note(
            wall,
            "mode",
            f"STOPPED: {what}; " + ("output 0 V by the supervisor" if zeroed else done),
            {"new": "STOPPED", "exit_code": code, "source": "supervisor"},
        ),
    ]
    try:
        report, broken = recover_in_place(log_path, notes)
    except (TankctlError, OSError) as exc:
        side = log_path.with_name(log_path.name + ".supervisor.json")
        try:
            side.write_text(json.dumps({"message": f"{what}; {done}", **details}) + "\n")
        except OSError:
            return f"log left as it was ({exc})"
        return f"log left as it was ({exc}); note in {side}"
    span = f" to t = {report.last_t_s:.1f} s" if report.last_t_s is not None else ""
    return f"log finished: {log_path} ({report.samples} samples{span}; raw file kept as {broken})"


def _child_env() -> dict[str, str]:
    """The child imports the same tankctl as this process, wherever that came from."""
    root = str(Path(__file__).resolve().parents[2])
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
    return env


def run_supervised(
    argv: Sequence[str],
    *,
    rig: RigConfig,
    log_path: Path | None,
    sim_ao: Path | None,
    period_s: float = 0.1,
    loop: Callable[[Path | None, Path], int] | None = None,
    speed: float = 1.0,
    temp_folder: Path | None = None,
    law: str | None = None,
) -> int:
    """``tankctl run`` (the parent): the loop in a child, under supervision.

    ``loop(register, heartbeat)`` runs the planned loop in a fork where the OS has
    ``fork``; otherwise (or without ``loop``) the child is the same command line again
    (the spawn path Windows takes). The loop beats ``heartbeat`` every cycle; one that
    stops for ``stall_limit_s(period_s, speed)`` is killed and the output driven to 0 V.
    Heartbeat and register temp files carry this process's pid in their name; those of
    dead runs are removed first, ours on every way out (the loop removes them itself if
    this process dies)."""
    from tankctl.runtime.heartbeat import Heartbeat, stall_limit_s

    clean_stale((temp_folder,) if temp_folder is not None else ())
    register = sim_ao
    own_register = False
    heartbeat: Path | None = None
    try:
        if rig.hardware.backend == "sim":
            from tankctl.hal.sim.register import OutputRegister

            if register is None:
                register = _shared_file("tankctl-ao-", ".reg", temp_folder)
                own_register = True
            OutputRegister.create(register).close()
        heartbeat = _shared_file("tankctl-hb-", ".beat", temp_folder)
        Heartbeat.create(heartbeat).close()
        child: list[str] | Callable[[], int]
        if loop is not None and can_fork():
            child = functools.partial(loop, register, heartbeat)
        else:
            child = [sys.executable, "-m", "tankctl", *argv, "--no-supervisor"]
            if log_path is not None:
                child += ["--log", str(log_path)]  # the path the parent checked, not a new one
            if register is not None:
                child += ["--sim-ao", str(register)]
            child += ["--heartbeat", str(heartbeat), "--supervisor-pid", str(os.getpid())]
        outcome = supervise(
            child,
            rig=rig,
            log_path=log_path,
            register=register,
            env=_child_env(),
            heartbeat=heartbeat,
            stall_s=stall_limit_s(period_s, speed),
            law=law,
        )
        return outcome.exit_code
    finally:
        # A crashed loop's shared block (in memory, wherever the run's temp files are).
        clean_stale(() if temp_folder is None else (temp_folder, shared_folder()))
        if heartbeat is not None:
            heartbeat.unlink(missing_ok=True)
        if own_register and register is not None:
            register.unlink(missing_ok=True)
            register.with_name(register.name + ".relay").unlink(missing_ok=True)  # the sim relay
