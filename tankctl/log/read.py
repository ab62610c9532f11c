"""Reading a run log back: the one reader path of every log command.

``read_run`` gives the samples as numpy columns, the events, the stats, the
``run`` metadata and the resolved config. It reads the file in one pass
through ``tankctl.log.scan`` (damaged chunks skipped, decompression bounded),
checks every message against its schema (the ``msgspec`` types in
``tankctl.log.schema``: a sample that is not an object, lacks a field, has a
list where a number goes or a number out of range is skipped and counted, and so
is one whose ``t_s`` or ``k`` does not move forward), and reads the
``config.yaml`` attachment with tankctl's hardened YAML parser (no tags, no
aliases, bounded size), never an unsafe loader. ``RunData.problems`` says what
was skipped; ``report_damage`` turns that into the one line a command prints.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tankctl.core.errors import TankctlError
from tankctl.log.scan import Damage, NotMcap, scan
from tankctl.log.schema import EVENT_TOPIC, SAMPLE_FIELDS, SAMPLE_TOPIC, STATS_TOPIC

_INT64 = 2**63
MAX_SAMPLES = 20_000_000
"""Samples kept from one file (~3 GB of columns; 55 h at 100 Hz): the rest are counted."""
EXIT_DAMAGED = 1
"""A command that read a damaged but partly readable file ends with this code."""


class UnreadableLogError(TankctlError):
    """The file is not a readable run log at all (exit 2)."""

    exit_code = 2


@dataclass
class RunData:
    path: Path
    samples: dict[str, np.ndarray]
    """Sample columns by field name; text fields are object arrays; null -> NaN."""
    events: list[dict[str, Any]]
    stats: list[dict[str, Any]]
    metadata: dict[str, dict[str, str]]
    config: dict[str, Any] | None
    log_times_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    complete: bool = True
    """False when the file had no summary (killed writer) or was damaged."""
    damage: Damage = field(default_factory=Damage)
    bad_messages: dict[str, int] = field(default_factory=dict)
    """Messages skipped because they did not match their schema, by topic."""
    problems: list[str] = field(default_factory=list)
    """One short line per kind of problem found (empty for a clean file)."""

    @property
    def run(self) -> dict[str, str]:
        return self.metadata.get("run", {})

    @property
    def period_s(self) -> float:
        try:
            value = float(self.run.get("period_s", "0.1"))
        except ValueError:
            return 0.1
        return value if 1e-4 <= value <= 3600 else 0.1

    skipped_backwards: int = 0
    """Samples skipped because their t_s or k did not move forward."""

    @property
    def damaged(self) -> bool:
        return self.damage.damaged or bool(self.bad_messages) or self.skipped_backwards > 0

    def __len__(self) -> int:
        return len(self.samples.get("t_s", ()))


def _column_kinds() -> dict[str, tuple[str, bool]]:
    """Field → (numpy kind, nullable), from the Sample type itself (no field list here)."""
    import types
    import typing

    from tankctl.log.schema import Sample

    hints = typing.get_type_hints(Sample)
    kinds = {}
    for name in SAMPLE_FIELDS:
        tp = hints[name]
        nullable = False
        if typing.get_origin(tp) in (typing.Union, types.UnionType):
            args = [a for a in typing.get_args(tp) if a is not type(None)]
            nullable, tp = len(args) < len(typing.get_args(tp)), args[0]
        kind = {float: "f", int: "i", bool: "b"}.get(tp, "O")
        kinds[name] = (kind, nullable)
    return kinds


_DTYPES = {"f": float, "i": np.int64, "b": bool, "O": object}


def _column(values: list[Any], kind: str) -> np.ndarray:
    if kind == "f":
        return np.array([np.nan if v is None else v for v in values], dtype=float)
    return np.array(values, dtype=_DTYPES[kind])


def sample_columns(rows: list[dict[str, Any]]) -> dict[str, np.ndarray]:
    """Rows as dicts (the simulator's) → columns, typed from the schema."""
    return {
        name: _column([r.get(name) for r in rows], kind)
        for name, (kind, _) in _column_kinds().items()
    }


class _Columns:
    """Validated samples in blocks of numpy columns (a list of floats per field would
    cost ~30 bytes a value; a block is 8)."""

    BLOCK = 8192

    def __init__(self) -> None:
        self.kinds = _column_kinds()
        self.rows: list[tuple[Any, ...]] = []
        self.times: list[int] = []
        self.blocks: list[dict[str, np.ndarray]] = []
        self.time_blocks: list[np.ndarray] = []
        self.count = 0
        self._text: dict[str, str] = {}

    def add(self, sample: Any, log_time: int) -> None:
        row = tuple(getattr(sample, name) for name in SAMPLE_FIELDS)
        self.rows.append(row)
        self.times.append(log_time)
        self.count += 1
        if len(self.rows) >= self.BLOCK:
            self.flush()

    def flush(self) -> None:
        if not self.rows:
            return
        text = self._text
        block = {}
        for i, (name, (kind, _)) in enumerate(self.kinds.items()):
            values = [row[i] for row in self.rows]
            if kind == "O":  # one str object per distinct value ("AUTO" × 300k)
                values = [text.setdefault(v, v) if isinstance(v, str) else v for v in values]
            block[name] = _column(values, kind)
        self.blocks.append(block)
        self.time_blocks.append(np.array(self.times, dtype=np.int64))
        self.rows, self.times = [], []

    def result(self) -> tuple[dict[str, np.ndarray], np.ndarray]:
        self.flush()
        if not self.blocks:
            empty = {name: np.zeros(0, dtype=_DTYPES[k]) for name, (k, _) in self.kinds.items()}
            return empty, np.zeros(0, dtype=np.int64)
        cols = {name: np.concatenate([b[name] for b in self.blocks]) for name in self.kinds}
        return cols, np.concatenate(self.time_blocks)


def read_run(path: str | Path) -> RunData:
    """The whole log, validated. Raises ``TankctlError`` (one line, exit 2) for a file
    that is not a readable MCAP log at all."""
    path = Path(path)
    if not path.is_file():
        raise UnreadableLogError(f"no such log: {path}")
    try:
        with open(path, "rb") as f:
            out = _Collector()
            try:
                for record in scan(f, out.damage):
                    out.record(record)
            except NotMcap:
                raise UnreadableLogError(
                    f"{path}: not a readable MCAP log (not an MCAP file)"
                ) from None
    except OSError as exc:
        raise UnreadableLogError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except MemoryError:
        raise UnreadableLogError(f"{path}: too large to read into memory") from None
    return out.result(path)


def read_log(path: str | Path, command: str) -> RunData:
    """``read_run`` for a command: prints the one line saying what was skipped, and
    refuses (one line, exit 2) a log with no valid sample. The command ends with
    ``exit_code(its own code, data)``."""
    try:
        data = read_run(path)
    except TankctlError as exc:
        raise UnreadableLogError(str(exc)) from None
    if len(data) == 0:
        why = f" ({'; '.join(data.problems)})" if data.problems else ""
        raise UnreadableLogError(f"{data.path}: no valid samples{why}: nothing to {command}")
    report_damage(data, command)
    return data


def exit_code(code: int, *runs: RunData) -> int:
    """A command's code, at least EXIT_DAMAGED if one of its logs was damaged."""
    return max(code, EXIT_DAMAGED) if any(d.damaged for d in runs) else code


def report_damage(data: RunData, command: str) -> int:
    """Print the one line saying what was skipped (if anything) to stderr; the exit code
    the command should end with: EXIT_DAMAGED for a damaged file, else 0."""
    if not data.problems:
        return 0
    print(f"tankctl {command}: {data.path}: {'; '.join(data.problems)}", file=sys.stderr)
    return EXIT_DAMAGED if data.damaged else 0


class _Collector:
    """Records by kind as they come, validated, then one RunData."""

    def __init__(self) -> None:
        import msgspec

        from tankctl.log.schema import Event, Sample, Stats, reading_type

        self.damage = Damage()
        self.columns = _Columns()
        self.events: list[dict[str, Any]] = []
        self.stats: list[dict[str, Any]] = []
        self.metadata: dict[str, dict[str, str]] = {}
        self.config: Any = None
        self.config_problem: str | None = None
        self.topics: dict[int, str] = {}
        self.bad: dict[str, int] = {}
        self.over_limit = 0
        self.backwards = 0
        self._int_fields = [n for n, (kind, _) in self.columns.kinds.items() if kind == "i"]
        self._last: tuple[float, int] | None = None
        self._decoders: dict[str, Any] = {
            SAMPLE_TOPIC: msgspec.json.Decoder(reading_type(Sample)),
            EVENT_TOPIC: msgspec.json.Decoder(reading_type(Event)),
            STATS_TOPIC: msgspec.json.Decoder(reading_type(Stats)),
        }
        self._to_builtins = msgspec.to_builtins

    def record(self, record: Any) -> None:
        from mcap.records import Attachment, Channel, Message, Metadata

        if not self.topics and self.damage.headless:  # its channels were in the lost start
            from tankctl.log.schema import LOG_CHANNELS

            self.topics = {i: topic for i, (topic, _) in enumerate(LOG_CHANNELS, 1)}
        if isinstance(record, Message):
            topic = self.topics.get(record.channel_id)
            if topic is not None:
                self.message(topic, record)
        elif isinstance(record, Channel):
            self.topics.setdefault(record.id, record.topic)
        elif isinstance(record, Metadata):
            self.metadata[record.name] = dict(record.metadata)
        elif isinstance(record, Attachment) and record.name == "config.yaml":
            self.attachment(record.data)

    def _skip(self, topic: str) -> None:
        self.bad[topic] = self.bad.get(topic, 0) + 1

    def message(self, topic: str, message: Any) -> None:
        decoder = self._decoders.get(topic)
        if decoder is None:
            return  # another topic: not ours to judge
        try:
            value = decoder.decode(message.data)
        except Exception:  # ValidationError, DecodeError, RecursionError (100k-deep JSON)
            self._skip(topic)
            return
        if topic == SAMPLE_TOPIC:
            if any(not -_INT64 <= getattr(value, name) < _INT64 for name in self._int_fields):
                self._skip(topic)  # JSON integers have no size; a column of int64 has
                return
            t_s, k = value.t_s, value.k
            if self._last is not None and not (t_s > self._last[0] and k > self._last[1]):
                self.backwards += 1  # time must move forward (a constant t_s divides by 0)
                return
            if self.columns.count >= MAX_SAMPLES:
                self.over_limit += 1
                return
            self._last = (t_s, k)
            self.columns.add(value, message.log_time)
        elif topic == EVENT_TOPIC:
            self.events.append(self._to_builtins(value))
        else:
            self.stats.append(self._to_builtins(value))

    def attachment(self, data: bytes) -> None:
        from tankctl.core.errors import ConfigError
        from tankctl.core.yamlsafe import parse_yaml

        try:
            config = parse_yaml(data.decode("utf-8"), "config.yaml")
        except (ConfigError, UnicodeDecodeError) as exc:
            self.config_problem = f"config.yaml attachment not read ({exc})"[:160]
            return
        if isinstance(config, dict):
            self.config = config
        else:
            self.config_problem = "config.yaml attachment is not a mapping"

    def take(self, path: Path) -> RunData:
        """What was collected since the last ``take``, as a ``RunData`` whose metadata,
        config and problem counts are the whole file's so far; collecting goes on (the
        order checks too). For a log read as it grows (``tankctl.log.tail``)."""
        data = self.result(path)
        self.columns = _Columns()
        self.events, self.stats = [], []
        return data

    def result(self, path: Path) -> RunData:
        samples, times = self.columns.result()
        damage = self.damage
        problems = []
        if damage.damaged:
            problems.append(damage.describe())
        bad = sum(self.bad.values())
        if bad:
            topics = ", ".join(f"{n} {t}" for t, n in self.bad.items())
            problems.append(f"{bad} message(s) that do not match their schema skipped ({topics})")
        if self.backwards:
            problems.append(f"{self.backwards} samples whose t_s or k did not move forward skipped")
        if self.over_limit:
            problems.append(f"{self.over_limit} samples past the first {MAX_SAMPLES} not read")
        if self.config_problem:
            problems.append(self.config_problem)
        return RunData(
            path=path,
            samples=samples,
            events=self.events,
            stats=self.stats,
            metadata=self.metadata,
            config=self.config,
            log_times_ns=times,
            complete=damage.finished and not damage.damaged,
            damage=damage,
            bad_messages=dict(self.bad),
            problems=problems,
            skipped_backwards=self.backwards,
        )
