"""The fault matrix (issue 6): every failure ends with the pump at 0 V, the right mode,
its event in the log and the right exit code.

One parametrized suite. Lock-step cases run the real runtime, safety checks, laws and
MCAP log against the virtual tank, with a probe under the rig that timestamps every
write (virtual clock). Signal cases run ``tankctl run`` as a user does, supervised,
and read the virtual tank's analog output from its register file.

Set ``TANKCTL_MATRIX_REPORT=path`` to append one JSON line per case (for the report).
"""

from __future__ import annotations

import dataclasses
import errno
import json
import os
import signal
import struct
import subprocess
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, cast

import pytest
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader
from mcap_check import read_validated

from tankctl.config import FaultSpec, RigConfig, load_rig
from tankctl.core.errors import EXIT_FAULT, EXIT_INTERRUPTED, EXIT_OK, ReadError
from tankctl.core.provenance import __version__
from tankctl.hal import Reading
from tankctl.hal.sim.register import read_register
from tankctl.hal.sim.rig import SimRig
from tankctl.log.read import read_run
from tankctl.log.writer import RunLog
from tankctl.runtime.assembly import build_runtime, make_rig
from tankctl.runtime.clock import VirtualClock
from tankctl.runtime.lockstep import sim_plan

PERIOD_S = 0.1
PERIOD_NS = 100_000_000


# --- observation -----------------------------------------------------------------------------


@dataclass
class Observed:
    exit_code: int
    mode: str
    """The mode the fault led to (TRIPPED, or STOPPED for a fatal fault)."""
    detect_s: float | None
    """When the runtime (or supervisor) saw the fault, run time."""
    zero_s: float | None
    """When 0 V was written after that."""
    onset_s: float | None
    event: str
    """The message of the fault's event, as found in the log."""
    writes_after: list[float] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def to_zero_s(self) -> float | None:
        if self.detect_s is None or self.zero_s is None:
            return None
        return self.zero_s - self.detect_s


class Probe:
    """Under the runtime, over the sim rig: timestamps every output write on the clock.
    With ``raise_read_at_s`` the read raises like a driver error (a ReadError)."""

    def __init__(self, inner: SimRig, clock: VirtualClock, raise_read_at_s: float | None = None):
        self.inner = inner
        self.clock = clock
        self.backend = inner.backend
        self.description = inner.description
        self.raise_read_at_ns = None if raise_read_at_s is None else round(raise_read_at_s * 1e9)
        self.writes: list[tuple[float, str, float]] = []

    def open(self) -> None:
        self.inner.open()

    def read(self, t_ns: int) -> Reading:
        if self.raise_read_at_ns is not None and t_ns >= self.raise_read_at_ns:
            raise ReadError("DAQ read failed: device not responding (simulated driver error)")
        return self.inner.read(t_ns)

    def write(self, u_v: float) -> None:
        self.inner.write(u_v)
        self.writes.append((self.clock.now_ns() / 1e9, "write", self.inner.u_v))

    def safe(self) -> None:
        self.inner.safe()
        self.writes.append((self.clock.now_ns() / 1e9, "safe", 0.0))

    def close(self) -> None:
        self.inner.close()


class FullDisk:
    """A file that takes ``limit`` bytes and then fails like a full disk (ENOSPC)."""

    def __init__(self, f: IO[bytes], limit: int):
        self.f = f
        self.limit = limit
        self.name = f.name

    def write(self, data: bytes) -> int:
        room = self.limit - self.f.tell()
        if len(data) > room:
            self.f.write(bytes(data[: max(room, 0)]))
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return self.f.write(data)

    def tell(self) -> int:
        return self.f.tell()

    def flush(self) -> None:
        self.f.flush()

    def close(self) -> None:
        self.f.close()


def _rig(**validation: float) -> RigConfig:
    rig, _ = load_rig("sim")
    return dataclasses.replace(rig, validation=dataclasses.replace(rig.validation, **validation))


