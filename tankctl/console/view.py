"""The view process: draws the console from snapshots the loop process sends.

Rendering is several ms of CPU per frame. In the loop's own interpreter that
work shares the GIL and a CPU with the loop (measured: p99 lateness at 100 Hz
rose from ~0.2 ms to ~1.6 ms with the console drawing in a thread). Here it runs
in its own process, at nice 10: the loop process keeps only the keys and a
feeder thread that copies a snapshot (about 0.1 ms, 4 times a second).

Wire: length-prefixed msgpack messages on this process's stdin; first the
``Static`` part, then one update per frame (the snapshot without its trend,
plus the trend points observed since the last update). It inherits the
terminal as stdout, ignores SIGINT (Ctrl-C is the loop's to handle) and ends at
end of input, leaving the alternate screen as it found it.

    python -m tankctl.console.view      (started by ConsoleDriver, not by hand)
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
import time
from collections.abc import Sequence
from typing import IO, Any

import msgspec

from tankctl.console.snapshot import Snapshot, Static
from tankctl.console.trend import TrendBuffer
from tankctl.log.schema import Event, Stats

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

    def start(self, static: Static) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "tankctl.console.view"], stdin=subprocess.PIPE
        )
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
            self.error = f"view process gone ({type(exc).__name__}); keys still work"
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


def main() -> int:
    from rich.console import Console
    from rich.live import Live

    from tankctl.console import layout

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the loop process handles Ctrl-C
    if hasattr(os, "nice"):
        with contextlib.suppress(OSError):
            os.nice(RENDER_NICE)
    # Unbuffered, so select() sees everything that is pending.
    stdin: IO[bytes] = os.fdopen(sys.stdin.fileno(), "rb", buffering=0)
    first = read_message(stdin)
    if first is None:
        return 0
    static = decode_static(first)
    trend = TrendBuffer()
    console = Console()
    live = Live(
        console=console,
        screen=True,
        auto_refresh=False,
        redirect_stdout=False,
        redirect_stderr=False,
    )
    frames, cpu_s, last_ms = 0, 0.0, math.nan
    live.start()
    try:
        while True:
            data = read_message(stdin)
            if data is None:
                break
            snap = decode_update(data, static, trend, last_ms)
            while _more(stdin):  # behind (slow terminal): skip to the newest state
                data = read_message(stdin)
                if data is None:
                    break
                snap = decode_update(data, static, trend, last_ms)
            t0 = time.process_time()
            size = console.size
            frame = layout.render(
                snap, size.width, size.height, ascii_only=console.options.ascii_only
            )
            live.update(frame, refresh=True)
            cpu = time.process_time() - t0
            frames += 1
            cpu_s += cpu
            last_ms = cpu * 1e3
    except OSError:
        return 1  # the terminal went away
    finally:
        with contextlib.suppress(OSError):
            live.stop()
    if frames:
        with contextlib.suppress(OSError):
            print(
                f"console: {frames} frames, {cpu_s / frames * 1e3:.2f} ms CPU per frame "
                "(view process)",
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
