"""A small, really full file system for disk-full cases: a tmpfs of a few KiB mounted
for one test (needs root and mount rights; the test is skipped, with the reason, where
mounting is impossible)."""

from __future__ import annotations

import contextlib
import os
import subprocess
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest


@contextlib.contextmanager
def small_fs(parent: Path, size: str = "64k") -> Iterator[Path]:
    """A fresh tmpfs of ``size`` at a new folder under ``parent``; unmounted after."""
    where = parent / f"fs-{uuid.uuid4().hex[:8]}"
    where.mkdir()
    out = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    if out.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here ({out.stderr.strip() or 'not root'})")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], capture_output=True, check=False)


def fill(folder: Path, leave_bytes: int = 0) -> None:
    """Take the free bytes of ``folder``'s file system but ``leave_bytes`` (a filler file)."""
    st = os.statvfs(folder)
    want = max(0, st.f_bavail * st.f_frsize - leave_bytes)
    fd = os.open(folder / "filler", os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
    try:
        block = b"x" * 4096
        while want > 0:
            try:
                want -= os.write(fd, block[: min(want, len(block))])
            except OSError:
                break
    finally:
        os.close(fd)
