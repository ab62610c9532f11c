"""``tankctl.follow(path)``: the samples and events of a run while it runs.

It follows the log of any run — ``tankctl run`` in a terminal, an API session, another
process — from the file alone (``tankctl.log.tail``): it reads, never writes, never
opens a rig and never talks to the loop. A sample is in the file within about 1 s of
its deadline (the writer closes a chunk at least once a second, docs/log-format.md);
following polls every ``poll_s`` (0.2 s), so a batch comes within about 1.2 s.

It ends (``Follow.end``) when:

- the log is finished (its footer is read): ``kind`` "finished", with the run's own
  reason and exit code from its STOPPED event. A run whose loop process was killed is
  finished by its supervisor (a new file renamed over the log): that file is read on
  from where the old one left off, and its reason says what happened;
- the log stopped growing for ``stall_s`` without a footer, and its writer is gone (the
  process named in the log's ``run`` metadata no longer exists) or cannot be seen
  (another host, Windows): ``kind`` "unfinished", saying so. While that process lives
  the log is waited on (a lock-step session can be quiet for as long as its user
  thinks);
- ``timeout_s`` passed: ``kind`` "timeout";
- the file became unreadable (shrank, not MCAP): ``kind`` "unreadable".
"""

from __future__ import annotations

import os
import platform
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from tankctl.core.errors import UsageError
from tankctl.log.read import RunData, UnreadableLogError
from tankctl.log.tail import LogTail

__all__ = ["START_WAIT_S", "Follow", "FollowEnd", "LogBatch", "follow"]

START_WAIT_S = 30.0
"""How long a log that does not exist yet, or has no ``run`` metadata yet, is waited for
(a run plans, then creates its log: seconds on a loaded machine)."""


@dataclass(frozen=True)
class FollowEnd:
    """Why following stopped."""

    kind: str
    """"finished", "unfinished", "timeout" or "unreadable"."""
    reason: str
    exit_code: int | None = None
    """The run's exit code when its log says (0 done, 1 fault, 130 interrupted)."""

    def __str__(self) -> str:
        return f"{self.kind}: {self.reason}"


@dataclass
class LogBatch:
    """New samples and events since the previous batch. ``batch["level_pct"]`` is a
    column; the columns and types are ``tankctl.read_run``'s."""

    samples: dict[str, np.ndarray]
    events: list[dict[str, Any]] = field(default_factory=list)
    stats: list[dict[str, Any]] = field(default_factory=list)
    log_times_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def __getitem__(self, column: str) -> np.ndarray:
        return self.samples[column]

    def __len__(self) -> int:
        return len(self.samples["t_s"])

    def __bool__(self) -> bool:
        return len(self) > 0 or bool(self.events) or bool(self.stats)

    @property
    def t_s(self) -> float:
        """Time of the newest sample (NaN: no sample in this batch)."""
        return float(self.samples["t_s"][-1]) if len(self) else float("nan")


def _empty_batch() -> LogBatch:
    from tankctl.log.read import sample_columns

    return LogBatch(sample_columns([]))


def process_alive(pid: int) -> bool | None:
    """True/False on POSIX; None where it cannot be told without side effects (Windows:
    ``os.kill`` there terminates)."""
    if sys.platform == "win32":
        return None
    else:  # an else (not a fall-through) that mypy --platform win32 skips
        return _posix_alive(pid)


def _posix_alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:  # a zombie is dead, only not yet reaped by its parent
        with open(f"/proc/{pid}/stat", "rb") as f:
            return f.read().rsplit(b")", 1)[-1].split()[0] != b"Z"
    except (OSError, IndexError):
        return True


