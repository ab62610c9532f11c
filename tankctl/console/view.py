"""The view process: draws the console from the snapshots it is sent, and reads its keys.

Rendering is several ms of CPU per frame. In the loop's own interpreter that
work shares the GIL and a CPU with the loop (measured: p99 lateness at 100 Hz
rose from ~0.2 ms to ~1.6 ms with the console drawing in a thread). Here it runs
in its own process, at nice 10, started by the log writer (which sends the
snapshots: ``console.writerconsole``), or in lock-step by the console's feeder
thread (``console.live``).

Wire: length-prefixed msgpack messages on this process's stdin; first the
``Static`` part, then one update per frame (the snapshot without its trend,
plus the trend points observed since the last update). It inherits the
terminal as stdout, ignores SIGINT (Ctrl-C is the loop's to handle) and ends at
end of input, leaving the alternate screen as it found it.

With ``--keys FD BLOCK SIZE LOOP_PID`` it also reads the keyboard (descriptor FD,
handed over; -1 on Windows: ``msvcrt``) in a thread of its own and puts the
commands in the run's command ring, in the shared block BLOCK
(``console.viewkeys``); the input line is drawn on each frame here.

    python -m tankctl.console.view [--keys FD BLOCK SIZE LOOP_PID]   (not by hand)
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import select
import signal
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from typing import IO, TYPE_CHECKING, Any

import msgspec

from tankctl.console.snapshot import Snapshot, Static
from tankctl.console.terminal import KeyReader
from tankctl.console.trend import TrendBuffer
from tankctl.log.schema import Event, Stats

if TYPE_CHECKING:
    from tankctl.console.viewkeys import KeysSpec

RENDER_NICE = 10
_HEADER = struct.Struct("<I")
_LOCAL = ("static", "trend", "render_ms")
"""Snapshot fields the view process has or makes itself."""
_ENC = msgspec.msgpack.Encoder()

Point = tuple[float, float, float, float]
"""(t_s, level_pct, setpoint_pct, u_v) for the trend."""


def pack(obj: Any) -> bytes:
    data = _ENC.encode(obj)
    return _HEADER.pack(len(data)) + data


def static_message(static: Static) -> bytes:
    return pack(dataclasses.asdict(static))


def update_message(snap: Snapshot, points: Sequence[Point]) -> bytes:
    wire = {f.name: getattr(snap, f.name) for f in dataclasses.fields(snap) if f.name not in _LOCAL}
    wire["points"] = list(points)
    return pack(wire)


def decode_static(data: bytes) -> Static:
    return msgspec.convert(msgspec.msgpack.decode(data), Static)


def decode_update(
    data: bytes, static: Static, trend: TrendBuffer, render_ms: float = math.nan
) -> Snapshot:
    """An update → a Snapshot on this side's trend (its points added to it)."""
    raw: dict[str, Any] = msgspec.msgpack.decode(data)
    for t_s, level, sp, u in raw.pop("points"):
        trend.add(t_s, (level, sp, u))
    raw["events"] = tuple(msgspec.convert(e, Event) for e in raw["events"])
    raw["stats"] = None if raw["stats"] is None else msgspec.convert(raw["stats"], Stats)
    raw["alarms"] = tuple(raw["alarms"])
    raw["alarm_history"] = tuple((str(n), bool(a)) for n, a in raw.get("alarm_history", ()))
    raw["gains"] = dict(raw["gains"])
    return Snapshot(static=static, trend=trend, render_ms=render_ms, **raw)


def read_message(stream: IO[bytes]) -> bytes | None:
    head = _read_exact(stream, _HEADER.size)
    if head is None:
        return None
    return _read_exact(stream, _HEADER.unpack(head)[0])


def _read_exact(stream: IO[bytes], n: int) -> bytes | None:
    buf = b""
    while len(buf) < n:
        chunk = stream.read(n - len(buf))
        if not chunk:
            return None
        buf += chunk
    return buf


# --- the loop-process side ------------------------------------------------------------------


