"""``tankctl.follow``: a log read while it is written gives, batch by batch, exactly what
``read_run`` gives once it is finished; it never misreads a half-written chunk; it ends
with the run, on a timeout, or with the reason when the writer disappeared."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap_check import read_validated

import tankctl
from tankctl.api.follow import START_WAIT_S, Follow, LogBatch
from tankctl.log.read import RunData, UnreadableLogError, read_run
from tankctl.log.recover import Note, recover_in_place

POSIX = sys.platform != "win32"


@pytest.fixture(scope="module")
def finished_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[bytes, RunData]:
    """A lock-step run with setpoint steps and alarms: several chunks, many events."""
    path = tmp_path_factory.mktemp("follow") / "run.mcap"
    tankctl.run(setpoint_pct=40, speed="max", duration_s=250, log=path, profile=None)
    read_validated(path)
    return path.read_bytes(), read_run(path)


class FakeClock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def joined(batches: list[LogBatch]) -> dict[str, np.ndarray]:
    names = batches[0].samples
    return {n: np.concatenate([b.samples[n] for b in batches]) for n in names}


def assert_same_columns(got: dict[str, np.ndarray], want: dict[str, np.ndarray]) -> None:
    assert set(got) == set(want)
    for name, col in want.items():
        assert got[name].dtype == col.dtype, name
        if col.dtype == float:
            assert np.array_equal(got[name], col, equal_nan=True), name
        else:
            assert (got[name] == col).all(), name


def grow(path: Path, data: bytes, cuts: list[int]) -> Iterator[int]:
    """Write ``data`` to ``path`` in pieces ending at ``cuts`` (as a writer would)."""
    path.write_bytes(b"")
    done = 0
    for cut in [*cuts, len(data)]:
        with open(path, "ab") as f:
            f.write(data[done:cut])
        done = cut
        yield cut


@settings(
    max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(cuts=st.lists(st.integers(min_value=0, max_value=400_000), max_size=25))
def test_a_log_seen_at_any_byte_offsets_gives_read_run_s_columns_and_events(
    finished_log: tuple[bytes, RunData], tmp_path: Path, cuts: list[int]
) -> None:
    data, full = finished_log
    cuts = sorted({min(c, len(data)) for c in cuts})
    path = tmp_path / "growing.mcap"
    follow = Follow(path)
    batches = []
    for cut in grow(path, data, cuts):
        batches.append(follow.poll())
        # never a damaged record, never a sample out of order: a partial chunk is waited on
        assert follow.last is None or follow.last.problems == []
        assert (follow.end is None) == (cut < len(data)), follow.end
    assert follow.end is not None and follow.end.kind == "finished"
    assert follow.end.exit_code == 0 and follow.end.reason == "finished; output 0 V"
    assert_same_columns(joined(batches), full.samples)
    assert [e for b in batches for e in b.events] == full.events == follow.events
    assert follow.run == full.run and follow.config == full.config


def test_a_finished_log_is_one_batch_and_the_end(
    finished_log: tuple[bytes, RunData], tmp_path: Path
) -> None:
    data, full = finished_log
    (tmp_path / "done.mcap").write_bytes(data)
    batches = list(tankctl.follow(tmp_path / "done.mcap"))
    assert len(batches) == 1 and len(batches[0]) == len(full) == 2501
    assert batches[0].t_s == 250.0 and batches[0]["level_pct"][-1] == full.samples["level_pct"][-1]


def cut_log(tmp_path: Path, data: bytes, at: int) -> Path:
    path = tmp_path / "cut.mcap"
    path.write_bytes(data[:at])
    return path


def test_a_log_that_stops_growing_while_its_writer_lives_is_waited_on(
    finished_log: tuple[bytes, RunData], tmp_path: Path
) -> None:
    clock = FakeClock()
    path = cut_log(tmp_path, finished_log[0], 150_000)
    follow = Follow(path, stall_s=2, timeout_s=60, clock=clock, alive=lambda pid: True)
    got = len(follow.poll())
    assert 0 < got < 2501
    for clock.t in np.arange(0.5, 59.9, 0.5):
        assert not follow.poll() and follow.end is None  # a lock-step session, thinking
    clock.t = 60.0
    follow.poll()
    assert follow.end is not None and follow.end.kind == "timeout"
    assert follow.end.reason == "no end of the run within 60 s"


@pytest.mark.parametrize(
    ("alive", "why"),
    [
        (False, "its writer is gone (process {pid}) and the last "),
        (None, "its writer cannot be seen from here"),
    ],
)
def test_a_log_whose_writer_is_gone_ends_unfinished_with_the_reason(
    finished_log: tuple[bytes, RunData], tmp_path: Path, alive: bool | None, why: str
) -> None:
    clock = FakeClock()
    path = cut_log(tmp_path, finished_log[0], 150_000)
    follow = Follow(path, stall_s=2, clock=clock, alive=lambda pid: alive)
    follow.poll()
    clock.t = 1.9
    follow.poll()
    assert follow.end is None
    clock.t = 2.0
    assert not follow.poll()
    assert follow.end is not None and follow.end.kind == "unfinished"
    assert why.format(pid=finished_log[1].run["pid"]) in follow.end.reason
    assert "no growth for 2 s" in follow.end.reason and "tankctl log recover" in follow.end.reason


def test_a_log_finished_by_its_supervisor_is_read_on_without_repeats(
    finished_log: tuple[bytes, RunData], tmp_path: Path
) -> None:
    """A killed run: the supervisor renames a finished copy over the log (recover_in_place);
    following goes on in the new file and ends with the supervisor's reason."""
    data, full = finished_log
    path = cut_log(tmp_path, data, 150_000)
    follow = Follow(path)
    first = follow.poll()
    assert 0 < len(first) < len(full) and follow.end is None
    note = Note(int(full.log_times_ns[-1]) + 1, "mode", "STOPPED: loop killed", {"new": "STOPPED",
                "exit_code": 1})  # fmt: skip
    path.write_bytes(data[:200_000])  # the writer got further before the kill
    recover_in_place(path, [note])
    read_validated(path)
    second = follow.poll()
    assert follow.end is not None and follow.end.kind == "finished"
    assert follow.end.reason == "loop killed" and follow.end.exit_code == 1
    recovered = read_run(path)
    assert_same_columns(joined([first, second]), recovered.samples)
    assert (
        follow.events == recovered.events and follow.events[-1]["message"] == "STOPPED: loop killed"
    )


