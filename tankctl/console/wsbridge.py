"""One port for every Foxglove-protocol viewer: a WebSocket relay in front of the SDK.

The foxglove-sdk server (0.30) accepts only the ``foxglove.sdk.v1`` and
``foxglove.sdk.v1.1`` subprotocols; Foxglove Studio before the SDK, Lichtblick
and PlotJuggler offer ``foxglove.websocket.v1`` and get HTTP 400. Version 1 of
the two is the same protocol on the wire (the SDK renamed it), so this relay
listens on the user's port, accepts any of the three, opens the SDK server
(bound to 127.0.0.1 on a free port) with the matching SDK name and copies
frames both ways unchanged. docs/viewers.md lists which viewers connect.

It runs an asyncio loop in its own thread: a few frames per channel at 25 Hz,
nothing on the control loop's thread.
"""

from __future__ import annotations

import asyncio
import contextlib
import threading
from typing import Any

SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1", "foxglove.sdk.v1.1")
"""What a viewer may offer, in the order preferred when it offers several."""
UPSTREAM = {"foxglove.websocket.v1": "foxglove.sdk.v1"}
"""The SDK's name for a viewer's subprotocol (others: the same name)."""


class Bridge:
    def __init__(self, host: str, port: int, upstream_port: int):
        self.host = host
        self.port = port
        self.upstream_port = upstream_port
        self.clients = 0
        """Viewers connected now."""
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
        self._loop = loop
        try:
            loop.run_until_complete(self._serve())
        except BaseException as exc:  # bind errors reach start() through _error
            self._error = exc
            self._ready.set()
        finally:
            loop.close()

    async def _serve(self) -> None:
        from websockets.asyncio.server import serve

        self._server = await serve(
            self._handle,
            self.host,
            self.port,
            subprotocols=list(SUBPROTOCOLS),  # type: ignore[arg-type]
            compression=None,
            max_size=None,
        )
        self._ready.set()
        await self._server.wait_closed()

    async def _handle(self, client: Any) -> None:
        from websockets.asyncio.client import connect

        proto = client.subprotocol or SUBPROTOCOLS[0]
        self.clients += 1
        try:
            async with connect(
                f"ws://127.0.0.1:{self.upstream_port}",
                subprotocols=[UPSTREAM.get(proto, proto)],  # type: ignore[list-item]
                compression=None,
                max_size=None,
                open_timeout=5,
            ) as upstream:
                await _relay_both(client, upstream)
        except OSError:
            await client.close(1011, "tankctl: the Foxglove server is not reachable")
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
    with contextlib.suppress(Exception):
        await a.close()
    with contextlib.suppress(Exception):
        await b.close()


async def _relay(src: Any, dst: Any) -> None:
    from websockets.exceptions import ConnectionClosed

    with contextlib.suppress(ConnectionClosed):
        async for frame in src:
            await dst.send(frame)
