"""The virtual tank's heartbeat relay as seen from outside the loop process.

The relay K1 is hardware: it drops when the edges stop, whether the loop process
hangs, is frozen or is killed with its supervisor, and nobody is left to say so.
Next to the output register (``--sim-ao PATH``), ``PATH.relay`` holds the
``CLOCK_MONOTONIC`` time of the last heartbeat edge and the relay's timeout in wall
time, so a test or an operator can tell, from any process and after every process
is gone, what the pump sees: the register's voltage while the relay holds, 0 V
after ``last edge + timeout`` (``pump_v``).

Layout (32 bytes, little-endian): magic ``TKHB``, version, edges, last edge
``time.monotonic_ns()``, timeout ns of wall time (0: not a real-time run, e.g.
lock-step, where wall time says nothing). Each field is one aligned 8-byte store.
"""

from __future__ import annotations

import mmap
import os
import struct
import time
from pathlib import Path
from typing import NamedTuple

from tankctl.core.mapped import map_existing

MAGIC = b"TKHB"
VERSION = 1
_LAYOUT = struct.Struct("<4sIQqq")
SIZE = _LAYOUT.size
_BODY = struct.Struct("<Qq")
_BODY_AT = 8
_TIMEOUT = struct.Struct("<q")
_TIMEOUT_AT = 24


class RelayFileError(OSError):
    pass


class RelaySnapshot(NamedTuple):
    edges: int
    last_edge_ns: int
    """time.monotonic_ns() of the last edge."""
    timeout_ns: int
    """The relay's timeout in wall time; 0 when the run was not in real time."""

    def held(self, now_ns: int | None = None) -> bool | None:
        """Does the relay hold at ``now_ns`` (monotonic)? None: not a real-time run."""
        if not self.timeout_ns:
            return None
        now = time.monotonic_ns() if now_ns is None else now_ns
        return now < self.last_edge_ns + self.timeout_ns


def relay_path(register: Path) -> Path:
    return register.with_name(register.name + ".relay")


class RelayFile:
    def __init__(self, path: Path, mapped: mmap.mmap, fd: int):
        self.path = path
        self._mm = mapped
        self._fd = fd

    @classmethod
    def create(cls, path: Path, timeout_ns: int) -> RelayFile:
        """A fresh file, armed now (opening the rig arms the relay)."""
        with open(path, "wb") as f:
            f.write(_LAYOUT.pack(MAGIC, VERSION, 0, time.monotonic_ns(), timeout_ns))
        mapped, fd = map_existing(path, SIZE, MAGIC, "relay file", RelayFileError)
        return cls(Path(path), mapped, fd)

    def edge(self) -> None:
        (edges,) = struct.unpack_from("<Q", self._mm, _BODY_AT)
        _BODY.pack_into(self._mm, _BODY_AT, edges + 1, time.monotonic_ns())

    def close(self) -> None:
        if not self._mm.closed:
            self._mm.close()
            os.close(self._fd)


def read_relay_file(path: Path) -> RelaySnapshot:
    mapped, fd = map_existing(path, SIZE, MAGIC, "relay file", RelayFileError)
    try:
        _, _, edges, last, timeout = _LAYOUT.unpack_from(mapped, 0)
    finally:
        mapped.close()
        os.close(fd)
    return RelaySnapshot(edges, last, timeout)