def lockstep(
    tmp_path: Path,
    *,
    faults: tuple[FaultSpec, ...] = (),
    rig: RigConfig | None = None,
    duration_s: float = 200.0,
    raise_read_at_s: float | None = None,
    disk_limit_bytes: int | None = None,
    onset_s: float | None = None,
    detect: Callable[[dict[str, Any]], bool],
) -> Observed:
    plan = sim_plan(setpoint_pct=40.0, duration_s=duration_s, faults=faults, rig=rig or "sim")
    log = tmp_path / "run.mcap"
    clock = VirtualClock()
    inner = make_rig(plan, clock)
    assert isinstance(inner, SimRig)
    probe = Probe(inner, clock, raise_read_at_s)
    if disk_limit_bytes is None:
        plan.log_path = log
        runtime, _ = build_runtime(plan, clock=clock, rig=probe)
    else:  # the seam: a real RunLog on a file that fills up
        runtime, _ = build_runtime(plan, clock=clock, rig=probe)
        stream = FullDisk(open(log, "xb"), disk_limit_bytes)  # noqa: SIM115 - RunLog closes it
        runtime.publisher.log = RunLog(
            log, library=f"tankctl {__version__}", stream=cast(IO[bytes], stream)
        )
    result = runtime.run()

    if disk_limit_bytes is None:
        events = read_validated(log)["/tank/event"]
    else:  # the log is what failed: the events are in memory; the file is read as far as it got
        events = [
            {"t_s": e.t_s, "kind": e.kind, "message": e.message, "details": e.details}
            for e in runtime.publisher.recent_events
        ]
    hit = next(e for e in events if detect(e))
    detect_s = hit["t_s"]
    # the mode the fault led to: a mode change within a period of seeing it (else unchanged)
    modes = [
        e
        for e in events
        if e["kind"] == "mode" and detect_s - 1e-9 <= e["t_s"] <= detect_s + PERIOD_S + 1e-9
    ]
    i_zero = next(
        (i for i, (t, _, u) in enumerate(probe.writes) if u == 0.0 and t >= detect_s - 1e-9),
        None,
    )
    zero = None if i_zero is None else probe.writes[i_zero][0]
    after = [] if i_zero is None else [u for _, _, u in probe.writes[i_zero:]]
    return Observed(
        exit_code=result.exit_code,
        mode=modes[0]["details"]["new"] if modes else "AUTO",
        detect_s=detect_s,
        zero_s=zero,
        onset_s=onset_s,
        event=hit["message"],
        writes_after=after,
        extra={"log": log, "result": result, "events": events, "probe": probe},
    )


def cause(name: str) -> Callable[[dict[str, Any]], bool]:
    return lambda e: e["details"].get("cause") == name


def message(text: str) -> Callable[[dict[str, Any]], bool]:
    return lambda e: e["kind"] in ("fault", "mode", "alarm") and text in e["message"]


def fault(kind: str, t_s: float, duration_s: float | None = None, value: float | None = None):
    return (FaultSpec(kind=kind, t_s=t_s, duration_s=duration_s, value=value),)  # type: ignore[arg-type]


# --- subprocess cases ------------------------------------------------------------------------