class Follow:
    """An iterator of ``LogBatch`` over a log being written; ``end`` says why it stopped.
    ``poll()`` is the non-blocking step (what ``live_plot`` and a session call)."""

    def __init__(
        self,
        path: str | Path,
        *,
        timeout_s: float | None = None,
        poll_s: float = 0.2,
        stall_s: float = 10.0,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
        alive: Callable[[int], bool | None] = process_alive,
    ):
        for name, value in (("poll_s", poll_s), ("stall_s", stall_s), ("timeout_s", timeout_s)):
            if value is not None and not (value > 0 and np.isfinite(value)):
                raise UsageError(f"follow: {name} must be a finite number > 0, got {value}")
        self.path = Path(path)
        self.timeout_s, self.poll_s, self.stall_s = timeout_s, poll_s, stall_s
        self._clock, self._sleep, self._alive = clock, sleep, alive
        self._tail = LogTail(self.path)
        self._start = self._last_growth = clock()
        self.end: FollowEnd | None = None
        self.samples_read = 0
        self.events: list[dict[str, Any]] = []
        """Every event so far (the run's own: mode changes, setpoints, alarms, trips)."""
        self.last: RunData | None = None
        """The latest read (its ``metadata``, ``config`` and ``problems`` are the file's)."""
        self._tail_reason: str | None = None

    # --- what the log says about its run -----------------------------------------------------

    @property
    def metadata(self) -> dict[str, dict[str, str]]:
        return self.last.metadata if self.last is not None else {}

    @property
    def run(self) -> dict[str, str]:
        """The log's ``run`` metadata (controller, gains, period_s, pid, ...) once read."""
        return self.metadata.get("run", {})

    @property
    def config(self) -> dict[str, Any] | None:
        return self.last.config if self.last is not None else None

    def writer_alive(self) -> bool | None:
        """Is the process that runs the loop alive? None: cannot be told from here."""
        run = self.run
        if run.get("host") != platform.node():
            return None
        try:
            pid = int(run.get("pid", ""))
        except ValueError:
            return None
        return self._alive(pid)

    # --- following ---------------------------------------------------------------------------

    def poll(self) -> LogBatch:
        """What was added since the last poll (possibly nothing); sets ``end`` when the log
        ended. Never blocks."""
        if self.end is not None:
            return _empty_batch()
        now = self._clock()
        try:
            got = self._tail.read()
        except UnreadableLogError as exc:
            self._stop("unreadable", str(exc))
            return _empty_batch()
        batch = _empty_batch()
        if got.data is not None:
            self.last = got.data
            batch = LogBatch(
                got.data.samples, got.data.events, got.data.stats, got.data.log_times_ns
            )
            self.samples_read += len(batch)
            self.events.extend(batch.events)
        if got.grew or self._recovering():
            self._last_growth = now
        if got.data is not None:
            self._tail_reason = got.tail  # how the file ends, as of the last read of it
        if got.finished:
            code, reason = self._stopped()
            self._stop("finished", reason or "the log is finished", code)
        elif self.timeout_s is not None and now - self._start >= self.timeout_s:
            self._stop("timeout", f"no end of the run within {self.timeout_s:g} s")
        elif not self.run:
            if now - self._start >= START_WAIT_S:
                self._not_started()
        elif now - self._last_growth >= self.stall_s:
            self._stalled()
        return batch

    def _recovering(self) -> bool:
        """The supervisor is writing the finished copy of a killed run's log
        (``recover_in_place`` writes ``<log>.recovered.partial``, then renames)."""
        return self.path.with_name(self.path.name + ".recovered.partial").exists()

    def _not_started(self) -> None:
        if not self._tail.exists:
            raise UnreadableLogError(f"no log at {self.path} after {START_WAIT_S:g} s")
        self._stop("unfinished", f"no run metadata in the log after {START_WAIT_S:g} s")

    def _stalled(self) -> None:
        alive = self.writer_alive()
        _, stopped = self._stopped()
        quiet = f"no growth for {self.stall_s:g} s"
        ending = self._tail_reason or "the file ends without a footer"
        if alive and stopped is None:
            return  # a live writer with nothing to write (a session waiting for its user)
        if stopped is not None:
            why = f"the run stopped ({stopped}) but its log was not finished ({quiet})"
        elif alive is False:
            why = f"its writer is gone (process {self.run.get('pid')}) and {ending} ({quiet})"
        else:
            why = f"{ending} ({quiet}; its writer cannot be seen from here)"
        self._stop("unfinished", f"{why}; `tankctl log recover` finishes such a file")

    def _stopped(self) -> tuple[int | None, str | None]:
        """Exit code and reason of the run's STOPPED event, if the log has one yet."""
        for ev in reversed(self.events):
            details = ev.get("details") or {}
            if ev.get("kind") == "mode" and details.get("new") == "STOPPED":
                code = details.get("exit_code")
                message = str(ev.get("message", "")).removeprefix("STOPPED: ")
                return (code if isinstance(code, int) else None), message
        return None, None

    def _stop(self, kind: str, reason: str, code: int | None = None) -> None:
        self.end = FollowEnd(kind, reason, code)
        self._tail.close()

    def __iter__(self) -> Iterator[LogBatch]:
        try:
            while True:
                batch = self.poll()
                if batch:
                    yield batch
                if self.end is not None:
                    return
                self._sleep(self.poll_s)
        finally:
            if self.end is None:
                self.close()

    def close(self) -> None:
        """Stop following (the file is closed; ``end`` stays None if it had not ended)."""
        self._tail.close()

    def __enter__(self) -> Follow:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def follow(
    path: str | Path,
    *,
    timeout_s: float | None = None,
    poll_s: float = 0.2,
    stall_s: float = 10.0,
) -> Follow:
    """Follow the log at ``path`` while its run writes it::

        for batch in tankctl.follow("runs/now.mcap", timeout_s=600):
            print(batch.t_s, batch["level_pct"][-1])

    Each batch holds the samples (numpy columns, as ``read_run``) and events added since
    the previous one. A path that does not exist yet is waited for (``START_WAIT_S``).
    See the module doc for when it ends; ``.end`` says why."""
    return Follow(path, timeout_s=timeout_s, poll_s=poll_s, stall_s=stall_s)
