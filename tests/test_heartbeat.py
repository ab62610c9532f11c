"""The loop's heartbeat and the supervisor's stall decision (on given times: no waiting)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tankctl.runtime.heartbeat import (
    DONE,
    NOT_STARTED,
    Heartbeat,
    HeartbeatError,
    StallWatch,
    stall_limit_s,
)


def test_beats_reach_another_mapping_of_the_file(tmp_path: Path) -> None:
    path = tmp_path / "hb"
    owner = Heartbeat.create(path)
    loop = Heartbeat.attach(path)
    assert owner.read() == NOT_STARTED
    loop.beat(0)
    assert owner.read() == 0
    loop.beat(12345)
    assert owner.read() == 12345
    loop.done()
    assert owner.read() == DONE
    loop.close()
    owner.close()


def test_attach_refuses_what_is_not_a_heartbeat(tmp_path: Path) -> None:
    with pytest.raises(HeartbeatError, match="missing"):
        Heartbeat.attach(tmp_path / "missing")
    (tmp_path / "short").write_bytes(b"TKHB")
    with pytest.raises(HeartbeatError, match="too short"):
        Heartbeat.attach(tmp_path / "short")
    (tmp_path / "other").write_bytes(b"x" * 32)
    with pytest.raises(HeartbeatError, match="not a heartbeat file"):
        Heartbeat.attach(tmp_path / "other")


def feed(watch: StallWatch, readings: list[tuple[float, int]]) -> list[float | None]:
    return [watch.observe(beat, t_s) for t_s, beat in readings]


def test_a_loop_that_stops_cycling_is_hung_after_the_limit() -> None:
    watch = StallWatch(stall_s=2.0, poll_s=0.25)
    readings = [(0.25 * i, min(i, 4)) for i in range(1, 16)]  # beats up to 1 s, then stops
    got = feed(watch, readings)
    stopped_s = 1.0  # the reading that first saw beat 4
    for (t_s, _), verdict in zip(readings, got, strict=True):
        if t_s - stopped_s < 2.0:
            assert verdict is None, (t_s, verdict)
        else:
            assert verdict == pytest.approx(t_s - stopped_s), (t_s, verdict)


def test_a_cycling_loop_is_never_hung() -> None:
    watch = StallWatch(stall_s=2.0, poll_s=0.25)
    # a slow loop: one cycle every 1.5 s (slower than a poll, faster than the limit)
    assert all(v is None for v in feed(watch, [(0.25 * i, i // 6) for i in range(1, 200)]))


def test_not_armed_before_the_first_cycle_and_disarmed_by_done() -> None:
    watch = StallWatch(stall_s=2.0, poll_s=0.25)
    # the rig takes 10 s to open: no cycle yet, not a hang
    assert all(v is None for v in feed(watch, [(0.25 * i, NOT_STARTED) for i in range(1, 41)]))
    assert feed(watch, [(10.25, 0), (10.5, DONE)]) == [None, None]
    assert watch.finished
    # the exit path finishes the log for as long as it takes; a stale beat after DONE is
    # not read as a restart either
    assert all(v is None for v in feed(watch, [(10.5 + 0.25 * i, 0) for i in range(1, 41)]))


def test_a_gap_in_the_supervisors_own_polling_restarts_the_count() -> None:
    """Ctrl-Z stops the supervisor with the loop: after fg the beat is old but so is our
    last look; the loop gets the full limit again to show it is alive."""
    watch = StallWatch(stall_s=2.0, poll_s=0.25)
    assert feed(watch, [(0.25, 0), (0.5, 1)]) == [None, None]
    assert watch.observe(1, 60.0) is None  # 59.5 s between our own looks
    assert watch.observe(2, 60.25) is None  # it cycles again
    assert feed(watch, [(60.25 + 0.25 * i, 2) for i in range(1, 8)]) == [None] * 7
    assert watch.observe(2, 62.25) == pytest.approx(2.0)


@pytest.mark.parametrize(("period_s", "limit_s"), [(0.01, 2.0), (0.1, 2.0), (1.0, 10.0)])
def test_stall_limit(period_s: float, limit_s: float) -> None:
    assert stall_limit_s(period_s) == limit_s


@pytest.mark.parametrize(
    ("period_s", "speed", "limit_s"),
    [(0.1, 0.04, 25.0), (0.1, 1.0, 2.0), (0.1, 10.0, 2.0), (0.1, float("inf"), 2.0)],
)
def test_the_stall_limit_follows_the_speed(period_s: float, speed: float, limit_s: float) -> None:
    """--speed 0.04 stretches a 0.1 s period to 2.5 s of wall time: 10 of them is 25 s
    (issue 16: the 2 s limit killed a healthy slowed-down loop)."""
    assert stall_limit_s(period_s, speed) == pytest.approx(limit_s)


def test_armed_from_the_start_and_tight_once_the_loop_started() -> None:
    """A loop that never cycles is caught: before it starts (a driver that never opens)
    after STARTUP_S; once it said LOOP_STARTED (hang@0: its first read never returns)
    after the usual limit."""
    from tankctl.runtime.heartbeat import LOOP_STARTED, STARTUP_S

    never = StallWatch(stall_s=2.0, poll_s=0.25)
    seen = feed(never, [(0.25 * i, NOT_STARTED) for i in range(1, int(STARTUP_S / 0.25) + 2)])
    assert seen[-1] is not None and seen[-1] >= STARTUP_S
    assert all(v is None for v in seen[: int((STARTUP_S - 0.25) / 0.25) - 1])
    started = StallWatch(stall_s=2.0, poll_s=0.25)
    seen = feed(started, [(0.25, NOT_STARTED), (0.5, LOOP_STARTED)])
    seen += feed(started, [(0.5 + 0.25 * i, LOOP_STARTED) for i in range(1, 9)])
    assert seen[-1] == pytest.approx(2.0) and all(v is None for v in seen[:-1])


def test_opening_the_rig_gets_the_start_up_limit_and_finished_disarms() -> None:
    """OPENING (the rig is being opened: a device may take long) is watched like
    NOT_STARTED; FINISHED (the handshake) ends the watch like DONE."""
    from tankctl.runtime.heartbeat import FINISHED, OPENING, STARTUP_S

    opening = StallWatch(stall_s=2.0, poll_s=0.25)
    seen = feed(opening, [(0.25 * i, OPENING) for i in range(1, int(STARTUP_S / 0.25) + 2)])
    assert all(v is None for v in seen[:20]) and seen[-1] is not None
    done = StallWatch(stall_s=2.0, poll_s=0.25)
    assert feed(done, [(0.25, 7), (0.5, FINISHED)]) == [None, None] and done.finished


def test_the_clean_end_mark_is_read_by_another_process_view(tmp_path: Path) -> None:
    from tankctl.runtime.heartbeat import FINISHED, mark_finished, read_beat

    path = tmp_path / "hb"
    Heartbeat.create(path).close()
    assert read_beat(path) == NOT_STARTED
    mark_finished(path)
    assert read_beat(path) == FINISHED
    mark_finished(tmp_path / "gone")  # the supervisor's file removed: nothing to tell
    assert read_beat(tmp_path / "gone") is None and read_beat(None) is None
