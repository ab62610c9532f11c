"""Writing the run log without stalling the loop (docs/architecture.md, docs/log-format.md).

The loop hands each sample (a plain tuple) to ``Publisher.sample``: an append to
a deque, ~0.1 µs, no lock, no wake-up. In real time a writer thread drains the
deque in batches every ``interval_s`` (it never wakes per sample), encodes with
msgspec and writes MCAP; if the deque is full the sample is dropped and counted.
In lock-step there is no thread: the loop drains inline every INLINE_BATCH
samples, so nothing is ever dropped and the run stays deterministic. A real-time
``tankctl run`` normally gets ``log.writerprocess.RingPublisher`` instead: this
module's writer side, run in a process of its own (docs/performance-process-model.md).

Crash safety: in real time the writer closes and flushes a chunk as soon as
its oldest message entered it ``0.9·chunk_interval_s − 2·interval_s`` ago
(checked every ``interval_s``, also when no new sample came; a sample waits up
to one ``interval_s`` in the queue and one in the check; 10 % is left for a
writer thread that wakes late), so a sample reaches the file within
``chunk_interval_s`` of being produced and a killed process loses at most that
much (the default 1 MiB chunks would lose ~40 s at 100 Hz). In lock-step each
inline batch is one chunk. ``tankctl log recover`` finishes a killed file.
"""

from __future__ import annotations

import contextlib
import errno
import os
import threading
import time
from collections import deque
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import IO, Any, Protocol

from tankctl.core.errors import LogError, LogPathError
from tankctl.core.phase import LoopPhase
from tankctl.core.units import s_to_ns
from tankctl.log.schema import (
    EVENT_TOPIC,
    LOG_CHANNELS,
    SAMPLE_INDEX,
    SAMPLE_TOPIC,
    STATS_TOPIC,
    Event,
    MessageEncoder,
    Percentiles,
    Sample,
    Stats,
    schema_bytes,
)

INLINE_BATCH = 1000
"""Lock-step: samples per inline drain, each one chunk. A damaged chunk, or a full
disk, costs at most this many samples (100 s at 10 Hz)."""


