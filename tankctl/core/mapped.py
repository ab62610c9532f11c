"""Small memory-mapped files shared between the loop and its supervisor (the sim's
output register, the heartbeat): map one that exists, checking its magic."""

from __future__ import annotations

import mmap
import os
from pathlib import Path


def map_existing(
    path: Path, size: int, magic: bytes, noun: str, error: type[OSError]
) -> tuple[mmap.mmap, int]:
    """Map the first ``size`` bytes of ``path`` read-write; returns (map, fd).

    Raises ``error`` with one line naming the file when it is missing, short or
    another kind of file."""
    article = "an" if noun[:1] in "aeiou" else "a"
    try:
        fd = os.open(path, os.O_RDWR)
    except FileNotFoundError:
        raise error(f"no {noun} at {path}") from None
    except OSError as exc:
        raise error(f"{noun} {path}: {exc.strerror}") from None
    try:
        if os.fstat(fd).st_size < size:
            raise error(f"{path} is not {article} {noun} (too short)")
        mapped = mmap.mmap(fd, size)
    except BaseException:
        os.close(fd)
        raise
    if mapped[: len(magic)] != magic:
        mapped.close()
        os.close(fd)
        raise error(f"{path} is not {article} {noun}")
    return mapped, fd
