"""Named shared memory: one block a started interpreter attaches to by name.

The loop's process and the processes it starts (the log writer, the command
reader, the console's view) share the rings through a block each of them maps
by its name, so nothing depends on ``fork`` (docs/architecture.md, "Processes").

- POSIX: a file in ``/dev/shm`` (memory, not disk; the system's temp folder
  where there is no ``/dev/shm``), created exclusively, mode 0600, mapped shared.
  A name outlives its processes, so it is removed by whoever ends last
  (``unlink``: the loop at its close, the writer at its end, the supervisor after
  a crash); removing it does not unmap it from the processes that hold it.
- Windows: a named section of the paging file (``mmap`` with a tag name), which
  the system frees when its last process closes it: nothing to remove.

``multiprocessing.shared_memory`` would do the same but, before Python 3.13,
registers every attach with a resource tracker (a process more, and a block
removed when the first attacher ends).
"""

from __future__ import annotations

import contextlib
import mmap
import os
import secrets
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

PREFIX = "tankctl-shm-"


def shared_folder() -> str:
    """Where the blocks are, for messages."""
    return "a named section" if sys.platform == "win32" else str(_folder())


def _folder() -> Path:
    shm = Path("/dev/shm")
    return shm if shm.is_dir() and os.access(shm, os.W_OK) else Path(tempfile.gettempdir())


def block_name(owner_pid: int | None = None) -> str:
    """A fresh name with its owner's pid in it (so a supervisor can remove what a killed
    loop left: ``remove_owned``)."""
    pid = os.getpid() if owner_pid is None else owner_pid
    return f"{PREFIX}{pid}-{secrets.token_hex(6)}"


@dataclass
class SharedBlock:
    name: str
    size: int
    buf: mmap.mmap = field(repr=False)

    @classmethod
    def create(cls, size: int, name: str | None = None) -> SharedBlock:
        """A new zeroed block of ``size`` bytes, populated now (a page first touched by
        the loop would cost it a page fault)."""
        name = name or block_name()
        if sys.platform == "win32":
            return cls(name, size, mmap.mmap(-1, size, tagname=name))
        else:
            path = _folder() / name
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o600)
            try:
                os.ftruncate(fd, size)
                flags = mmap.MAP_SHARED | getattr(mmap, "MAP_POPULATE", 0)
                buf = mmap.mmap(fd, size, flags=flags)
            except BaseException:
                path.unlink(missing_ok=True)
                raise
            finally:
                os.close(fd)
            return cls(name, size, buf)

    @classmethod
    def attach(cls, name: str, size: int) -> SharedBlock:
        """The block another process created (OSError if it is gone or smaller)."""
        if not name.startswith(PREFIX) or any(c in name for c in "/\\"):
            raise OSError(f"not a tankctl shared block: {name!r}")
        if sys.platform == "win32":
            return cls(name, size, mmap.mmap(-1, size, tagname=name))
        else:
            fd = os.open(_folder() / name, os.O_RDWR)
            try:
                if os.fstat(fd).st_size < size:
                    raise OSError(f"shared block {name} is smaller than {size} bytes")
                buf = mmap.mmap(fd, size, flags=mmap.MAP_SHARED)
            finally:
                os.close(fd)
            return cls(name, size, buf)

    def unlink(self) -> None:
        """Remove the name (POSIX; the mapping stays valid where it is held)."""
        unlink(self.name)


def unlink(name: str) -> None:
    if sys.platform != "win32":
        with contextlib.suppress(OSError):
            (_folder() / name).unlink()