def _percentiles(values: list[float]) -> Percentiles:
    if not values:
        return Percentiles(None, None, None)
    ordered = sorted(values)
    n = len(ordered)
    return Percentiles(
        ordered[(n - 1) // 2], ordered[min(n - 1, round(0.99 * (n - 1)))], ordered[-1]
    )


class LogFileChanged(OSError):
    """Another program truncated, deleted, moved or replaced the log file while the run
    wrote it (found at a flush: an ``fstat`` and a ``stat``, about once a second)."""


class RunLog:
    """One MCAP file: schemas, channels, metadata, attachment, messages."""

    def __init__(self, path: Path, *, library: str, stream: IO[bytes] | None = None):
        """``stream``: write there instead of opening ``path`` (the seam for file-layer
        failures in tests; ``path`` then only names the log)."""
        from tankctl.log.mcapwriter import McapWriter

        self.path = path
        if stream is not None:
            self._file: IO[bytes] = stream
        else:
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
                self._file = open(path, "xb")  # noqa: SIM115 - closed in finish()
            except FileExistsError:
                raise LogPathError(f"log file already exists: {path}") from None
            except OSError as exc:
                raise LogPathError(f"cannot write the log at {path}: {exc.strerror}") from None
        self._fd = self._file.fileno() if stream is None else None
        """The file's descriptor (a real file only): checked at every flush."""
        self._flushed = 0
        self.changed: str | None = None
        """Why the file is no longer the one this log wrote (``LogFileChanged``)."""
        try:
            self._writer = McapWriter(self._file)
            self._writer.start(profile="", library=library)
            self._enc = MessageEncoder()
            ids = {}
            for topic, cls in LOG_CHANNELS:
                schema_id = self._writer.register_schema(
                    name=f"tankctl.{cls.__name__}", encoding="jsonschema", data=schema_bytes(cls)
                )
                ids[topic] = self._writer.register_channel(
                    topic=topic, message_encoding="json", schema_id=schema_id
                )
        except OSError as exc:  # a full file system takes not even the header: no stub left
            if stream is None:
                with contextlib.suppress(OSError):
                    self._file.close()
                with contextlib.suppress(OSError):
                    path.unlink()
            raise LogPathError(f"cannot write the log at {path}: {exc.strerror or exc}") from None
        self._sample_ch = ids[SAMPLE_TOPIC]
        self._event_ch = ids[EVENT_TOPIC]
        self._stats_ch = ids[STATS_TOPIC]
        self._seq = 0
        self.finished = False
        self._handed_over = False

    def handover(self) -> dict[str, Any]:
        """What the log writer process needs to go on writing this file (``resumed``), once
        it is flushed; the descriptor itself is handed over (``core.spawn``)."""
        return {
            "path": str(self.path),
            "mcap": self._writer.state(),
            "channels": (self._sample_ch, self._event_ch, self._stats_ch),
            "seq": self._seq,
            "flushed": self._flushed,
        }

    @classmethod
    def resumed(cls, state: dict[str, Any], file: IO[bytes]) -> RunLog:
        """In the log writer process: the log its parent started, on the handed-over
        ``file`` (positioned at its end)."""
        from tankctl.log.mcapwriter import McapWriter

        self = cls.__new__(cls)
        self.path = Path(state["path"])
        self._file = file
        self._fd = file.fileno()
        self._flushed = state["flushed"]
        self.changed = None
        self._writer = McapWriter.resumed(file, state["mcap"])
        self._enc = MessageEncoder()
        self._sample_ch, self._event_ch, self._stats_ch = state["channels"]
        self._seq = state["seq"]
        self.finished = False
        self._handed_over = False
        return self

    def metadata(self, name: str, data: dict[str, str]) -> None:
        self._writer.add_metadata(name, data)

    def attach(self, name: str, media_type: str, data: bytes, t_ns: int) -> None:
        self._writer.add_attachment(
            create_time=t_ns, log_time=t_ns, name=name, media_type=media_type, data=data
        )

    def _add(self, channel: int, log_ns: int, data: bytes) -> None:
        self._seq += 1
        self._writer.add_message(
            channel_id=channel,
            log_time=log_ns,
            data=data,
            publish_time=time.time_ns(),
            sequence=self._seq,
        )

    def sample(self, log_ns: int, sample: Sample) -> None:
        self._add(self._sample_ch, log_ns, self._enc.encode(sample))

    def event(self, log_ns: int, event: Event) -> None:
        self._add(self._event_ch, log_ns, self._enc.encode(event))

    def stats(self, log_ns: int, stats: Stats) -> None:
        self._add(self._stats_ch, log_ns, self._enc.encode(stats))

    def flush(self) -> None:
        """Close the chunk in progress and push it to the OS (survives a killed process;
        not an fsync: a power cut may still lose what the OS had not written). Raises
        ``LogFileChanged`` (after writing the chunk: what follows a truncation stays
        readable, ``log.scan``) when the file was truncated, deleted or replaced."""
        changed = self._check_file()
        self._writer.flush()
        self._file.flush()
        if self._fd is not None:
            self._flushed = self._file.tell()
        if changed is not None:
            self.changed = changed
            raise LogFileChanged(errno.EIO, changed)

    def _check_file(self) -> str | None:
        """Why the file on disk is not what this log wrote so far, or None. Before the
        write: a truncated file grows back to our offset once we write (a hole)."""
        if self._fd is None or self._handed_over or self.changed is not None:
            return None
        try:
            st = os.fstat(self._fd)
        except OSError:
            return None
        where = f"the log file {self.path}"
        if st.st_nlink == 0:
            return f"{where} was deleted while the run wrote it (by another program)"
        if st.st_size < self._flushed:
            return (
                f"{where} was truncated to {st.st_size} of {self._flushed} bytes while the run "
                "wrote it (by another program)"
            )
        try:
            now = os.stat(self.path)
        except FileNotFoundError:
            return f"{where} was moved away while the run wrote it (by another program)"
        except OSError:
            return None
        if (now.st_ino, now.st_dev) != (st.st_ino, st.st_dev):
            return f"{where} was replaced by another file while the run wrote it"
        return None

    def size_bytes(self) -> int:
        try:
            return self.path.stat().st_size
        except OSError:
            return 0

    @property
    def is_file(self) -> bool:
        """A file of its own (not a stream given for tests): it can be handed over."""
        return self._fd is not None

    def fileno(self) -> int:
        return self._file.fileno()

    def close_here(self) -> None:
        """After the file was handed to the writer process (which holds the same open
        file): close this process's copy. Nothing is buffered (flushed before the
        handover), so nothing is written; ``finish`` is then the writer's alone."""
        self._handed_over = True
        self._file.close()

    def finish(self) -> None:
        if self.finished or self._handed_over:
            return
        self.finished = True
        try:
            self._writer.finish()
        finally:
            self._file.close()


_T_S, _K = SAMPLE_INDEX["t_s"], SAMPLE_INDEX["k"]
_TIMING = tuple(
    (name, SAMPLE_INDEX[name])
    for name in ("lateness_us", "cycle_us", "read_us", "law_us", "write_us", "publish_us")
)
"""The per-cycle timings summarised in /tank/stats, with their place in a sample tuple."""


class LogSink(Protocol):
    """What the loop, the console and the summary use of a publisher: ``Publisher``
    (lock-step inline, or a writer thread) or ``log.writerprocess.RingPublisher``."""

    phase: LoopPhase
    wall0_ns: int
    period_ns: int
    dropped: int
    """Samples refused by a full log queue (the loop went on: counted, never waited)."""
    lost: int
    """Samples a dead log writer never wrote (known at ``close``)."""
    latest: tuple[Any, ...] | None
    recent_events: deque[Event]
    kept: list[tuple[Any, ...]] | None

    @property
    def failed(self) -> str | None: ...

    @property
    def latest_stats(self) -> Stats | None: ...

    @property
    def log(self) -> RunLog | None: ...

    def sample(self, item: tuple[Any, ...]) -> None: ...

    def event(
        self, t_s: float, kind: str, message: str, details: dict[str, Any] | None = None
    ) -> None: ...

    def share(self, setpoint_pct: float, manual_u_v: float, alarms: Sequence[str]) -> None: ...

    def start(self) -> None: ...

    def close(self) -> None: ...


class Publisher:
    """The loop's only way to the log and the console. Never blocks in real time."""

    def __init__(
        self,
        log: RunLog | None,
        *,
        wall0_ns: int,
        period_ns: int,
        capacity: int,
        threaded: bool,
        interval_s: float = 0.02,
        chunk_interval_s: float = 1.0,
        stats_interval_s: float = 1.0,
        keep: bool = False,
    ):
        self.log = log
        self.wall0_ns = wall0_ns
        self.period_ns = period_ns
        self.capacity = capacity
        self.threaded = threaded
        self.interval_s = interval_s
        self.chunk_interval_s = chunk_interval_s
        self.stats_interval_s = stats_interval_s
        self.phase = LoopPhase()
        """Set by the loop: the writer drains in the quiet part of a period."""
        self._buf: deque[Any] = deque()
        self.dropped = 0
        self.failed: str | None = None
        self.latest: tuple[Any, ...] | None = None
        """The newest sample, for the console (replaced, never mutated)."""
        self.recent_events: deque[Event] = deque(maxlen=200)
        self.samples_written = 0
        self.kept: list[tuple[Any, ...]] | None = [] if keep else None
        """With keep=True every sample tuple is also kept in memory (studies, tests)."""
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._flush_after_s = max(0.9 * chunk_interval_s - 2.0 * interval_s, interval_s)
        self._unflushed_since: float | None = None
        """Monotonic time the oldest message not yet flushed entered the chunk."""
        self._misses = 0
        self._win: dict[str, list[float]] = {name: [] for name, _ in _TIMING}
        self._win_start_s = 0.0
        self._win_samples = 0
        self._dropping = False

    # --- loop side (hot) ---------------------------------------------------------------------

    def sample(self, item: tuple[Any, ...]) -> None:
        self.latest = item
        buf = self._buf
        if self.threaded:
            if len(buf) >= self.capacity:
                self.dropped += 1
                if not self._dropping:
                    self._dropping = True
                    self.event(item[_T_S], "dropped", "log queue full: samples are being dropped")
                return
            if self._dropping:
                self._dropping = False
            buf.append(item)
        else:
            buf.append(item)
            if len(buf) >= INLINE_BATCH:
                self.drain()

    def event(
        self, t_s: float, kind: str, message: str, details: dict[str, Any] | None = None
    ) -> None:
        ev = Event(t_s, kind, message, details or {})
        self.recent_events.append(ev)
        self._buf.append(ev)

    def share(self, setpoint_pct: float, manual_u_v: float, alarms: Sequence[str]) -> None:
        """The operator state a console in another process shows (``RingPublisher``); here
        the console reads the runtime itself."""

    # --- writer side --------------------------------------------------------------------------

    def feed(self, items: Iterable[Any]) -> None:
        """Queue samples and events read from elsewhere (the log writer process's rings)."""
        self._buf.extend(items)

    def start(self) -> None:
        if self.threaded and self._thread is None:
            self._thread = threading.Thread(target=self._run, name="tankctl-log", daemon=True)
            self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(self.phase.delay_s(self.interval_s)):
            self.drain()
        self.drain()

    def drain(self) -> None:
        buf = self._buf
        n = len(buf)
        if self.failed is not None:
            return
        log = self.log
        try:
            if n and log is not None and self._unflushed_since is None:
                self._unflushed_since = time.monotonic()
            for _ in range(n):
                item = buf.popleft()
                if isinstance(item, Event):
                    if item.kind == "overrun":  # the loop's own count, not a gap in k
                        missed = item.details.get("missed")
                        self._misses += missed if isinstance(missed, int) else 0
                    if log is not None:
                        log.event(self.wall0_ns + s_to_ns(item.t_s), item)
                    continue
                self._account(item)
                if self.kept is not None:
                    self.kept.append(item)
                if log is not None:
                    log.sample(self.wall0_ns + item[_K] * self.period_ns, Sample(*item))
                self.samples_written += 1
            since = self._unflushed_since
            if since is not None and (
                not self.threaded or time.monotonic() - since >= self._flush_after_s
            ):
                self._unflushed_since = None
                assert log is not None
                log.flush()
        except OSError as exc:
            self.failed = f"cannot write the log: {exc.strerror or exc}"
            buf.clear()

    def _account(self, item: tuple[Any, ...]) -> None:
        """Per-second loop statistics, computed here so the loop does not pay for them.
        Missed deadlines come from the loop's overrun events (``drain``), not from gaps in
        k: a sample dropped from a full queue leaves a gap too."""
        t_s = item[_T_S]
        if t_s - self._win_start_s >= self.stats_interval_s and self._win_samples:
            self._emit_stats(t_s)
        win = self._win
        for name, i in _TIMING:
            win[name].append(item[i])
        self._win_samples += 1

    def _emit_stats(self, t_s: float) -> None:
        win = self._win
        stats = Stats(
            t_s=t_s,
            window_s=t_s - self._win_start_s,
            samples=self._win_samples,
            lateness_us=_percentiles(win["lateness_us"]),
            read_us=_percentiles(win["read_us"]),
            law_us=_percentiles(win["law_us"]),
            write_us=_percentiles(win["write_us"]),
            cycle_us=_percentiles(win["cycle_us"]),
            publish_us=_percentiles(win["publish_us"]),
            misses=self._misses,
            dropped=self.dropped,
            queue_depth=len(self._buf),
        )
        self.latest_stats = stats
        if self.log is not None:
            self.log.stats(self.wall0_ns + s_to_ns(t_s), stats)
        for values in win.values():
            values.clear()
        self._win_start_s = t_s
        self._win_samples = 0

    latest_stats: Stats | None = None

    @property
    def misses(self) -> int:
        """Deadlines the loop missed so far, from its overrun events (writer side)."""
        return self._misses

    lost = 0
    """Samples that never reached the file with a dead writer (``RingPublisher``); an
    in-process writer dies with the loop."""

    def close(self) -> None:
        """Drain everything, write the last stats and finish the file."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10.0)
        self.drain()
        if self._win_samples and self.failed is None:
            try:
                self._emit_stats(self.last_t_s())
            except OSError as exc:
                self.failed = f"cannot write the log: {exc.strerror or exc}"
        if self.log is not None:
            try:
                self.log.finish()
            except OSError as exc:
                self.failed = self.failed or f"cannot finish the log: {exc.strerror or exc}"
                raise LogError(self.failed) from None

    def last_t_s(self) -> float:
        """Run time just after the newest sample (for an event of the writer side)."""
        return self.latest[_T_S] + self.period_ns / 1e9 if self.latest else self._win_start_s
