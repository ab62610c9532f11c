"""``--foxglove``: the run's topics streamed live to Foxglove over a WebSocket.

Uses the ``foxglove-sdk`` server (its network side runs in native threads),
bound to 127.0.0.1 unless told otherwise. In ``tankctl run`` it runs in the log
writer process (``console.foxglovebeside``), fed by each drain (``publish``);
embedded beside a runtime, a thread of ours polls the same state the console
reads, 25 times a second of wall time (``start``). Either way it logs:

- ``/tank/sample``: the newest sample (every sample at the default 10 Hz
  period; decimated to ~25 Hz of wall time at faster periods: Foxglove is for
  watching, the MCAP log has every cycle);
- ``/tank/event``: every event (the last 200 are kept between polls);
- ``/tank/stats``: each per-second stats record;
- ``/tank/state``: mode, setpoint, law, gain set, active alarms, backend, sent
  when it changes and again whenever a viewer subscribes to it (events are not
  re-sent, so a viewer that connects mid-run learns the state from this).

Same JSON and JSON Schemas as the log, so a Foxglove layout made for a log
file works live. The SDK server listens on 127.0.0.1 on a free port; the
address given to ``--foxglove`` is a relay (``wsbridge``) that also accepts
the older ``foxglove.websocket.v1`` subprotocol. Nothing here runs on the loop
thread.
"""

from __future__ import annotations

import math
import socket
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import msgspec

from tankctl.console.snapshot import relay_state
from tankctl.core.errors import UsageError
from tankctl.core.units import s_to_ns
from tankctl.log.schema import (
    EVENT_TOPIC,
    SAMPLE_INDEX,
    SAMPLE_TOPIC,
    STATE_TOPIC,
    STATS_TOPIC,
    Event,
    MessageEncoder,
    Sample,
    State,
    Stats,
    json_schema,
)

if TYPE_CHECKING:
    from tankctl.log.writerprocess import Drained
    from tankctl.runtime.loop import Runtime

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
        import websockets  # noqa: F401 - the relay needs it; say so before the run starts
    except ImportError:
        raise UsageError(
            "--foxglove needs the foxglove-sdk package: pip install 'tankctl[foxglove]'"
        ) from None
    return foxglove


class _Listener:
    """The SDK calls this from its own thread: only a flag is set here."""

    def __init__(self) -> None:
        self.state_wanted = threading.Event()

    def on_subscribe(self, client: Any, channel: Any) -> None:
        if channel.topic == STATE_TOPIC:
            self.state_wanted.set()

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        pass  # the SDK calls it; nothing to do


