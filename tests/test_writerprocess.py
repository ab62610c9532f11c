"""The log written by a separate process (tankctl.log.writerprocess): the same file as the
in-process writer, everything stored reaches it when the loop is killed, and a writer
that fails or dies stops the loop."""

from __future__ import annotations

import io
import os
import signal
from pathlib import Path
from typing import Any

import pytest
from mcap_check import read_validated

from tankctl.core.errors import LogError
from tankctl.log.recover import recover_in_place
from tankctl.log.schema import SAMPLE_FIELDS, SAMPLE_INDEX
from tankctl.log.writer import RunLog
from tankctl.log.writerlock import wait_for_writer
from tankctl.log.writerprocess import RingPublisher

PERIOD_NS = 10_000_000


def sample(k: int) -> tuple[Any, ...]:
    row: dict[str, Any] = dict.fromkeys(SAMPLE_FIELDS, 1.0)
    row.update(t_s=k * 0.01, k=k, mode="AUTO", controller="smc", status="OK")
    row["level_pct"] = float("nan")  # a missing reading: left out of the message
    return tuple(row[name] for name in SAMPLE_FIELDS)


def publisher(log: RunLog, capacity: int = 4096) -> RingPublisher:
    return RingPublisher(
        log, wall0_ns=1_000_000_000, period_ns=PERIOD_NS, capacity=capacity, interval_s=0.005
    )