def test_a_path_with_no_log_is_waited_for_then_refused(tmp_path: Path) -> None:
    clock = FakeClock()
    follow = Follow(tmp_path / "not-yet.mcap", stall_s=3, clock=clock)
    assert not follow.poll() and follow.end is None
    clock.t = START_WAIT_S - 0.1
    assert not follow.poll() and follow.end is None  # longer than stall_s: a run plans first
    clock.t = START_WAIT_S
    with pytest.raises(UnreadableLogError, match=r"no log at .*not-yet\.mcap after 30 s"):
        follow.poll()


def test_a_file_that_is_not_a_log_or_shrinks_ends_unreadable(
    finished_log: tuple[bytes, RunData], tmp_path: Path
) -> None:
    (tmp_path / "x.mcap").write_bytes(b"not an mcap file")
    follow = Follow(tmp_path / "x.mcap")
    follow.poll()
    assert follow.end is not None and follow.end.kind == "unreadable"
    path = cut_log(tmp_path, finished_log[0], 150_000)
    follow = Follow(path)
    follow.poll()
    path.write_bytes(finished_log[0][:1000])
    follow.poll()
    assert follow.end is not None and "shrank" in follow.end.reason


@pytest.mark.parametrize("bad", [0, -1, float("nan"), float("inf")])
def test_bad_follow_options_are_one_clear_error(bad: float) -> None:
    with pytest.raises(tankctl.core.errors.UsageError, match="follow: stall_s must be"):
        tankctl.follow("x.mcap", stall_s=bad)


# --- against a real run in another process -------------------------------------------------


def start_run(
    tankctl_cmd: list[str], env: dict[str, str], log: Path, duration_s: float
) -> subprocess.Popen[bytes]:
    args = ["run", "--speed", "10", "--setpoint", "40", "--duration", str(duration_s)]
    return subprocess.Popen(
        [*tankctl_cmd, *args, "--no-console", "--log", str(log)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )


@pytest.mark.skipif(not POSIX, reason="the sim's supervised run forks (POSIX)")
def test_following_a_real_run_in_another_process(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    log = tmp_path / "live.mcap"
    proc = start_run(tankctl_cmd, subprocess_env, log, 30)
    try:
        batches, while_running = [], 0
        follow = tankctl.follow(log, timeout_s=60)
        for batch in follow:
            batches.append(batch)
            while_running += proc.poll() is None
        code = proc.wait(30)
    finally:
        proc.kill()
    # (a loaded machine can make a 10x run miss deadlines and trip: exit 1, still finished)
    assert follow.end is not None and follow.end.kind == "finished"
    assert follow.end.exit_code == code
    assert while_running >= 2  # batches came while it ran, not only at the end
    data = read_run(log)
    read_validated(log)
    assert_same_columns(joined(batches), data.samples)
    assert len(data) > 150


@pytest.mark.skipif(not POSIX, reason="SIGKILL and the forked supervisor are POSIX")
def test_a_real_run_killed_ends_the_follow_with_the_reason(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    """The loop process killed: its supervisor finishes the log, the follow says why. Then
    the whole process group killed: nothing finishes the log, the follow says so."""
    for kill_group in (False, True):
        log = tmp_path / f"killed-{kill_group}.mcap"
        proc = start_run(tankctl_cmd, subprocess_env, log, 300)
        try:
            follow = Follow(log, timeout_s=60, stall_s=1.5)
            killed = False
            for batch in follow:
                if batch.t_s >= 5.0 and not killed:
                    killed = True
                    if kill_group:
                        os.killpg(proc.pid, signal.SIGKILL)
                    else:
                        os.kill(int(follow.run["pid"]), signal.SIGKILL)
            proc.wait(30)
        finally:
            proc.kill()
        assert follow.end is not None
        if kill_group:
            assert follow.end.kind == "unfinished", follow.end
            assert f"its writer is gone (process {follow.run['pid']})" in follow.end.reason
        else:
            assert follow.end.kind == "finished" and follow.end.exit_code == 1, follow.end
            assert "killed by SIGKILL" in follow.end.reason
            read_validated(log)
        assert follow.samples_read >= 50
