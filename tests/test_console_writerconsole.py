"""The console of a real-time run: snapshots made in the log writer process
(tankctl.console.writerconsole) show what was drained and the loop's shared operator
state and keep to the refresh rate; keys read in the view process
(tankctl.console.viewkeys) become commands in the command ring within the inbox's
bounds, and the view process itself turns typed bytes into those commands. Only the
view process's pipe is faked in the first tests (it records the messages it would send)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from test_console_layout import STATIC

from tankctl.config import load_gains
from tankctl.console.snapshot import Snapshot, gains_of
from tankctl.console.trend import TrendBuffer
from tankctl.console.view import decode_update
from tankctl.console.viewkeys import ViewKeys
from tankctl.console.writerconsole import WriterConsole
from tankctl.log.ring import COMMAND_SLOTS, Rings
from tankctl.log.schema import SAMPLE_FIELDS, Event
from tankctl.log.writerprocess import CommandSink, Drained
from tankctl.runtime.commandring import RingCommands
from tankctl.runtime.loop import COMMANDS_PENDING, Command


class RecordingView:
    """The view process's side of the pipe: what would be written to it."""

    def __init__(self) -> None:
        self.started = self.stopped = False
        self.messages: list[bytes] = []

    def start(self, static: Any, keys: Any = None) -> None:
        self.started = True

    def send(self, message: bytes) -> bool:
        self.messages.append(message)
        return True

    def stop(self) -> None:
        self.stopped = True


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def sample(k: int, level: float = 38.5, mode: str = "AUTO") -> tuple[Any, ...]:
    row: dict[str, Any] = dict.fromkeys(SAMPLE_FIELDS, 0.5)
    row.update(t_s=k * 0.1, k=k, level_pct=level, setpoint_pct=39.0, mode=mode)
    row.update(controller="ntsmc", status="OK")
    return tuple(row[name] for name in SAMPLE_FIELDS)


def drained(samples: list[tuple[Any, ...]], events: list[Event] | None = None) -> Drained:
    return Drained(
        samples=samples,
        events=events or [],
        stats=None,
        misses=2,
        dropped=0,
        log_bytes=4096,
        setpoint_pct=40.0,
        manual_u_v=1.5,
        alarms=("L",),
    )


def console(tmp_path: Path) -> tuple[WriterConsole, RecordingView, RingCommands, Clock]:
    rings = Rings.init(bytearray(Rings.nbytes(4, 4)), 4, 4)
    view, clock = RecordingView(), Clock()
    gains, _ = load_gains("default")
    wc = WriterConsole(STATIC, gains, keys=None, view=view, now=clock)  # type: ignore[arg-type]
    assert wc.begin(CommandSink(rings)) is None and view.started
    return wc, view, RingCommands(rings), clock


def last_snapshot(view: RecordingView) -> Snapshot:
    data = view.messages[-1][4:]  # after the length prefix
    return decode_update(data, STATIC, TrendBuffer())


def test_a_snapshot_shows_the_drained_sample_and_the_shared_operator_state(
    tmp_path: Path,
) -> None:
    wc, view, _, _clock = console(tmp_path)
    ev = Event(0.2, "alarm", "L active", {"alarm": "L", "active": True})
    wc.drained(drained([sample(1), sample(2, level=38.75)], [ev]))
    snap = last_snapshot(view)
    assert snap.level_pct == 38.75 and snap.path_pct == 39.0  # the newest sample
    assert snap.setpoint_pct == 40.0 and snap.manual_u_v == 1.5  # the loop's share
    assert snap.alarms == ("L",) and snap.alarm_history == (("L", True),)
    assert [e.message for e in snap.events] == ["L active"]
    assert snap.misses == 2 and snap.log_bytes == 4096 and snap.controller == "ntsmc"
    assert snap.gains == gains_of(wc.gains, "ntsmc") != {}  # from the gain set
    wc.end()
    assert view.stopped


def test_frames_keep_to_the_refresh_rate(tmp_path: Path) -> None:
    wc, view, _, clock = console(tmp_path)
    wc.drained(drained([sample(1)]))
    assert len(view.messages) == 1
    clock.t += 0.11  # 4 Hz: not yet
    wc.drained(drained([sample(2)]))
    assert len(view.messages) == 1
    clock.t += 0.15
    wc.drained(drained([sample(3)]))
    assert len(view.messages) == 2 and last_snapshot(view).prompt == ""  # the view's to add


def view_keys() -> tuple[ViewKeys, RingCommands]:
    rings = Rings.init(bytearray(Rings.nbytes(4, 4)), 4, 4)
    return ViewKeys(STATIC, CommandSink(rings), loop_pid=0), RingCommands(rings)


def test_keys_become_commands_in_order_within_the_inbox_bounds(tmp_path: Path) -> None:
    wc, view, _, _clock = console(tmp_path)
    wc.drained(drained([sample(1)]))
    keys, loop_side = view_keys()
    keys.seen(last_snapshot(view))  # what the keys act on: the frame the view drew
    keys.key("up")  # from the shared target 40 %, not the ramped path in the sample
    assert loop_side.drain() == [Command("setpoint", 41.0, "console")]
    for _ in range(COMMAND_SLOTS + 10):  # the loop is not taking them: the ring fills
        keys.key("k")
    assert keys.refused == 0
    taken = loop_side.drain()
    assert len(taken) == COMMAND_SLOTS  # the rest wait here, in order
    keys.seen(last_snapshot(view))  # the next frame hands them over
    assert len(loop_side.drain()) == 10
    for _ in range(COMMAND_SLOTS + COMMANDS_PENDING + 3):
        keys.key("k")
    assert keys.refused == 3 and "too many commands" in keys.handler.notice
    keys.key("s")
    assert keys.dress(last_snapshot(view)).prompt.startswith("setpoint")


def test_the_view_process_reads_keys_into_the_command_ring(tmp_path: Path) -> None:
    """``python -m tankctl.console.view --keys …``: bytes typed on the handed-over input
    become commands in the run's shared block; the frames are drawn as well."""
    import os
    import subprocess
    import time

    from tankctl.console.view import static_message
    from tankctl.console.viewkeys import KeysSpec
    from tankctl.core.spawn import python_module

    rings = Rings.shared(4, 4)
    try:
        wc, view, _, _clock = console(tmp_path)
        wc.drained(drained([sample(1)]))
        keys_r, keys_w = os.pipe()
        spec = KeysSpec(keys_r, rings.block.name, rings.block.size, os.getpid())  # type: ignore[union-attr]
        proc = python_module(
            "tankctl.console.view", spec.argv(), keep=[keys_r], stdin=subprocess.PIPE,
            stdout=subprocess.DEVNULL,
        )  # fmt: skip
        os.close(keys_r)
        assert proc.stdin is not None
        proc.stdin.write(static_message(STATIC) + view.messages[-1])
        proc.stdin.flush()
        os.write(keys_w, b"s45\n")  # setpoint prompt, 45, Enter
        commands = RingCommands(rings)
        got: list[Command] = []
        for _ in range(500):  # the view's key thread, within 5 s
            got += commands.drain()
            if got:
                break
            time.sleep(0.01)
        proc.stdin.close()
        os.close(keys_w)
        assert proc.wait(timeout=10) == 0
        assert got == [Command("setpoint", 45.0, "console")]
    finally:
        rings.block.unlink()  # type: ignore[union-attr]
