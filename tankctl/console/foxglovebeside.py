"""``--foxglove`` in the log writer process: no thread of it in the loop's process.

The loop's process binds the relay's listening socket before the run (a bad or
taken address is one usage line, exit 2, before the log and the rig:
``bind_relay``) and hands it to the writer process with the log's file
(``core.spawn``). There ``FoxgloveBeside`` — a ``log.writerprocess.WriterView``
around the status lines or the console — starts the SDK server and the relay
on that socket and feeds every drain to the stream (``FoxgloveStream.publish``).
Relay problems become events in the log, written by the writer itself.

A failure to start the stream in the writer (the SDK refuses to start) is one
``foxglove`` event; the run goes on without it, as a dead console does.
"""

from __future__ import annotations

import contextlib
import socket
from dataclasses import dataclass
from typing import Any

from tankctl.console.foxglove import FoxgloveStream, load_sdk
from tankctl.core.errors import UsageError
from tankctl.log.writerprocess import CommandSink, Drained, WriterView


def bind_relay(host: str, port: int) -> socket.socket:
    """The relay's socket, bound and listening (port 0: a free one); one usage line if
    the address cannot be had. The SDK is checked here too, before the run."""
    load_sdk()
    try:
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        sock = socket.socket(family, socket.SOCK_STREAM)
    except OSError as exc:
        raise UsageError(f"--foxglove {host}:{port}: {exc.strerror or exc}") from None
    try:
        if hasattr(socket, "SO_REUSEADDR") and not hasattr(socket, "SO_EXCLUSIVEADDRUSE"):
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # POSIX: TIME_WAIT
        sock.bind((host, port))
        sock.listen(64)
    except (OSError, OverflowError) as exc:
        sock.close()
        why = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
        raise UsageError(f"--foxglove {host}:{port}: {why}") from None
    sock.setblocking(False)
    return sock


@dataclass(frozen=True)
class FoxgloveSpec:
    """What the writer process needs to serve the stream (pickled to it)."""

    host: str
    port: int
    sock_token: int
    """The bound socket's ``fileno()``: a descriptor (POSIX) or handle (Windows), the same
    number in the writer process (``core.spawn.python_module``)."""
    family: int
    gains_name: str
    backend: str
    description: str


class FoxgloveBeside:
    """A ``WriterView``: the Foxglove stream beside ``inner`` (status lines or console).
    Pickled to the writer process; its socket is not (``handed_sockets``: inherited)."""

    def __getstate__(self) -> dict[str, Any]:
        return {k: v for k, v in vars(self).items() if k != "handed_sockets"}

    def __init__(self, inner: WriterView, spec: FoxgloveSpec, sock: socket.socket) -> None:
        """``sock``: the bound socket in the loop's process, handed to the writer's."""
        self.inner = inner
        self.spec = spec
        self.handed_sockets = (sock,)
        self.stream: FoxgloveStream | None = None
        self.log_event: Any = None
        """``log_event(kind, message)``: the writer's own log (``log.writerbody``)."""

    def begin(self, commands: CommandSink) -> int | None:
        spec = self.spec
        try:
            sock = socket.socket(spec.family, socket.SOCK_STREAM, fileno=spec.sock_token)
            stream = FoxgloveStream(
                host=spec.host,
                port=spec.port,
                sock=sock,
                gains_name=spec.gains_name,
                backend=spec.backend,
                description=spec.description,
            )
            stream.report = self._report
            stream.open()
            self.stream = stream
        except Exception as exc:  # the run goes on without the stream; the log says why
            self._report("foxglove", f"the Foxglove stream did not start: {exc}")
        return self.inner.begin(commands)

    def _report(self, kind: str, message: str) -> None:
        if self.log_event is not None:
            self.log_event(kind, message)

    def on_input(self) -> bool:
        return self.inner.on_input()

    def drained(self, drained: Drained) -> None:
        if self.stream is not None:
            try:
                self.stream.publish(drained)
            except Exception as exc:
                self._report("foxglove", f"the Foxglove stream stopped: {exc}")
                self._stop_stream()
        self.inner.drained(drained)

    def end(self) -> None:
        self._stop_stream()
        self.inner.end()

    def _stop_stream(self) -> None:
        stream, self.stream = self.stream, None
        if stream is not None:
            with contextlib.suppress(Exception):
                stream.stop()
