"""Crash-safe log: what a killed writer leaves is readable, and ``tankctl log recover``
turns it into a finished, indexed file (docs/log-format.md)."""

from __future__ import annotations

import json
import struct
import subprocess
from pathlib import Path
from typing import Any

import pytest
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader, SeekingReader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap_check import attachments, metadata, read_validated

from tankctl.core.errors import UsageError
from tankctl.laws.base import NO_TERMS
from tankctl.log import writer as writer_module
from tankctl.log.read import read_run
from tankctl.log.recover import Note, RecoverError, Salvage, recover, salvage
from tankctl.log.writer import Publisher, RunLog
from tankctl.runtime.assembly import build_runtime
from tankctl.runtime.clock import VirtualClock
from tankctl.runtime.lockstep import sim_plan


@pytest.fixture(scope="module")
def finished_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A lock-step run of 1000 s: 10001 samples in 6 chunks (1 MiB chunks, and one flush
    per 4096-sample batch)."""
    plan = sim_plan(setpoint_pct=40.0, duration_s=1000.0)
    plan.log_path = tmp_path_factory.mktemp("log") / "run.mcap"
    runtime, _ = build_runtime(plan, clock=VirtualClock())
    assert runtime.run().exit_code == 0
    return plan.log_path


def chunks(path: Path) -> list[tuple[int, int]]:
    """(end offset, samples in this and all earlier chunks) per chunk, from the chunk
    records themselves (mcap's own stream reader, not tankctl's)."""
    with open(path, "rb") as f:
        summary = SeekingReader(f).get_summary()
        assert summary is not None
        sample_id = next(c.id for c in summary.channels.values() if c.topic == "/tank/sample")
        f.seek(0)
        out, total = [], 0
        for record in StreamReader(f, emit_chunks=True).records:
            if isinstance(record, Chunk):
                total += sum(
                    isinstance(r, Message) and r.channel_id == sample_id
                    for r in breakup_chunk(record)
                )
                out.append((f.tell(), total))
    return out


def chunk_ends(path: Path) -> list[int]:
    return [end for end, _ in chunks(path)]


def sample_ks(path: Path) -> list[int]:
    """Through the seeking reader and the summary: only a finished file reads like this."""
    with open(path, "rb") as f:
        reader = SeekingReader(f)
        assert reader.get_summary() is not None
        return [json.loads(m.data)["k"] for _, _, m in reader.iter_messages(["/tank/sample"])]


def messages(path: Path) -> list[tuple[str, int, bytes]]:
    with open(path, "rb") as f:
        return [(c.topic, m.log_time, m.data) for _, c, m in SeekingReader(f).iter_messages()]


def test_every_truncation_recovers_the_complete_chunks_before_it(
    finished_log: Path, tmp_path: Path
) -> None:
    data = finished_log.read_bytes()
    table = chunks(finished_log)
    ends = [end for end, _ in table]
    assert len(ends) >= 3
    cuts = sorted({8, 100, 2000, *(e - 1 for e in ends), *ends, *(e + 7 for e in ends)})
    cuts += list(range(ends[0] + 50, ends[1], (ends[1] - ends[0]) // 4))
    previous = 0
    for cut in sorted(cuts):
        broken = tmp_path / f"cut{cut}.mcap"
        broken.write_bytes(data[:cut])
        fixed = tmp_path / f"fixed{cut}.mcap"
        try:
            report = recover(broken, fixed)
        except RecoverError:
            assert cut < ends[0]  # nothing but a partial header
            continue
        ks = sample_ks(fixed)
        assert ks == list(range(len(ks)))  # a prefix of the run, in order, no gaps
        assert len(ks) == report.samples >= previous
        assert len(ks) == max((n for end, n in table if end <= cut), default=0)
        previous = len(ks)
        if cut >= ends[0]:  # metadata and attachment come before the first chunk
            assert metadata(fixed)["run"]["controller"] == "ntsmc"
            assert b"controller: ntsmc" in attachments(fixed)["config.yaml"]
        if cut == ends[1]:
            assert len(read_validated(fixed)["/tank/sample"]) == len(ks)  # valid messages


def test_the_standard_non_seeking_reader_reads_a_killed_file_to_its_last_chunk(
    finished_log: Path, tmp_path: Path
) -> None:
    (_, _), (end, n) = chunks(finished_log)[:2]
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(finished_log.read_bytes()[: end + 500])  # 2 chunks and a bit
    samples = []
    # at the cut the reader raises (EndOfFile, or struct.error inside a length field)
    with open(broken, "rb") as f, pytest.raises((EndOfFile, struct.error)):
        for _, channel, message in NonSeekingReader(f).iter_messages(log_time_order=False):
            if channel.topic == "/tank/sample":
                samples.append(json.loads(message.data))
    assert len(samples) == n
    run = read_run(broken)  # tankctl's reader: same samples, plus metadata and config
    assert not run.complete and len(run) == n
    assert run.run["backend"] == "sim" and run.config is not None


def test_recovering_a_finished_file_copies_it_once(finished_log: Path, tmp_path: Path) -> None:
    fixed = tmp_path / "again.mcap"
    report = recover(finished_log, fixed)
    assert report.finished and report.samples == 10001
    assert "already finished" in report.describe()
    assert messages(fixed) == messages(finished_log)
    assert attachments(fixed) == attachments(finished_log)
    with open(fixed, "rb") as f:
        summary = SeekingReader(f).get_summary()
    assert summary is not None and len(summary.channels) == 3 and len(summary.schemas) == 3


def test_notes_are_added_as_events_at_their_run_time(finished_log: Path, tmp_path: Path) -> None:
    ends = chunk_ends(finished_log)
    broken = tmp_path / "b.mcap"
    broken.write_bytes(finished_log.read_bytes()[: ends[0] + 10])
    report = Salvage()
    with open(broken, "rb") as f:
        for _ in salvage(f, report):
            pass
    assert report.wall0_ns is not None
    wall = report.wall0_ns + 500_000_000_000  # 500 s into the run
    fixed = tmp_path / "f.mcap"
    recover(broken, fixed, [Note(wall, "fault", "supervisor note", {"source": "supervisor"})])
    events = read_validated(fixed)["/tank/event"]
    assert events[-1]["message"] == "supervisor note"
    assert events[-1]["t_s"] == pytest.approx(500.0)


def test_notes_never_go_before_the_last_message(finished_log: Path, tmp_path: Path) -> None:
    """At --speed > 1 the log's time runs ahead of the wall clock: a supervisor note
    written "now" would sort before what the loop logged last; it goes after it."""
    ends = chunk_ends(finished_log)
    broken = tmp_path / "b.mcap"
    broken.write_bytes(finished_log.read_bytes()[: ends[0] + 10])
    report = Salvage()
    with open(broken, "rb") as f:
        for _ in salvage(f, report):
            pass
    assert report.wall0_ns is not None and report.last_t_s is not None
    early = report.wall0_ns + 1_000_000_000  # 1 s into the run: before the last sample
    fixed = tmp_path / "f.mcap"
    notes = [Note(early, "fault", "first", {}), Note(early, "mode", "second", {})]
    recover(broken, fixed, notes)
    events = read_validated(fixed)["/tank/event"]
    assert [e["message"] for e in events[-2:]] == ["first", "second"]
    assert events[-2]["t_s"] >= report.last_t_s


def test_recover_refuses_bad_arguments(finished_log: Path, tmp_path: Path) -> None:
    text = tmp_path / "notes.txt"
    text.write_text("not a log\n")
    with pytest.raises(UsageError, match="not an MCAP file"):
        recover(text, tmp_path / "x.mcap")
    with pytest.raises(UsageError, match="no such file"):
        recover(tmp_path / "missing.mcap", tmp_path / "y.mcap")
    with pytest.raises(UsageError, match="already exists"):
        recover(finished_log, finished_log)
    assert not (tmp_path / "x.mcap").exists() and not list(tmp_path.glob("*.partial"))


def test_log_recover_command(
    finished_log: Path, tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    ((end, n),) = chunks(finished_log)[:1]
    broken = tmp_path / "BROKEN.mcap"
    broken.write_bytes(finished_log.read_bytes()[: end + 1234])
    fixed = tmp_path / "FIXED.mcap"

    def cli(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [*tankctl_cmd, "log", "recover", *args],
            capture_output=True,
            text=True,
            env=subprocess_env,
            timeout=60,
        )

    out = cli(str(broken), "-o", str(fixed))
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith(f"recovered {broken} → {fixed}: ")
    assert f"{n} samples" in out.stdout and "incomplete record" in out.stdout
    with open(fixed, "rb") as f:
        reader = SeekingReader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.channel_message_counts[1] == n  # /tank/sample
    assert sample_ks(fixed) == list(range(n))
    again = cli(str(broken), "-o", str(fixed))
    assert again.returncode == 2 and "refusing to overwrite" in again.stderr
    assert len(again.stderr.strip().splitlines()) == 1


# --- the writer's flush policy ---------------------------------------------------------------


class FakeTime:
    def __init__(self) -> None:
        self.now = 1000.0

    def monotonic(self) -> float:
        return self.now

    def time_ns(self) -> int:
        return int(self.now * 1e9)


def sample(k: int) -> tuple[Any, ...]:
    return (
        (k * 0.1, k, 40.0, 40.0, 2.0, 2.0, 3.0, 3.0, 0.0, 0.0, "AUTO", "ntsmc", "OK")
        + (0.0,) * 6
        + NO_TERMS
    )


def test_pending_samples_are_flushed_within_the_chunk_interval_without_new_ones(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    fake = FakeTime()
    monkeypatch.setattr(writer_module, "time", fake)
    log = RunLog(tmp_path / "w.mcap", library="test")
    pub = Publisher(
        log,
        wall0_ns=0,
        period_ns=100_000_000,
        capacity=1000,
        threaded=True,  # the writer's policy; drain() is called by hand instead of a thread
        interval_s=0.02,
        chunk_interval_s=1.0,
    )

    def on_disk() -> int:
        n = 0
        with open(log.path, "rb") as f:
            try:
                for _, ch, _ in NonSeekingReader(f).iter_messages(log_time_order=False):
                    n += ch.topic == "/tank/sample"
            except (EndOfFile, struct.error):
                pass  # the unfinished tail
        return n

    pub.sample(sample(0))
    pub.drain()  # t = 0: into the chunk, not yet on disk
    assert on_disk() == 0
    fake.now += 0.5
    pub.sample(sample(1))
    pub.drain()
    assert on_disk() == 0
    fake.now += 0.35  # 0.85 s: not yet
    pub.drain()
    assert on_disk() == 0
    fake.now += 0.01  # 0.86 s = 0.9 × 1 s − 2 × 20 ms: flush, without a new sample
    pub.drain()
    assert on_disk() == 2
    pub.close()
    assert [s["k"] for s in read_validated(log.path)["/tank/sample"]] == [0, 1]
