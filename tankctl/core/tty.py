"""Terminal checks shared by the console and the supervisor (no terminal state changed here)."""

from __future__ import annotations

import os
from typing import Any


def is_foreground(fd: int) -> bool:
    """True when this process may use the terminal on ``fd`` (always on Windows)."""
    if not hasattr(os, "tcgetpgrp"):
        return True
    try:
        return os.tcgetpgrp(fd) == os.getpgrp()
    except OSError:
        return False


def tty_fd(stream: Any) -> int | None:
    """The file descriptor of ``stream`` if it is a terminal, else None."""
    try:
        fd = int(stream.fileno())
    except (AttributeError, OSError, ValueError):
        return None
    return fd if os.isatty(fd) else None