def start_cli(
    cmd: list[str], env: dict[str, str], tmp_path: Path, *extra: str, **popen: Any
) -> tuple[subprocess.Popen[str], Path, Path]:
    log, reg = tmp_path / "run.mcap", tmp_path / "ao.reg"
    proc = subprocess.Popen(
        [
            *cmd,
            "run",
            "--period",
            "0.05",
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
        **popen,
    )
    assert proc.stdout is not None
    assert "SIMULATED TANK" in proc.stdout.readline()
    assert "level" in proc.stdout.readline()  # the loop runs (~1 s in)
    return proc, log, reg


def stopped_event(log: Path) -> dict[str, Any]:
    last = read_validated(log)["/tank/event"][-1]
    assert last["kind"] == "mode" and last["details"]["new"] == "STOPPED"
    return last


def signal_case(tmp_path: Path, cmd: list[str], env: dict[str, str], how: str) -> Observed:
    supervised = how != "sigint-unsupervised"
    proc, log, reg = start_cli(
        cmd,
        env,
        tmp_path,
        *(() if supervised else ("--no-supervisor",)),
        start_new_session=True,  # its own process group, like a terminal's foreground job
    )
    before = read_register(reg)
    assert before.writer_name == "loop" and before.u_v > 0.0  # filling: the pump runs
    if how == "ctrl-c":
        os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the whole group
    elif how == "sigterm":
        proc.send_signal(signal.SIGTERM)  # to the supervisor only: it forwards
    elif how == "sighup":
        os.killpg(proc.pid, signal.SIGHUP)  # the terminal went away: the whole group
    else:
        proc.send_signal(signal.SIGINT)  # the bare loop process
    sent_ns = time.monotonic_ns()
    out, err = proc.communicate(timeout=30)
    after = read_register(reg)
    last = stopped_event(log)
    assert "Traceback" not in err
    assert after.writer_name == "loop"  # the loop's own exit path wrote the 0 V
    return Observed(
        exit_code=proc.returncode,
        mode="STOPPED",
        detect_s=0.0,
        zero_s=(after.t_ns - sent_ns) / 1e9 if after.u_v == 0.0 else None,
        onset_s=None,
        event=last["message"],
        extra={"stdout": out, "after": after},
    )


def hung_loop_case(tmp_path: Path, cmd: list[str], env: dict[str, str]) -> Observed:
    """The read never returns from t = 2 s (a hung driver): the process lives, its exit path
    never runs, the pump would hold its voltage. The supervisor's watchdog sees no cycle
    for 2 s, kills the loop process and drives 0 V."""
    proc, log, reg = start_cli(cmd, env, tmp_path, "--fault", "hang@2")
    _, err = proc.communicate(timeout=60)
    after = read_register(reg)
    assert after.writer_name == "supervisor" and after.u_v == 0.0
    topics = read_validated(log)
    samples = topics["/tank/sample"]
    assert samples[-1]["t_s"] < 2.0  # nothing after the hang
    note, last = topics["/tank/event"][-2:]
    assert note["details"]["source"] == "supervisor" and last["details"]["new"] == "STOPPED"
    # How long the supervisor saw no cycle: the stall limit (2 s) plus up to a poll interval.
    stalled_s = float(note["message"].split("no cycle for ")[1].split(" s")[0])
    return Observed(
        exit_code=proc.returncode,
        mode="STOPPED",
        detect_s=None,
        zero_s=None,
        onset_s=2.0,
        event=note["message"],
        extra={"stderr": err, "stalled_s": stalled_s, "samples": len(samples)},
    )


def hang_at_start_case(tmp_path: Path, cmd: list[str], env: dict[str, str]) -> Observed:
    """``--fault hang@0``: the very first read never returns. The watchdog is armed when
    the loop starts (before its first beat), so this is killed like any hung loop."""
    log, reg = tmp_path / "run.mcap", tmp_path / "ao.reg"
    args = ["--no-console", "--log", str(log), "--sim-ao", str(reg), "--fault", "hang@0"]
    out = subprocess.run(
        [*cmd, "run", "--setpoint", "40", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )
    after = read_register(reg)
    assert after.writer_name == "supervisor" and after.u_v == 0.0
    note = read_validated(log)["/tank/event"][-2]
    stalled_s = float(note["message"].split("no cycle for ")[1].split(" s")[0])
    return Observed(
        exit_code=out.returncode,
        mode="STOPPED",
        detect_s=None,
        zero_s=None,
        onset_s=0.0,
        event=note["message"],
        extra={"stderr": out.stderr, "stalled_s": stalled_s},
    )


def sigkill_case(tmp_path: Path, cmd: list[str], env: dict[str, str]) -> Observed:
    proc, log, reg = start_cli(cmd, env, tmp_path)
    assert proc.stdout is not None
    for _ in range(2):  # let it run ~3 s so the kill lands past a few chunk flushes
        assert "level" in proc.stdout.readline()
    loop = read_register(reg)
    # The pump is driven hard (the default gains do not saturate it: > 3 V, not 5 V).
    assert loop.writer_name == "loop" and loop.pid != proc.pid and loop.u_v > 3.0
    wall_kill_ns = time.time_ns()
    kill_ns = time.monotonic_ns()
    os.kill(loop.pid, signal.SIGKILL)
    _, err = proc.communicate(timeout=60)
    after = read_register(reg)
    assert after.writer_name == "supervisor" and after.u_v == 0.0 and after.t_ns > kill_ns

    # the raw file, as the loop left it: the standard non-seeking reader, every complete chunk
    raw = log.with_name(log.name + ".broken")
    raw_samples = []
    with open(raw, "rb") as f:
        try:
            for _, channel, msg in NonSeekingReader(f).iter_messages(log_time_order=False):
                if channel.topic == "/tank/sample":
                    raw_samples.append((msg.log_time, json.loads(msg.data)))
        except (EndOfFile, struct.error):
            pass  # the unfinished tail: the writer was killed
    assert raw_samples
    # loop writes = 1 (0 V at open) + one per cycle; the supervisor's store came after
    produced = after.writes - 2
    lost = produced - len(raw_samples)
    wall0_ns = raw_samples[0][0]  # log_time of k = 0 is the run's start on the wall clock
    # how old the newest sample on disk was at the kill (includes the period in progress)
    newest_age_s = (wall_kill_ns - wall0_ns) / 1e9 - raw_samples[-1][1]["t_s"]

    # the recovered file: finished, indexed, valid, with the supervisor's note at the end
    topics = read_validated(log)
    assert len(topics["/tank/sample"]) == len(raw_samples)
    note, last = topics["/tank/event"][-2:]
    assert note["details"]["source"] == "supervisor" and "SIGKILL" in note["message"]
    assert last["details"]["new"] == "STOPPED"
    return Observed(
        exit_code=proc.returncode,
        mode="STOPPED",
        detect_s=0.0,
        zero_s=(after.t_ns - kill_ns) / 1e9,
        onset_s=None,
        event=note["message"],
        extra={
            "stderr": err,
            "lost_samples": lost,
            "lost_s": lost * 0.05,  # samples' worth of time (period 0.05 s)
            "newest_age_s": newest_age_s,
            "produced": produced,
            "in_file": len(raw_samples),
            "zero_latency_us": note["details"]["zero_latency_us"],
        },
    )


def supervisor_kill_case(tmp_path: Path, cmd: list[str], env: dict[str, str]) -> Observed:
    """``kill -9`` of the supervisor alone: the loop sees it (PR_SET_PDEATHSIG, and its
    parent check), writes 0 V, logs why, finishes its log, removes the supervisor's
    heartbeat file and exits."""
    proc, log, reg = start_cli(cmd, env, tmp_path)
    loop = read_register(reg)
    assert loop.writer_name == "loop" and loop.pid != proc.pid and loop.u_v > 0.0
    kill_ns = time.monotonic_ns()
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)  # the supervisor is gone; its pipes stay open in the loop
    assert proc.stdout is not None
    out = proc.stdout.read()  # EOF: the loop process has ended too
    after = read_register(reg)
    assert after.writer_name == "loop" and after.u_v == 0.0 and after.t_ns > kill_ns
    last = stopped_event(log)
    assert not list(Path("/dev/shm").glob(f"tankctl-hb-{proc.pid}-*"))
    assert not list(Path(tempfile.gettempdir()).glob(f"tankctl-hb-{proc.pid}-*"))
    return Observed(
        exit_code=last["details"]["exit_code"],
        mode="STOPPED",
        detect_s=0.0,
        zero_s=(after.t_ns - kill_ns) / 1e9,
        onset_s=None,
        event=last["message"],
        extra={"stdout": out, "samples": len(read_validated(log)["/tank/sample"])},
    )


def flood_case(tmp_path: Path, cmd: list[str], env: dict[str, str]) -> Observed:
    """100,000 setpoint lines into the --commands FIFO of a run (issue 16, at 100 Hz: they
    were drained in one cycle, one event each: 81 ms cycles, TRIPPED). Now the reader
    takes a few KiB at a time, the inbox holds the reader when full, the loop applies a
    few a cycle: the writer is slowed down, the loop keeps its period."""
    import threading

    fifo, log = tmp_path / "ctl", tmp_path / "run.mcap"
    os.mkfifo(fifo)
    args = ["--no-console", "--commands", str(fifo), "--log", str(log)]
    proc = subprocess.Popen(
        # 20 Hz, not the 100 Hz: on a shared 2-core CI machine a 10 ms period misses
        # deadlines from load alone; the flood's cost per cycle is what is checked here.
        [*cmd, "run", "--period", "0.05", "--duration", "4", "--setpoint", "40", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    written = [0]

    def flood() -> None:
        lines = "".join(f"setpoint {30 + i % 20}\n" for i in range(100_000)).encode()
        try:
            with open(fifo, "wb") as f:  # waits for tankctl to open its end
                for i in range(0, len(lines), 4096):
                    f.write(lines[i : i + 4096])
                    written[0] = i
        except BrokenPipeError:
            pass  # the run ended with lines still unread: the reader was throttled

    writer = threading.Thread(target=flood, daemon=True)
    writer.start()
    _, err = proc.communicate(timeout=120)
    writer.join(timeout=10)
    topics = read_validated(log)
    events = topics["/tank/event"]
    flood_events = [e for e in events if "command flood" in e["message"]]
    return Observed(
        exit_code=proc.returncode,
        mode=str(topics["/tank/sample"][-1]["mode"]),
        detect_s=None,
        zero_s=None,
        onset_s=None,
        event=flood_events[0]["message"] if flood_events else "",
        extra={
            "events": len(events),
            "bytes_written": written[0],
            "stderr": err,
            "max_cycle_us": max(s["cycle_us"] for s in topics["/tank/sample"]),
            "trips": sum(e["details"].get("new") == "TRIPPED" for e in events),
        },
    )


def disk_full_cli_case(tmp_path: Path, cmd: list[str], env: dict[str, str]) -> Observed:
    """A real 64 KiB file system (a tmpfs) for the log: the header, schemas, metadata and
    config attachment (~17 KiB) fit, the run's chunks soon do not (ENOSPC in the writer
    process)."""
    from small_fs import small_fs

    reg = tmp_path / "ao.reg"
    limit = 64 * 1024
    with small_fs(tmp_path, "64k") as fs:
        log = fs / "run.mcap"
        out = subprocess.run(
            [
                *cmd,
                "run",
                "--speed",
                "10",
                "--duration",
                "600",
                "--setpoint",
                "40",
                "--no-console",
                "--log",
                str(log),
                "--sim-ao",
                str(reg),
            ],
            capture_output=True,
            text=True,
            env=env,
            timeout=60,
        )
        return _disk_full_observed(out, log, reg, limit)


def _disk_full_observed(
    out: subprocess.CompletedProcess[str], log: Path, reg: Path, limit: int
) -> Observed:
    after = read_register(reg)
    assert after.writer_name == "loop" and after.u_v == 0.0
    assert "Traceback" not in out.stderr
    data = read_run(log)  # what reached the disk is readable up to its last complete chunk
    assert not data.complete and len(data) > 0 and os.path.getsize(log) <= limit
    return Observed(
        exit_code=out.returncode,
        mode="STOPPED",
        detect_s=None,
        zero_s=None,
        onset_s=None,
        event=next(line for line in out.stdout.splitlines() if line.startswith("run ended")),
        extra={"samples_on_disk": len(data), "t_last_s": float(data.samples["t_s"][-1])},
    )


# --- the matrix ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    name: str
    mode: str
    exit_code: int
    event: str
    """A substring of the fault's event message."""
    run: Callable[..., Observed]


def _lock(**kw: Any) -> Callable[..., Observed]:
    return lambda tmp_path, cmd, env: lockstep(tmp_path, **kw)


CASES = [
    Case(
        "open wire",
        "TRIPPED",
        EXIT_FAULT,
        "below 3.6 mA (open loop?) for 0.5 s",
        _lock(faults=fault("open_wire", 100.0), onset_s=100.0, detect=message("sensor fault")),
    ),
    Case(
        "over-range",
        "TRIPPED",
        EXIT_FAULT,
        "above 21 mA (short or over-range?) for 0.5 s",
        _lock(faults=fault("over_range", 100.0), onset_s=100.0, detect=message("sensor fault")),
    ),
    Case(
        "stuck value",
        "TRIPPED",
        EXIT_FAULT,
        "sensor stuck at",
        _lock(
            faults=fault("stuck", 100.0),
            rig=_rig(stuck_s=5.0),
            onset_s=100.0,
            detect=cause("stuck"),
        ),
    ),
    Case(
        "NaN reading",
        "TRIPPED",
        EXIT_FAULT,
        "sensor reading is not a number",
        _lock(faults=fault("nan", 100.0), onset_s=100.0, detect=cause("nan")),
    ),
    Case(
        "read error (status)",
        "STOPPED",
        EXIT_FAULT,
        "read error: simulated read error",
        _lock(faults=fault("read_error", 100.0), onset_s=100.0, detect=message("read error")),
    ),
    Case(
        "read exception",
        "STOPPED",
        EXIT_FAULT,
        "fault: DAQ read failed",
        _lock(raise_read_at_s=100.0, onset_s=100.0, detect=message("DAQ read failed")),
    ),
    Case(
        "write exception",
        "STOPPED",
        EXIT_FAULT,
        "fault: simulated write error",
        _lock(
            faults=fault("write_error", 100.0),
            onset_s=100.0,
            detect=message("simulated write error"),
        ),
    ),
    Case(
        "pump failure",
        "TRIPPED",
        EXIT_FAULT,
        "but the level fell",
        _lock(
            faults=fault("pump_failure", 300.0),
            duration_s=450.0,
            onset_s=300.0,
            detect=cause("no_response"),
        ),
    ),
    Case(
        "overrun storm",
        "TRIPPED",
        EXIT_FAULT,
        "consecutive missed deadlines",
        _lock(
            faults=fault("slow_read", 100.0, value=0.25),
            onset_s=100.0,
            detect=message("consecutive missed deadlines"),
        ),
    ),
    Case(
        "exception in the law",
        "TRIPPED",
        EXIT_FAULT,
        "control law failed: simulated law exception",
        _lock(faults=fault("law_error", 100.0), onset_s=100.0, detect=message("control law")),
    ),
    Case(
        "HH level (disturbance +55 %)",
        "TRIPPED",
        EXIT_FAULT,
        "HH level",
        _lock(
            faults=fault("disturbance", 100.0, 60.0, 55.0),
            onset_s=100.0,
            detect=lambda e: e["details"].get("alarm") == "HH",
        ),
    ),
    Case(
        "spike shorter than the persistence",
        "AUTO",
        EXIT_OK,
        "above 21 mA",
        _lock(
            faults=fault("spike", 100.0, 0.2, 4.0),
            onset_s=100.0,
            detect=cause("ne43_high"),
        ),
    ),
    Case(
        "log disk full (ENOSPC seam)",
        "STOPPED",
        EXIT_FAULT,
        "cannot write the log: No space left on device",
        _lock(
            duration_s=1500.0,
            disk_limit_bytes=64 * 1024,
            detect=message("No space left"),
        ),
    ),
    Case(
        "log disk full (CLI, a 64 KiB file system)",
        "STOPPED",
        EXIT_FAULT,
        "cannot write the log: No space left on device",
        disk_full_cli_case,
    ),
    Case(
        "command flood (100,000 lines into the FIFO)",
        "AUTO",
        EXIT_OK,
        "command flood: more than",
        flood_case,
    ),
    Case(
        "SIGINT (Ctrl-C to the process group)",
        "STOPPED",
        EXIT_INTERRUPTED,
        "STOPPED: interrupted (Ctrl-C); output 0 V",
        lambda tmp_path, cmd, env: signal_case(tmp_path, cmd, env, "ctrl-c"),
    ),
    Case(
        "SIGINT (unsupervised loop process)",
        "STOPPED",
        EXIT_INTERRUPTED,
        "STOPPED: interrupted (Ctrl-C); output 0 V",
        lambda tmp_path, cmd, env: signal_case(tmp_path, cmd, env, "sigint-unsupervised"),
    ),
    Case(
        "SIGTERM (to the supervisor, forwarded)",
        "STOPPED",
        EXIT_INTERRUPTED,
        "STOPPED: terminated (SIGTERM); output 0 V",
        lambda tmp_path, cmd, env: signal_case(tmp_path, cmd, env, "sigterm"),
    ),
    Case(
        "SIGHUP (terminal closed, the process group)",
        "STOPPED",
        EXIT_INTERRUPTED,
        "STOPPED: terminated (hang-up (SIGHUP)); output 0 V",
        lambda tmp_path, cmd, env: signal_case(tmp_path, cmd, env, "sighup"),
    ),
    Case(
        "hung loop (a read that never returns)",
        "STOPPED",
        EXIT_FAULT,
        "stopped cycling (no cycle for 2.",
        hung_loop_case,
    ),
    Case(
        "hung loop at its first read (hang@0)",
        "STOPPED",
        EXIT_FAULT,
        "stopped cycling (no cycle for 2.",
        hang_at_start_case,
    ),
    Case(
        "SIGKILL of the supervisor alone",
        "STOPPED",
        EXIT_FAULT,
        "STOPPED: the supervisor (pid",
        supervisor_kill_case,
    ),
    Case(
        "SIGKILL of the loop process",
        "STOPPED",
        EXIT_FAULT,
        "was killed by SIGKILL; supervisor: virtual output register at 0 V",
        sigkill_case,
    ),
]


def _report(case: Case, seen: Observed) -> None:
    path = os.environ.get("TANKCTL_MATRIX_REPORT")
    if not path:
        return
    row = {
        "case": case.name,
        "mode": seen.mode,
        "exit": seen.exit_code,
        "event": seen.event,
        "onset_s": seen.onset_s,
        "detect_s": seen.detect_s,
        "to_zero_s": seen.to_zero_s,
        **{k: v for k, v in seen.extra.items() if isinstance(v, int | float | str)},
    }
    with open(path, "a") as f:
        f.write(json.dumps(row) + "\n")


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_fault_matrix(
    case: Case, tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    seen = case.run(tmp_path, tankctl_cmd, subprocess_env)
    _report(case, seen)
    assert seen.exit_code == case.exit_code, seen
    assert seen.mode == case.mode, seen
    assert case.event in seen.event, seen.event
    if "probe" in seen.extra:  # lock-step: every write timed on the virtual clock
        assert seen.detect_s is not None
        if case.mode == "AUTO":  # rode through: never stopped, never at 0 V for it
            held = [u for t, _, u in seen.extra["probe"].writes if 100.0 <= t < 100.2]
            assert held and all(u > 0.0 for u in held)
            return
        assert seen.to_zero_s is not None and seen.to_zero_s <= PERIOD_S + 1e-9, seen
        assert all(u == 0.0 for u in seen.writes_after)  # and it stays at 0 V
        assert seen.extra["probe"].inner.u_v == 0.0
    elif "stalled_s" in seen.extra:  # hung: killed after the stall limit, not before
        assert 2.0 <= seen.extra["stalled_s"] < 30.0, seen.extra  # never before the limit
        assert "supervisor: virtual output register at 0 V" in seen.extra["stderr"]
    elif case.run is flood_case:  # summarised, not one event a line; the loop kept going
        assert seen.extra["trips"] == 0 and seen.extra["events"] < 200, seen.extra
        assert seen.extra["bytes_written"] < 1_000_000  # the writer was held back
    elif case.run is supervisor_kill_case:  # 0 V from the loop itself, within a second
        assert seen.to_zero_s is not None and seen.to_zero_s < 1.0, seen
        assert "run ended: the supervisor (pid" in seen.extra["stdout"]
    elif "lost_s" in seen.extra:  # SIGKILL: the supervisor's 0 V and the log's loss
        assert 0 <= seen.extra["lost_s"] <= 1.0, seen.extra  # docs/log-format.md: <= 1 s lost
        assert "tankctl run: the loop process" in seen.extra["stderr"]


# --- bad input: one clear line, exit 2, nothing opened ---------------------------------------

BAD_FILES = {
    "rig": ("hardware:\n  plant: [fopdt\n", "--rig"),
    "gains-unknown": ("ntsmc: {h1: 1.0, h9: 2.0}\n", "--gains"),
    "gains-nan": ("ntsmc: {h1: .nan}\n", "--gains"),
    "gains-inf": ("ntsmc: {k: .inf}\n", "--gains"),
    "run-type": ("period_s: fast\n", "--config"),
    "run-zero": ("period_s: 0\n", "--config"),
    "run-law": ("controller: lqr\n", "--config"),
    "profile-above-h": ("duration_s: 10\nsetpoints: [{t_s: 0, pct: 85}]\n", "--profile"),
    "not-a-register": ("just text\n", "--sim-ao"),
    # issue 16: bounded inputs (each was a traceback, or a fault after the rig opened)
    "alias-bomb": (
        "provenance:\n  a: &a [x, x, x, x, x, x, x, x, x]\n"
        + "".join(
            f"  {n}: &{n} [{', '.join(['*' + p] * 9)}]\n"
            for p, n in zip("abcde", "bcdef", strict=True)
        ),
        "--gains",
    ),
    "unhashable-key": ("? [a, b]\n: 1\n", "--gains"),
    "huge-int": (f"period_s: 1{'0' * 400}\n", "--config"),
    "predictor-dead-time": (
        "predictor: {gain: 0.64, tau_s: 35.0, dead_time_s: 1.0e+12}\n",
        "--predictor-model",
    ),
    "status-interval": ("status_interval_s: 1.0e+300\n", "--config"),
    "rig-dead-time": ("hardware:\n  plant: {model: fopdt, dead_time_s: 1.0e+9}\n", "--rig"),
    "tiny-period": ("period_s: 1.0e-300\n", "--config"),
    "empty-rig": ("", "--rig"),
    "empty-config": ("# nothing but a comment\n", "--config"),
    "many-setpoints": (
        "duration_s: 10\nsetpoints:\n" + "  - {t_s: 0, pct: 40}\n" * 10_001,
        "--profile",
    ),
    "deep": ("provenance: " + "[" * 100 + "]" * 100 + "\n", "--gains"),
}
LONG = "x" * 300

BAD_INPUT = [
    ("malformed YAML", ["@rig"], "line 3: invalid YAML"),
    ("unknown key", ["@gains-unknown"], "ntsmc.h9: unknown key"),
    ("wrong type", ["@run-type"], "period_s: expected a finite number"),
    ("NaN gain", ["@gains-nan"], "ntsmc.h1: expected a finite number, got nan"),
    ("inf gain", ["@gains-inf"], "ntsmc.k: expected a finite number, got inf"),
    ("negative period", ["--period", "-0.1"], "--period: expected a finite number >= 0.001"),
    ("zero period (flag)", ["--period", "0"], "--period: expected a finite number >= 0.001"),
    ("zero period (run config)", ["@run-zero"], "period_s: expected a finite number >= 0.001"),
    ("NaN period", ["--period", "nan"], "--period: expected a finite number"),
    ("setpoint above 100 %", ["--setpoint", "120"], "--setpoint: expected a finite number"),
    ("negative setpoint", ["--setpoint", "-5"], "--setpoint: expected a finite number"),
    ("setpoint above H", ["--setpoint", "85"], "above the H alarm of rig 'sim' (80 %)"),
    ("profile setpoint above H", ["@profile-above-h"], "above the H alarm"),
    (
        "unknown controller (flag)",
        ["--controller", "lqr"],
        "--controller: unknown controller 'lqr'",
    ),
    ("unknown controller (file)", ["@run-law"], "controller: expected one of"),
    ("missing rig file", ["--rig", "missing.yaml"], "missing.yaml: rig file not found"),
    ("unknown rig name", ["--rig", "nope"], "no rig named 'nope'"),
    ("bad fault value", ["--fault", "slow_read@5=-1"], "seconds per read) must be >= 0"),
    ("fault without a value", ["--fault", "nan@5=2"], "fault nan takes no value"),
    ("unknown fault", ["--fault", "gremlin@5"], "unknown kind 'gremlin'"),
    ("not an output register", ["@not-a-register"], "exists and is not an output register"),
    ("YAML alias bomb", ["@alias-bomb"], "YAML aliases (*a) are not allowed"),
    ("unhashable YAML key", ["@unhashable-key"], "a key must be a plain value"),
    ("400-digit integer", ["@huge-int"], "period_s: expected a finite number"),
    (
        "predictor dead time 1e12",
        ["--predictor", "smith", "@predictor-dead-time"],
        "predictor.dead_time_s: expected a finite number >= 0.0 and <= 3600",
    ),
    (
        "status interval 1e300",
        ["@status-interval"],
        "status_interval_s: expected a finite number > 0.0 and <= 60",
    ),
    (
        "rig dead time 1e9",
        ["@rig-dead-time"],
        "plant.dead_time_s: expected a finite number >= 0.0 and <= 3600",
    ),
    ("period 1e-300 (run config)", ["@tiny-period"], "period_s: expected a finite number >= 0.001"),
    ("period 1e-9 (flag)", ["--period", "1e-9"], "--period: expected a finite number >= 0.001"),
    ("empty rig file", ["@empty-rig"], "the file is empty"),
    ("empty run config", ["@empty-config"], "the file is empty"),
    ("profile with 10,001 setpoints", ["@many-setpoints"], "setpoints: at most 10000 items"),
    ("YAML nested 100 deep", ["@deep"], "nested more than 32 levels deep"),
    ("duration 1e308", ["--duration", "1e308"], "--duration: expected a finite number >= 0"),
    ("negative seed", ["--seed", "-1"], "--seed: expected an integer 0..2^63-1"),
    ("speed 1e-300", ["--speed", "1e-300"], "--speed: speed must be between 0.01 and 10000"),
    ("speed 1e308", ["--speed", "1e308"], "--speed: speed must be between 0.01 and 10000"),
    ("over-range 1e308 mA", ["--fault", "over_range@1=1e308"], "must be <= 100"),
    ("fault at t = 1e300", ["--fault", "nan@1e300"], "t_s: expected a finite number >= 0.0"),
    ("long path: --log", ["--log", f"/tmp/{LONG}/a.mcap"], "--log: a path component is 300"),
    ("long path: --rig", ["--rig", f"/tmp/{LONG}.yaml"], "--rig: a path component is 305"),
    ("long path: --gains", ["--gains", LONG], "--gains: a path component is 300"),
    ("long path: --sim-ao", ["--sim-ao", f"/tmp/{LONG}"], "--sim-ao: a path component is 300"),
    ("--foxglove with a Unicode digit", ["--foxglove", "²"], "--foxglove ²: expected [HOST:]PORT"),
    ("--setpoint in Arabic-Indic digits", ["--setpoint", "٣٠"], "expected a number in ASCII"),
    ("--rig ''", ["--rig", ""], "--rig: empty value"),
    ("--log -", ["--log", "-"], "--log -: the log is an MCAP file"),
    ("--log DIR", ["--log", "/"], "--log /: is a directory"),
]


@pytest.mark.parametrize(
    ("args", "text"), [c[1:] for c in BAD_INPUT], ids=[c[0] for c in BAD_INPUT]
)
@pytest.mark.parametrize("supervised", [True, False], ids=["supervised", "no-supervisor"])
def test_bad_input_is_one_line_exit_2_and_nothing_is_opened(
    args: list[str],
    text: str,
    supervised: bool,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    from tankctl.cli import main as cli

    opened: list[str] = []
    monkeypatch.setattr(SimRig, "open", lambda self: opened.append("open"))

    def no_child(*a: Any, **k: Any) -> None:
        raise AssertionError("a child process was started")

    monkeypatch.setattr(subprocess, "Popen", no_child)
    argv = []
    for arg in args:
        if arg.startswith("@"):
            content, flag = BAD_FILES[arg[1:]]
            path = tmp_path / f"{arg[1:]}.yaml"
            path.write_text(content)
            argv += [flag, str(path)]
        else:
            argv.append(arg)
    if "" in argv:  # an empty --rig must not fall back to $TANKCTL_RIG (the hardware)
        monkeypatch.setenv("TANKCTL_RIG", "lab-tank")
    log = tmp_path / "never.mcap"
    base = ["run", "--speed", "max", "--duration", "10", "--no-console", "--log", str(log)]
    if "--setpoint" not in argv and "--profile" not in argv:
        base += ["--setpoint", "40"]
    base += [] if supervised else ["--no-supervisor"]
    try:
        code = cli.main([*base, *argv])
    except SystemExit as exc:  # argparse's own errors (choices)
        code = int(exc.code or 0)
    err = capsys.readouterr().err
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1, err
    assert text in err and "Traceback" not in err
    assert not opened and not log.exists()
