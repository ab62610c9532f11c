"""One port for every Foxglove-protocol viewer: a WebSocket relay in front of the SDK.

The foxglove-sdk server (0.30) accepts only the ``foxglove.sdk.v1`` and
``foxglove.sdk.v1.1`` subprotocols; Foxglove Studio before the SDK, Lichtblick
and PlotJuggler offer ``foxglove.websocket.v1`` and get HTTP 400. Version 1 of
the two is the same protocol on the wire (the SDK renamed it), so this relay
listens on the user's port, accepts any of the three, opens the SDK server
(bound to 127.0.0.1 on a free port) with the matching SDK name and copies
frames both ways unchanged. docs/viewers.md lists which viewers connect.

It runs an asyncio loop in its own thread of the log writer process (never in
the loop's process): a few frames per channel at 25 Hz. What a client sends is
bounded, as a full log writer would stop the run (docs/hardening.md):

- a viewer's frame is at most ``MAX_VIEWER_FRAME_BYTES`` (the protocol's client
  messages are small JSON: subscribe, unsubscribe, ...); a bigger one closes that
  connection (1009) as soon as its header is read, before its payload is buffered;
  the SDK's frames at most ``MAX_SDK_FRAME_BYTES``, the SDK's own limit;
- at most ``MAX_VIEWERS`` viewers at once; one more is refused with HTTP 503;
- running out of file descriptors (or any other error of the relay's sockets)
  is logged once as an event through ``report``, never as a traceback: the
  relay's asyncio loop has its own exception handler and the ``websockets``
  logger used here does not reach the terminal. asyncio retries a failed
  ``accept`` a second later, so the relay serves again once descriptors are free.
"""

from __future__ import annotations

import asyncio
import contextlib
import errno
import logging
import socket
import threading
from collections.abc import Callable
from http import HTTPStatus
from typing import Any

SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1", "foxglove.sdk.v1.1")
"""What a viewer may offer, in the order preferred when it offers several."""
UPSTREAM = {"foxglove.websocket.v1": "foxglove.sdk.v1"}
"""The SDK's name for a viewer's subprotocol (others: the same name)."""
MAX_VIEWER_FRAME_BYTES = 1 << 20
"""A viewer's largest frame (its messages are small JSON; the SDK takes 16 MiB)."""
MAX_SDK_FRAME_BYTES = 16 << 20
"""The SDK server's own frame limit: nothing bigger comes from it."""
MAX_QUEUE = 4
"""Frames buffered per connection and direction (with the limits above: bounded memory)."""
MAX_VIEWERS = 16
"""Viewers at once (each costs two sockets: its own and the relay's to the SDK)."""

Report = Callable[[str, str], None]
"""``report(kind, message)``: one event for the run log (called from the relay's thread)."""

_OUT_OF_FDS = frozenset({errno.EMFILE, errno.ENFILE, errno.ENOBUFS, errno.ENOMEM})


class _Problems:
    """Each kind of relay problem reported once (a descriptor shortage repeats every
    second for as long as it lasts: one event, then a count)."""

    def __init__(self, report: Report | None) -> None:
        self._report = report
        self.seen: dict[str, int] = {}

    def __call__(self, key: str, message: str) -> None:
        n = self.seen.get(key, 0)
        self.seen[key] = n + 1
        if n == 0 and self._report is not None:
            with contextlib.suppress(Exception):  # a report must never end the relay
                self._report("foxglove", message)

    def exception(self, exc: BaseException | None, context: str) -> None:
        if isinstance(exc, OSError) and exc.errno in _OUT_OF_FDS:
            self(
                "fds",
                f"Foxglove relay: out of file descriptors ({exc.strerror}); new viewers are "
                "refused until some disconnect (the run goes on)",
            )
        elif exc is not None:
            self(
                f"error:{type(exc).__name__}",
                f"Foxglove relay: {context}: {type(exc).__name__}: {exc}"[:300],
            )
        else:
            self(f"context:{context}", f"Foxglove relay: {context}"[:300])


class _ReportingHandler(logging.Handler):
    """The ``websockets`` server's log records (handshake failures and the like) as
    reported problems, not text on the terminal."""

    def __init__(self, problems: _Problems) -> None:
        super().__init__(logging.WARNING)
        self._problems = problems

    def emit(self, record: logging.LogRecord) -> None:
        exc = record.exc_info[1] if record.exc_info else None
        self._problems.exception(exc, record.getMessage())


