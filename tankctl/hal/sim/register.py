"""The virtual tank's analog output as a register outside the loop process.

A DAQ's AO holds its last voltage when the process that wrote it dies. The sim
backend models that with a small memory-mapped file: ``SimRig.write``/``safe``
store every output there, the loop's supervisor owns the file and writes 0 V
into it when the loop process dies, and a test (or an operator) can read what
the "pump" sees at any time, from any process.

Layout (48 bytes, little-endian): magic ``TKAO``, version, seqlock counter,
number of writes, u_v (float64), writer (1 loop, 2 supervisor), writer pid,
CLOCK_MONOTONIC time of the write in ns (system-wide, so comparable across
processes). A store is a seqlock: odd counter while writing, readers retry.

One run at a time: ``claim`` takes an exclusive ``flock`` on the file before it
checks or writes it and holds it for the run (the descriptor is inherited by
the forked loop process). Two runs started at once on one register cannot both
pass: the second's ``flock`` fails, which is the check itself (no window between
a check and a create). Windows has no ``flock``: there the check is the pid the
register holds, which two runs started in the same instant can both pass.
"""

from __future__ import annotations

import mmap
import os
import struct
import sys
import time
from pathlib import Path
from typing import NamedTuple

from tankctl.core.mapped import map_existing

MAGIC = b"TKAO"
VERSION = 1
_LAYOUT = struct.Struct("<4sIQQdIIQ")
SIZE = _LAYOUT.size
_SEQ = struct.Struct("<Q")
_SEQ_AT = 8
_BODY = struct.Struct("<QdIIQ")
_BODY_AT = 16

LOOP = 1
SUPERVISOR = 2
WRITERS = {0: "nobody", LOOP: "loop", SUPERVISOR: "supervisor"}


class RegisterError(OSError):
    pass


def _fresh() -> bytes:
    """A register at 0 V, no writes, the creator's pid as the writer (another run sees it
    as held)."""
    return _LAYOUT.pack(MAGIC, VERSION, 0, 0, 0.0, 0, os.getpid(), time.monotonic_ns())


class Snapshot(NamedTuple):
    writes: int
    u_v: float
    writer: int
    pid: int
    t_ns: int
    """time.monotonic_ns() of the store."""

    @property
    def writer_name(self) -> str:
        return WRITERS.get(self.writer, str(self.writer))


class OutputRegister:
    """One mapped register file. ``create`` (the owner) or ``attach`` (the loop)."""

    def __init__(self, path: Path, mapped: mmap.mmap, fd: int):
        self.path = path
        self._mm = mapped
        self._fd = fd
        self._pid = os.getpid()

    @classmethod
    def create(cls, path: Path) -> OutputRegister:
        """A fresh register at 0 V. An existing file is replaced only if it is a register."""
        path = Path(path)
        if path.exists() and path.stat().st_size > 0:
            with open(path, "rb") as f:
                if f.read(4) != MAGIC:
                    raise RegisterError(f"{path} exists and is not an output register")
        with open(path, "wb") as f:
            f.write(_fresh())
        return cls.attach(path)

    @classmethod
    def attach(cls, path: Path) -> OutputRegister:
        """Map an existing register (the loop side)."""
        path = Path(path)
        mapped, fd = map_existing(path, SIZE, MAGIC, "output register", RegisterError)
        return cls(path, mapped, fd)

    def store(self, u_v: float, writer: int = LOOP) -> None:
        mm = self._mm
        # even base: a writer killed mid-store leaves the counter odd; the next store mends it
        base = _SEQ.unpack_from(mm, _SEQ_AT)[0] & ~1
        (writes,) = _SEQ.unpack_from(mm, _BODY_AT)
        _SEQ.pack_into(mm, _SEQ_AT, base + 1)
        _BODY.pack_into(mm, _BODY_AT, writes + 1, u_v, writer, self._pid, time.monotonic_ns())
        _SEQ.pack_into(mm, _SEQ_AT, base + 2)

    def read(self) -> Snapshot:
        mm = self._mm
        for _ in range(10_000):
            (before,) = _SEQ.unpack_from(mm, _SEQ_AT)
            body = _BODY.unpack_from(mm, _BODY_AT)
            (after,) = _SEQ.unpack_from(mm, _SEQ_AT)
            if before == after and not before & 1:
                return Snapshot(*body)
        return Snapshot(*body)  # a writer died mid-store: its torn value is all there is

    def close(self) -> None:
        if not self._mm.closed:
            self._mm.close()
            os.close(self._fd)

    def __enter__(self) -> OutputRegister:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class RegisterInUseError(RegisterError):
    """Another live process holds the register's lock (another run's pump output)."""


class RegisterClaim:
    """An exclusive ``flock`` on a register file, held until ``close`` (or the end of the
    process and of every fork that inherited it). The file may be new and empty."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self._fd: int | None = None
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise RegisterError(f"{self.path}: {exc.strerror or exc}") from None
        if sys.platform != "win32":
            import fcntl

            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise RegisterInUseError(f"{self.path}: in use by another run") from None
            except OSError:  # a file system without locks: the pid check is what is left
                pass
        self._fd = fd
        try:
            if os.fstat(fd).st_size == 0:  # new: a register at 0 V, held by this process
                os.write(fd, _fresh())
        except OSError as exc:
            self.close()
            raise RegisterError(f"{self.path}: {exc.strerror or exc}") from None

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __del__(self) -> None:
        self.close()


def read_register(path: Path) -> Snapshot:
    with OutputRegister.attach(path) as reg:
        return reg.read()
