"""A log read while it is written: each ``read`` gives what was added since the last.

The writer appends whole records (a chunk of compressed messages, then its message
index) and closes a chunk at least once a second in real time (docs/log-format.md),
but the file may be seen between any two bytes: half a chunk, half a record header.
``tankctl.log.scan`` already reads a file whose writer stopped mid-write: it stops at
an incomplete last record and says where the last whole one ended. Here each read
resumes there, so a chunk is decoded once, when it is whole, and never misread while
it is being written. Messages go through ``read.py``'s validating collector, so a
growing log gives the same columns, events and checks as ``read_run``.

The supervisor finishes a killed run's log by writing a new file and renaming it over
the old one (``tankctl.log.recover.recover_in_place``). A read that finds another file
at the path starts on that one from its beginning and skips what it already gave
(samples up to the last ``k``, the events already counted).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import numpy as np

from tankctl.log.read import RunData, UnreadableLogError, _Collector
from tankctl.log.scan import MAGIC, NotMcap, scan


@dataclass
class TailRead:
    """One read of a growing log."""

    data: RunData | None
    """The new samples and events (same columns as ``read_run``); None: nothing yet."""
    size_bytes: int = 0
    grew: bool = False
    """The file is larger than at the last read, or another file took its place."""
    finished: bool = False
    """The footer was read: the writer finished the file."""
    replaced: bool = False
    """Another file is at the path now (read from its start, what was given skipped)."""
    tail: str | None = None
    """Why the read stopped before a footer (an incomplete last record), or None."""


@dataclass
class _Seen:
    last_k: int = -1
    events: int = 0
    skip_k: int = -1
    skip_events: int = 0
    problems: list[str] = field(default_factory=list)


class LogTail:
    """Follow one log file by path. ``read()`` never blocks and never writes."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._file: IO[bytes] | None = None
        self._id: tuple[int, int] | None = None
        self._collector = _Collector()
        self._pos: int | None = None
        self._size = 0
        self._seen = _Seen()
        self.finished = False

    @property
    def exists(self) -> bool:
        return self._file is not None or self.path.exists()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

    def _open(self) -> bool:
        """Open the path (again, if another file took its place); True if it is open."""
        try:
            st = os.stat(self.path)
        except OSError:
            return self._file is not None  # deleted: go on with the file we hold
        ident = (st.st_dev, st.st_ino)
        if self._file is not None and ident == self._id:
            return True
        try:
            f = open(self.path, "rb")  # noqa: SIM115 - held across reads, closed in close()
        except OSError:
            return self._file is not None
        replaced = self._file is not None
        self.close()
        self._file, self._id = f, ident
        if replaced:
            seen = self._seen
            seen.skip_k, seen.skip_events = seen.last_k, seen.events
            self._collector = _Collector()
            self._pos, self._size = None, 0
            self.finished = False
        return True

    def read(self) -> TailRead:
        """What the file holds beyond what earlier reads gave."""
        old_id = self._id
        if not self._open():
            return TailRead(None)
        assert self._file is not None
        replaced = old_id is not None and self._id != old_id
        f = self._file
        size = os.fstat(f.fileno()).st_size
        grew = replaced or size > self._size
        if size < self._size:
            raise UnreadableLogError(f"{self.path}: the file shrank ({self._size} → {size} bytes)")
        self._size = size
        if self.finished or size < len(MAGIC) or (not grew and self._pos is not None):
            return TailRead(None, size, grew, self.finished, replaced)
        damage = self._collector.damage
        damage.tail = None
        try:
            for record in scan(f, damage, self._pos):
                self._collector.record(record)
        except NotMcap:
            raise UnreadableLogError(f"{self.path}: not a readable MCAP log") from None
        self._pos = damage.good_bytes
        # The footer itself read, not only the closing bytes seen: everything before it is in.
        self.finished = damage.finished and damage.good_bytes + len(MAGIC) >= size
        data = self._collector.take(self.path)
        data = self._unseen(data)
        return TailRead(data, size, grew, self.finished, replaced, damage.tail)

    def _unseen(self, data: RunData) -> RunData:
        """Drop what an earlier file at this path already gave; note what is given."""
        seen = self._seen
        k = data.samples["k"]
        if seen.skip_k >= 0 and len(k):
            keep = k > seen.skip_k
            if not keep.all():
                data.samples = {name: col[keep] for name, col in data.samples.items()}
                data.log_times_ns = data.log_times_ns[keep]
        if seen.skip_events:
            drop = min(seen.skip_events, len(data.events))
            data.events = data.events[drop:]
            seen.skip_events -= drop
        if len(data.samples["k"]):
            seen.last_k = int(np.max(data.samples["k"]))
        seen.events += len(data.events)
        return data