class Bridge:
    def __init__(
        self,
        host: str,
        port: int,
        upstream_port: int,
        *,
        report: Report | None = None,
        sock: socket.socket | None = None,
    ) -> None:
        """``sock``: serve on this bound, listening socket (handed over by the loop's
        process, which bound it before the run) instead of binding ``host:port``."""
        self.sock = sock
        self.host = host
        self.port = port
        self.upstream_port = upstream_port
        self.clients = 0
        """Viewers connected now."""
        self.refused = 0
        """Viewers refused because ``MAX_VIEWERS`` were connected."""
        self.problems = _Problems(report)
        self._logger = logging.Logger("tankctl.wsbridge")  # not registered: no global state
        self._logger.propagate = False
        self._logger.addHandler(_ReportingHandler(self.problems))
        self._loop: asyncio.AbstractEventLoop | None = None
        self._server: Any = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None

    def start(self) -> None:
        """Bind (raises OSError if the address is taken) and serve in a thread."""
        self._thread = threading.Thread(target=self._run, name="tankctl-foxglove-ws", daemon=True)
        self._thread.start()
        self._ready.wait(10.0)
        if self._error is not None:
            raise self._error
        if self._server is None:
            raise OSError("the WebSocket relay did not start")

    @property
    def bound_port(self) -> int:
        if self._server is None:
            return self.port
        return int(next(iter(self._server.sockets)).getsockname()[1])

    def _run(self) -> None:
        loop = asyncio.new_event_loop()
        loop.set_exception_handler(self._on_loop_exception)
        self._loop = loop
        try:
            loop.run_until_complete(self._serve())
        except BaseException as exc:  # bind errors reach start() through _error
            self._error = exc
            self._ready.set()
        finally:
            with contextlib.suppress(Exception):
                loop.run_until_complete(loop.shutdown_asyncgens())
            loop.close()

    def _on_loop_exception(self, loop: asyncio.AbstractEventLoop, context: dict[str, Any]) -> None:
        self.problems.exception(context.get("exception"), str(context.get("message", "error")))

    async def _serve(self) -> None:
        from websockets.asyncio.server import serve

        where: dict[str, Any] = (
            {"sock": self.sock} if self.sock is not None else {"host": self.host, "port": self.port}
        )
        self._server = await serve(
            self._handle,
            **where,
            subprotocols=list(SUBPROTOCOLS),  # type: ignore[arg-type]
            compression=None,
            max_size=MAX_VIEWER_FRAME_BYTES,
            max_queue=MAX_QUEUE,
            process_request=self._admit,
            logger=self._logger,
        )
        self._ready.set()
        await self._server.wait_closed()

    def _admit(self, connection: Any, request: Any) -> Any:
        """Refuse a viewer beyond ``MAX_VIEWERS`` before its handshake completes."""
        if self.clients >= MAX_VIEWERS:
            self.refused += 1
            self.problems(
                "cap",
                f"Foxglove relay: {MAX_VIEWERS} viewers connected; more are refused (HTTP 503)",
            )
            return connection.respond(
                HTTPStatus.SERVICE_UNAVAILABLE, f"tankctl: at most {MAX_VIEWERS} viewers\n"
            )
        return None

    async def _handle(self, client: Any) -> None:
        from websockets.asyncio.client import connect

        proto = client.subprotocol or SUBPROTOCOLS[0]
        self.clients += 1
        try:
            async with connect(
                f"ws://127.0.0.1:{self.upstream_port}",
                subprotocols=[UPSTREAM.get(proto, proto)],  # type: ignore[list-item]
                compression=None,
                max_size=MAX_SDK_FRAME_BYTES,
                max_queue=MAX_QUEUE,
                open_timeout=5,
                logger=self._logger,
            ) as upstream:
                await _relay_both(client, upstream)
        except OSError as exc:
            self.problems.exception(exc, "connecting to the Foxglove server")
            with contextlib.suppress(Exception):
                await client.close(1011, "tankctl: the Foxglove server is not reachable")
        except Exception as exc:  # a handshake refused upstream, a timeout: this viewer only
            self.problems.exception(exc, "relaying a viewer")
            with contextlib.suppress(Exception):
                await client.close(1011, "tankctl: relay error")
        finally:
            self.clients -= 1

    def stop(self) -> None:
        loop, server = self._loop, self._server
        if loop is not None and server is not None and not loop.is_closed():
            with contextlib.suppress(RuntimeError):  # loop already stopped
                loop.call_soon_threadsafe(server.close)
        if self._thread is not None:
            self._thread.join(timeout=5)


async def _relay_both(a: Any, b: Any) -> None:
    tasks = [asyncio.create_task(_relay(a, b)), asyncio.create_task(_relay(b, a))]
    _done, pending = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    for task in pending:
        task.cancel()
    # Every outcome retrieved: no "exception was never retrieved" at the end.
    await asyncio.gather(*tasks, return_exceptions=True)
    with contextlib.suppress(Exception):
        await a.close()
    with contextlib.suppress(Exception):
        await b.close()


async def _relay(src: Any, dst: Any) -> None:
    from websockets.exceptions import ConnectionClosed

    with contextlib.suppress(ConnectionClosed):
        async for frame in src:
            await dst.send(frame)
