"""``--foxglove``: the run's topics streamed live to Foxglove over a WebSocket.

Uses the ``foxglove-sdk`` server (its network side runs in native threads),
bound to 127.0.0.1 unless told otherwise. A thread of ours polls the same
state the console reads, 25 times a second of wall time, and logs:

- ``/tank/sample``: the newest sample (every sample at the default 10 Hz
  period; decimated to ~25 Hz at faster periods: Foxglove is for watching,
  the MCAP log has every cycle);
- ``/tank/event``: every event (the last 200 are kept between polls);
- ``/tank/stats``: each per-second stats record.

Same JSON and JSON Schemas as the log, so a Foxglove layout made for a log
file works live. Nothing here runs on the loop thread.
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING, Any

import msgspec

from tankctl.errors import UsageError
from tankctl.log.schema import (
    EVENT_TOPIC,
    SAMPLE_TOPIC,
    STATS_TOPIC,
    Event,
    Sample,
    Stats,
    json_schema,
)

if TYPE_CHECKING:
    from tankctl.runtime import Runtime

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
RATE_HZ = 25.0


def parse_address(text: str) -> tuple[str, int]:
    """'PORT', 'HOST:PORT', '[IPv6]:PORT' or 'HOST' → (host, port); one-line UsageError."""
    text = text.strip()
    if text.isascii() and text.isdigit():  # isdigit alone takes '²' and '٣'
        host, port_text = "", text
    elif ":" in text and not text.endswith("]"):
        host, _, port_text = text.rpartition(":")
    else:
        host, port_text = text, str(DEFAULT_PORT)
    if not (port_text.isascii() and port_text.isdigit()) or int(port_text) > 65535:
        raise UsageError(f"--foxglove {text}: expected [HOST:]PORT with PORT 0..65535")
    host = host.strip("[]") or DEFAULT_HOST
    if not host.isascii() or any(c.isspace() for c in host):
        raise UsageError(f"--foxglove {text}: expected [HOST:]PORT")
    return host, int(port_text)


def load_sdk() -> Any:
    try:
        import foxglove
    except ImportError:
        raise UsageError(
            "--foxglove needs the foxglove-sdk package: pip install 'tankctl[foxglove]'"
        ) from None
    return foxglove


class FoxgloveStream:
    def __init__(
        self,
        runtime: Runtime | None = None,
        *,
        host: str = DEFAULT_HOST,
        port: int = DEFAULT_PORT,
        sdk: Any = None,
        rate_hz: float = RATE_HZ,
    ):
        self.runtime = runtime
        self.host = host
        self.port = port
        self.sdk = sdk
        self.rate_hz = rate_hz
        self.server: Any = None
        self.sent = {SAMPLE_TOPIC: 0, EVENT_TOPIC: 0, STATS_TOPIC: 0}
        self._channels: dict[str, Any] = {}
        self._enc = msgspec.json.Encoder()
        self._last_k = -1
        self._last_event: Event | None = None
        self._last_stats: Stats | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def open(self) -> None:
        """Bind the server (before the log and the rig are opened: a bad address is a
        one-line usage error, nothing else happened yet)."""
        sdk = self.sdk if self.sdk is not None else load_sdk()
        self.sdk = sdk
        try:
            self.server = sdk.start_server(name="tankctl", host=self.host, port=self.port)
        except Exception as exc:  # address in use, bad host: one line, before the rig opens
            raise UsageError(f"--foxglove {self.host}:{self.port}: {exc}") from None
        for topic, cls in ((SAMPLE_TOPIC, Sample), (EVENT_TOPIC, Event), (STATS_TOPIC, Stats)):
            self._channels[topic] = sdk.Channel(
                topic, schema=json_schema(cls), message_encoding="json"
            )

    @property
    def bound_port(self) -> int:
        return int(self.server.port) if self.server is not None else self.port

    def start(self) -> None:
        if self.server is None:
            self.open()
        self._thread = threading.Thread(target=self._run, name="tankctl-foxglove", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(1.0 / self.rate_hz):
            self.poll()
        self.poll()  # the last events (STOPPED) reach Foxglove too

    def poll(self) -> None:
        if self.runtime is None:
            return
        pub = self.runtime.publisher
        wall0, period = pub.wall0_ns, pub.period_ns
        sample = pub.latest
        if sample is not None and sample[1] != self._last_k:
            self._last_k = sample[1]
            self._log(SAMPLE_TOPIC, Sample(*sample), wall0 + sample[1] * period)
        for ev in self._new_events(list(pub.recent_events)):
            self._log(EVENT_TOPIC, ev, wall0 + round(ev.t_s * 1e9))
        stats = pub.latest_stats
        if stats is not None and stats is not self._last_stats:
            self._last_stats = stats
            self._log(STATS_TOPIC, stats, wall0 + round(stats.t_s * 1e9))

    def _new_events(self, events: list[Event]) -> list[Event]:
        last = self._last_event
        new: list[Event] = []
        for ev in reversed(events):
            if ev is last:
                break
            new.append(ev)
        if events:
            self._last_event = events[-1]
        new.reverse()
        return new

    def _log(self, topic: str, msg: msgspec.Struct, log_ns: int) -> None:
        self._channels[topic].log(self._enc.encode(msg), log_time=log_ns)
        self.sent[topic] += 1

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2)
        if self.server is not None:
            self.server.stop()