class ViewProcess:
    """Starts the view process and sends it messages (from the console's feeder thread)."""

    def __init__(self) -> None:
        self.proc: subprocess.Popen[bytes] | None = None
        self.error: str | None = None

    def start(self, static: Static, keys: KeysSpec | None = None) -> None:
        """``keys``: the view reads the keyboard too (the terminal's descriptor is handed
        to it) and puts commands in the run's command ring."""
        from tankctl.core.spawn import python_module

        copy = -1
        if keys is not None and keys.fd >= 0:
            # A number of its own: the child's 0 is the pipe of frames, not the terminal.
            copy = os.dup(keys.fd)
            keys = dataclasses.replace(keys, fd=copy)
        try:
            self.proc = python_module(
                "tankctl.console.view",
                keys.argv() if keys is not None else [],
                keep=[copy] if copy >= 0 else [],
                stdin=subprocess.PIPE,
            )
        finally:
            if copy >= 0:
                os.close(copy)
        self.send(static_message(static))

    def send(self, message: bytes) -> bool:
        """False once the view process is gone (its error is kept; the run goes on)."""
        proc = self.proc
        if proc is None or proc.stdin is None or self.error is not None:
            return False
        try:
            proc.stdin.write(message)
            proc.stdin.flush()
        except (OSError, ValueError) as exc:
            self.error = f"view process gone ({type(exc).__name__}); Ctrl-C still stops the run"
            return False
        return True

    def stop(self, timeout_s: float = 3.0) -> None:
        proc = self.proc
        if proc is None:
            return
        if proc.stdin is not None:
            with contextlib.suppress(OSError):
                proc.stdin.close()
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        if proc.returncode not in (0, None):
            self.error = self.error or f"view process ended with code {proc.returncode}"
            # It could not leave the alternate screen itself: do it, show the cursor.
            with contextlib.suppress(OSError, ValueError):
                sys.stdout.write("\x1b[?1049l\x1b[?25h")
                sys.stdout.flush()


# --- the view process -------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the loop process handles Ctrl-C
    if hasattr(os, "nice"):  # before rich's imports: its start-up is behind the loop too
        with contextlib.suppress(OSError):
            os.nice(RENDER_NICE)
    from rich.console import Console
    from rich.live import Live

    from tankctl.console import layout
    from tankctl.console.viewkeys import KeysSpec, ViewKeys, keys_input

    spec = KeysSpec.from_argv(sys.argv[1:] if argv is None else argv)
    # Unbuffered, so select() sees everything that is pending.
    stdin: IO[bytes] = os.fdopen(sys.stdin.fileno(), "rb", buffering=0)
    first = read_message(stdin)
    if first is None:
        return 0
    static = decode_static(first)
    keys = ViewKeys.attach(spec, static) if spec is not None else None
    trend = TrendBuffer()
    console = Console()
    live = Live(
        console=console,
        screen=True,
        auto_refresh=False,
        redirect_stdout=False,
        redirect_stderr=False,
    )
    drawn = {"frames": 0, "cpu_s": 0.0, "last_ms": math.nan}
    lock = threading.Lock()  # the key thread draws too (the input line, at once)
    newest: list[Snapshot] = []

    def draw(snap: Snapshot) -> None:
        with lock:
            t0 = time.process_time()
            size = console.size
            frame = layout.render(
                snap, size.width, size.height, ascii_only=console.options.ascii_only
            )
            live.update(frame, refresh=True)
            cpu = time.process_time() - t0
            drawn["frames"] += 1
            drawn["cpu_s"] += cpu
            drawn["last_ms"] = cpu * 1e3

    def on_key(key: str) -> None:
        assert keys is not None
        keys.key(key)
        if newest:
            with contextlib.suppress(Exception):  # a frame the next update redraws anyway
                draw(keys.dress(newest[-1]))

    live.start()
    reader = None
    if keys is not None and spec is not None:
        reader = KeyReader(on_key, keys_input(spec), cbreak=False)  # the loop's process did
        reader.start()
    try:
        while True:
            data = read_message(stdin)
            if data is None:
                break
            snap = decode_update(data, static, trend, drawn["last_ms"])
            while _more(stdin):  # behind (slow terminal): skip to the newest state
                data = read_message(stdin)
                if data is None:
                    break
                snap = decode_update(data, static, trend, drawn["last_ms"])
            if keys is not None:
                keys.seen(snap)
                snap = keys.dress(snap)
            newest[:] = [snap]
            draw(snap)
    except OSError:
        return 1  # the terminal went away
    finally:
        if reader is not None:
            reader.stop()
        with contextlib.suppress(OSError):
            live.stop()
    frames = int(drawn["frames"])
    if frames:
        with contextlib.suppress(OSError):
            print(
                f"console: {frames} frames, {drawn['cpu_s'] / frames * 1e3:.2f} ms CPU per "
                "frame (view process)",
                flush=True,
            )
    return 0


def _more(stream: IO[bytes]) -> bool:
    if sys.platform == "win32":  # select() takes sockets only there
        return False
    else:
        try:
            return bool(select.select([stream], [], [], 0)[0])
        except (OSError, ValueError):
            return False


if __name__ == "__main__":
    raise SystemExit(main())