class FoxgloveStream:
    def __init__(
        self,
        runtime: Runtime | None = None,
        *,
        host: str = DEFAULT_HOST,
        port: int = DEFAULT_PORT,
        sdk: Any = None,
        rate_hz: float = RATE_HZ,
        gains_name: str = "",
        relay: bool = True,
        sock: socket.socket | None = None,
        backend: str = "",
        description: str = "",
    ):
        """``relay``: put the ``foxglove.websocket.v1`` relay on ``host:port`` and the SDK
        server on a free loopback port (False: the SDK server itself on ``host:port``).
        ``sock``: the relay's socket, bound before the run (``bind_relay``). ``backend``
        and ``description``: the rig's, for ``/tank/state`` without a runtime."""
        self.sock = sock
        self.backend = backend
        self.description = description
        self.report: Callable[[str, str], None] | None = None
        """Where relay problems go without a runtime (the writer process: its log)."""
        self.runtime = runtime
        self.host = host
        self.port = port
        self.sdk = sdk
        self.rate_hz = rate_hz
        self.gains_name = gains_name
        self.relay = relay
        self.server: Any = None
        self.bridge: Any = None
        self.sent = {SAMPLE_TOPIC: 0, EVENT_TOPIC: 0, STATS_TOPIC: 0, STATE_TOPIC: 0}
        self.listener = _Listener()
        self._channels: dict[str, Any] = {}
        self._enc = MessageEncoder()
        self._last_state: tuple[Any, ...] | None = None
        self._last_k = -1
        self._last_event: Event | None = None
        self._last_stats: Stats | None = None
        self._events: deque[Event] = deque(maxlen=200)
        self._newest: tuple[Any, ...] | None = None
        self._last_sent_s = -math.inf
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def open(self) -> None:
        """Bind the server (before the log and the rig are opened: a bad address is a
        one-line usage error, nothing else happened yet)."""
        sdk = self.sdk if self.sdk is not None else load_sdk()
        self.sdk = sdk
        host, port = ("127.0.0.1", 0) if self.relay else (self.host, self.port)
        try:
            self.server = sdk.start_server(
                name="tankctl", host=host, port=port, server_listener=self.listener
            )
            if self.relay:
                from tankctl.console.wsbridge import Bridge

                self.bridge = Bridge(
                    self.host,
                    self.port,
                    int(self.server.port),
                    report=self._report,
                    sock=self.sock,
                )
                self.bridge.start()
        except Exception as exc:  # address in use, bad host: one line, before the rig opens
            self.stop()
            raise UsageError(f"--foxglove {self.host}:{self.port}: {exc}") from None
        topics = (
            (SAMPLE_TOPIC, Sample),
            (EVENT_TOPIC, Event),
            (STATS_TOPIC, Stats),
            (STATE_TOPIC, State),
        )
        for topic, cls in topics:
            self._channels[topic] = sdk.Channel(
                topic, schema=json_schema(cls), message_encoding="json"
            )

    def _report(self, kind: str, message: str) -> None:
        """A relay problem as one event in the run log (the relay's thread). With
        --foxglove the log writer is the in-process ``Publisher``, whose ``event`` is a
        deque append (safe from any thread)."""
        rt = self.runtime
        if rt is not None:
            rt.publisher.event(rt.t_s, kind, message)
        elif self.report is not None:
            self.report(kind, message)

    @property
    def bound_port(self) -> int:
        if self.bridge is not None:
            return int(self.bridge.bound_port)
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
        k = SAMPLE_INDEX["k"]
        if sample is not None and sample[k] != self._last_k:
            self._last_k = sample[k]
            self._log(SAMPLE_TOPIC, Sample(*sample), wall0 + sample[k] * period)
        for ev in self._new_events(list(pub.recent_events)):
            self._log(EVENT_TOPIC, ev, wall0 + s_to_ns(ev.t_s))
        stats = pub.latest_stats
        if stats is not None and stats is not self._last_stats:
            self._last_stats = stats
            self._log(STATS_TOPIC, stats, wall0 + s_to_ns(stats.t_s))
        self._poll_state(sample[SAMPLE_INDEX["t_s"]] if sample is not None else 0.0)

    def publish(self, drained: Drained) -> None:
        """One drain of the log writer process (where the stream runs in ``tankctl run``):
        its samples (at most ``rate_hz`` of them a second of run time), events, stats and
        the state they imply."""
        wall0, period = drained.wall0_ns, drained.period_ns
        k_at, t_at = SAMPLE_INDEX["k"], SAMPLE_INDEX["t_s"]
        for ev in drained.events:
            self._events.append(ev)
            self._log(EVENT_TOPIC, ev, wall0 + s_to_ns(ev.t_s))
        now = time.monotonic()
        if drained.samples and now - self._last_sent_s >= 1.0 / self.rate_hz:
            self._last_sent_s = now  # the newest sample, at most rate_hz times a second
            sample = drained.samples[-1]
            self._last_k = sample[k_at]
            self._log(SAMPLE_TOPIC, Sample(*sample), wall0 + sample[k_at] * period)
        stats = drained.stats
        if stats is not None and (self._last_stats is None or stats.t_s != self._last_stats.t_s):
            self._last_stats = stats
            self._log(STATS_TOPIC, stats, wall0 + s_to_ns(stats.t_s))
        if drained.samples:
            self._newest = drained.samples[-1]
        newest = self._newest
        if newest is None:
            return
        t_s = newest[t_at]
        mode = str(newest[SAMPLE_INDEX["mode"]])
        state = State(
            t_s=t_s,
            mode=mode,
            setpoint_pct=float(drained.setpoint_pct),
            law=str(newest[SAMPLE_INDEX["controller"]]),
            gains=self.gains_name,
            alarms=list(drained.alarms),
            latched=mode == "TRIPPED",
            backend=self.backend,
            description=self.description,
            heartbeat_relay=relay_state(self._events),
        )
        self._send_state(state, wall0)

    def state(self, t_s: float) -> State:
        """The run's state now, read (never written) off the loop thread."""
        rt = self.runtime
        assert rt is not None
        st = rt.status()
        return State(
            t_s=t_s,
            mode=st.mode,
            setpoint_pct=float(st.setpoint_pct),
            law=st.controller,
            gains=self.gains_name,
            alarms=list(st.alarms),
            latched=st.mode == "TRIPPED",
            backend=st.backend,
            description=st.description,
            heartbeat_relay=st.heartbeat_relay,
        )

    def _poll_state(self, t_s: float) -> None:
        pub = self.runtime.publisher if self.runtime is not None else None
        self._send_state(self.state(t_s), pub.wall0_ns if pub is not None else 0)

    def _send_state(self, state: State, wall0: int) -> None:
        t_s = state.t_s
        key = tuple(getattr(state, f) for f in state.__struct_fields__ if f != "t_s")
        key = tuple(tuple(v) if isinstance(v, list) else v for v in key)
        wanted = self.listener.state_wanted.is_set()
        if wanted:
            self.listener.state_wanted.clear()
        if key != self._last_state or wanted:
            self._last_state = key
            self._log(STATE_TOPIC, state, wall0 + s_to_ns(t_s))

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
        if self.bridge is not None:
            self.bridge.stop()
        if self.server is not None:
            self.server.stop()
