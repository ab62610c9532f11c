"""Terminal checks shared by the console and the supervisor (no terminal state changed here)."""

from __future__ import annotations

import os
import sys
from typing import Any


def is_foreground(fd: int) -> bool:
    """True when this process may use the terminal on ``fd`` (always on Windows)."""
    foreground = True
    if sys.platform != "win32":
        try:
            foreground = os.tcgetpgrp(fd) == os.getpgrp()
        except OSError:
            foreground = False
    return foreground


def tty_fd(stream: Any) -> int | None:
    """The file descriptor of ``stream`` if it is a terminal, else None."""
    try:
        fd = int(stream.fileno())
    except (AttributeError, OSError, ValueError):
        return None
    return fd if os.isatty(fd) else None