def test_the_writer_process_writes_the_same_log(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    log = RunLog(path, library="test")
    log.metadata("run", {"controller": "smc"})
    pub = publisher(log)
    assert pub.pid != os.getpid()
    pub.event(0.0, "run", "loop started")
    for k in range(500):
        pub.sample(sample(k))
        if k == 250:
            pub.event(k * 0.01, "setpoint", "setpoint 40 → 50 %", {"old": 40.0, "new": 50.0})
    pub.close()
    assert pub.failed is None and pub.samples_written == 500
    topics = read_validated(path)
    samples = topics["/tank/sample"]
    assert [s["k"] for s in samples] == list(range(500))
    assert "level_pct" not in samples[0] and samples[0]["mode"] == "AUTO"
    assert [e["message"] for e in topics["/tank/event"]] == ["loop started", "setpoint 40 → 50 %"]
    assert topics["/tank/stats"][-1]["samples"] > 0  # computed in the writer process
    # the event sits after sample 250 in the file's own order (log time)
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        order = [
            (m.log_time, ch.topic)
            for _, ch, m in make_reader(f).iter_messages(log_time_order=False)
        ]
    topics_in_order = [t for _, t in order if t != "/tank/stats"]
    assert topics_in_order.index("/tank/event", 1) == 1 + 251  # first event, 251 samples
    # the loop process learns the stats through the header
    assert pub.latest_stats is not None and pub.latest_stats.samples > 0


def test_after_a_sigkill_of_the_loop_every_stored_sample_reaches_the_file(
    tmp_path: Path,
) -> None:
    path = tmp_path / "run.mcap"
    pid = os.fork()
    if pid == 0:  # the loop process: store 300 samples, then die without an exit path
        try:
            pub = publisher(RunLog(path, library="test"))
            for k in range(300):
                pub.sample(sample(k))
            os.kill(os.getpid(), signal.SIGKILL)
        finally:
            os._exit(3)
    _, status = os.waitpid(pid, 0)
    assert os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL
    assert wait_for_writer(path, 30.0)  # the orphaned writer drained, flushed, exited
    report, _ = recover_in_place(path, [])
    assert report.samples == 300
    assert [s["k"] for s in read_validated(path)["/tank/sample"]] == list(range(300))


def _wait_dead(pid: int) -> None:
    """Until pid has exited, without reaping it (the publisher's waitpid does that)."""
    os.waitid(os.P_PID, pid, os.WEXITED | os.WNOWAIT)


def test_a_killed_writer_stops_the_loop_and_the_log_says_why(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    pub = publisher(RunLog(path, library="test"))
    for k in range(50):
        pub.sample(sample(k))
    os.kill(pub.pid, signal.SIGKILL)
    _wait_dead(pub.pid)
    failures = [pub.failed for _ in range(pub.check_every)]
    assert failures[-1] is not None and "killed by SIGKILL" in failures[-1]
    assert "must not run without a log" in failures[-1]
    pub.event(0.5, "mode", "STOPPED: the log writer died; output 0 V")  # the exit path's
    with pytest.raises(LogError, match="SIGKILL"):
        pub.close()
    events = read_validated(path)["/tank/event"]  # finished by the loop's exit path
    assert "killed by SIGKILL" in events[-2]["message"]
    assert events[-1]["message"].startswith("STOPPED")


def test_a_writer_that_cannot_write_stops_the_loop(tmp_path: Path) -> None:
    """A real full file system (a 32 KiB tmpfs): the header fits, the samples do not."""
    from small_fs import small_fs

    with small_fs(tmp_path, "32k") as fs:
        pub = publisher(RunLog(fs / "run.mcap", library="test"))
        for k in range(3000):  # ~1 MB of JSON: more than 32 KiB even compressed
            pub.sample(sample(k))
        with pytest.raises(LogError, match="No space left on device"):
            pub.close()
        assert pub.failed is not None and pub.failed.endswith("the log: No space left on device")


def test_a_log_on_a_stream_is_not_handed_to_a_process(tmp_path: Path) -> None:
    log = RunLog(tmp_path / "run.mcap", library="test", stream=io.BytesIO())
    with pytest.raises(LogError, match="a log on a stream cannot be handed to a process"):
        publisher(log)


def test_a_full_ring_drops_and_counts(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    pub = publisher(RunLog(path, library="test"), capacity=16)
    os.kill(pub.pid, signal.SIGSTOP)  # the writer stalls: the ring fills
    try:
        for k in range(40):
            pub.sample(sample(k))
        assert pub.dropped == 24
    finally:
        os.kill(pub.pid, signal.SIGCONT)
    pub.close()
    topics = read_validated(path)
    assert [s["k"] for s in topics["/tank/sample"]] == list(range(16))
    assert [e["kind"] for e in topics["/tank/event"]] == ["dropped"]
    assert topics["/tank/stats"][-1]["dropped"] == 24
    assert SAMPLE_INDEX["k"] == 1


def test_tankctl_run_killed_with_sigkill_loses_at_most_one_cycle(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    """The supervised run: the loop process is killed; the writer process drains the
    rings, the supervisor drives 0 V and finishes the log. Every cycle the loop wrote
    to the pump is in the log but the one in progress (the register counts the writes)."""
    import json
    import subprocess

    from tankctl.hal.sim.register import read_register

    log, reg = tmp_path / "run.mcap", tmp_path / "ao.reg"
    proc = subprocess.Popen(
        [*tankctl_cmd, "run", "--period", "0.01", "--setpoint", "40", "--no-console",
         "--log", str(log), "--sim-ao", str(reg)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**subprocess_env, "PYTHONUNBUFFERED": "1"},
    )  # fmt: skip
    assert proc.stdout is not None
    proc.stdout.readline()  # the header line
    assert "level" in proc.stdout.readline()  # a status line, from the writer process
    loop = read_register(reg)
    assert loop.writer_name == "loop" and loop.pid != proc.pid
    os.kill(loop.pid, signal.SIGKILL)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, err
    after = read_register(reg)
    assert after.writer_name == "supervisor" and after.u_v == 0.0
    topics = read_validated(log)
    samples = topics["/tank/sample"]
    produced = after.writes - 2  # minus the 0 V at open and the supervisor's store
    assert produced - 1 <= len(samples) <= produced
    ks = [s["k"] for s in samples]
    assert ks == sorted(set(ks))  # in order, none twice (gaps are missed deadlines)
    note, last = topics["/tank/event"][-2:]
    assert note["details"]["source"] == "supervisor" and "SIGKILL" in note["message"]
    assert last["details"]["new"] == "STOPPED"
    assert json.loads(json.dumps(topics["/tank/stats"][-1]))["dropped"] == 0


class Recorder:
    """A WriterView (it runs in the writer process): input bytes become setpoint commands,
    each drain's newest sample and operator state go to a file the test reads back."""

    def __init__(self, keys: Path, out: Path) -> None:
        self.keys, self.out = keys, out
        self.fd = -1

    def begin(self, commands: Any) -> int | None:
        self.commands = commands
        self.fd = os.open(self.keys, os.O_RDONLY)
        return self.fd

    def on_input(self) -> bool:
        from tankctl.runtime.loop import Command

        data = os.read(self.fd, 64)
        if not data:
            return False
        return bool(self.commands.put(Command("setpoint", float(data), "console")))

    def drained(self, d: Any) -> None:
        with self.out.open("a") as f:
            k = d.samples[-1][SAMPLE_INDEX["k"]] if d.samples else None
            f.write(f"{k} {d.setpoint_pct} {d.manual_u_v} {','.join(d.alarms)} {len(d.events)}\n")

    def end(self) -> None:
        with self.out.open("a") as f:
            f.write("end\n")


def test_what_runs_beside_the_writer_gets_input_the_drains_and_the_operator_state(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The view travels pickled to the writer process (a fresh interpreter, which imports
    this module to rebuild it) and runs there: its input becomes commands in the ring."""
    from tankctl.runtime.commandring import RingCommands
    from tankctl.runtime.loop import Command

    monkeypatch.setenv("PYTHONPATH", str(Path(__file__).parent))
    path, out = tmp_path / "run.mcap", tmp_path / "beside.txt"
    keys = tmp_path / "keys"
    keys.write_bytes(b"45")  # the operator's input, there when the view starts
    pub = RingPublisher(
        RunLog(path, library="test"),
        wall0_ns=1_000_000_000,
        period_ns=PERIOD_NS,
        capacity=64,
        interval_s=0.005,
        start_writer=False,
    )
    pub.share(42.0, 1.5, ["L", "LL"])  # before the start: the first drain already has it
    pub.spawn(Recorder(keys, out))
    pub.event(0.0, "run", "loop started")
    for k in range(20):
        pub.sample(sample(k))
    pub.close()
    lines = out.read_text().splitlines()
    assert lines[-1] == "end"  # after the file was finished
    with_samples = [line.split() for line in lines[:-1] if not line.startswith("None")]
    assert with_samples[-1][:4] == ["19", "42.0", "1.5", "L,LL"]
    assert sum(int(line.split()[-1]) for line in lines[:-1]) == 1  # the one event, once
    assert RingCommands(pub.rings).drain() == [Command("setpoint", 45.0, "console")]
    assert [s["k"] for s in read_validated(path)["/tank/sample"]] == list(range(20))


def test_a_writer_process_without_a_log_runs_what_is_beside_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """No log file (a run with logging off): the writer process still drains the rings and
    runs the view beside them; nothing is written, nothing is lost."""
    monkeypatch.setenv("PYTHONPATH", str(Path(__file__).parent))
    keys, out = tmp_path / "keys", tmp_path / "beside.txt"
    keys.write_bytes(b"")
    pub = RingPublisher(
        None, wall0_ns=0, period_ns=PERIOD_NS, capacity=64, interval_s=0.005, start_writer=False
    )
    pub.spawn(Recorder(keys, out))
    for k in range(30):
        pub.sample(sample(k))
    pub.close()
    lines = out.read_text().splitlines()
    assert lines[-1] == "end"
    assert [line.split()[0] for line in lines[:-1] if not line.startswith("None")][-1] == "29"
    assert pub.rings.get("sample_r") == 30 and pub.lost == 0
    assert not list(tmp_path.glob("*.mcap"))
