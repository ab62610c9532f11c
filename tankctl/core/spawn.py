"""Start ``python -m MODULE`` with some open files handed over, the same on every OS.

The loop's process starts its helpers (the log writer, the command reader) as
fresh interpreters, never as forks (docs/architecture.md, "Processes"): what a
helper needs comes through the shared block (``core.sharedmem``), and an open
file it must keep using (the log, with its lock) is handed over as such, so it
is the same open file in both processes:

- POSIX: the descriptor is passed (``pass_fds``) and keeps its number;
- Windows: the file's handle is made inheritable and listed alone in the child's
  handle list; the child opens a descriptor on it (``adopt``).

``token(fd)`` is what the child is told; ``adopt(token)`` turns it back into a
descriptor there.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any


def token(fd: int) -> int:
    """What the child gets for descriptor ``fd`` (its number; on Windows its handle)."""
    if sys.platform == "win32":
        import msvcrt

        handle: int = msvcrt.get_osfhandle(fd)
        return handle
    else:
        return fd


def adopt(tok: int, flags: int = os.O_RDWR) -> int:
    """In the child: the descriptor for a ``token`` its parent passed."""
    if sys.platform == "win32":
        import msvcrt

        fd: int = msvcrt.open_osfhandle(tok, flags | os.O_BINARY)  # no newline translation
        return fd
    else:
        return tok


def python_module(
    module: str,
    args: Sequence[str] = (),
    *,
    keep: Sequence[int] = (),
    sockets: Sequence[socket.socket] = (),
    stdin: Any = None,
    stdout: Any = None,
) -> subprocess.Popen[bytes]:
    """``python -m module args`` with only the descriptors ``keep`` and the ``sockets``
    inherited (and the standard streams); a socket keeps its ``fileno()`` (a descriptor
    on POSIX, a handle on Windows) in the child. The child finds this tankctl even
    when it is not installed (its folder first on ``PYTHONPATH``), so it runs the same
    code as its parent."""
    env = dict(os.environ)
    root = str(Path(__file__).resolve().parents[2])  # the folder holding tankctl/
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH", "")) if p)
    cmd = [sys.executable, "-m", module, *args]
    if sys.platform == "win32":
        handles = [token(fd) for fd in keep] + [sock.fileno() for sock in sockets]
        for handle in handles:
            os.set_handle_inheritable(handle, True)
        info = subprocess.STARTUPINFO()
        if handles:
            info.lpAttributeList = {"handle_list": handles}
        return subprocess.Popen(
            cmd, env=env, stdin=stdin, stdout=stdout, startupinfo=info, close_fds=True
        )
    else:
        fds = (*keep, *(sock.fileno() for sock in sockets))
        return subprocess.Popen(cmd, env=env, stdin=stdin, stdout=stdout, pass_fds=fds)
