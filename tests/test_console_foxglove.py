"""``--foxglove``: address parsing, what is streamed (through a recording SDK), and the
real foxglove-sdk server spoken to with a raw WebSocket client."""

from __future__ import annotations

import base64
import json
import os
import socket
import struct
import subprocess
import time
from pathlib import Path
from typing import Any

import pytest
from mcap_check import read_validated

from tankctl.console.foxglove import FoxgloveStream, parse_address
from tankctl.core.errors import UsageError
from tankctl.log.schema import EVENT_TOPIC, SAMPLE_TOPIC, STATE_TOPIC, STATS_TOPIC
from tankctl.runtime.assembly import build_runtime
from tankctl.runtime.clock import VirtualClock
from tankctl.runtime.lockstep import sim_plan
from tankctl.runtime.loop import Runtime


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("8765", ("127.0.0.1", 8765)),
        ("0", ("127.0.0.1", 0)),
        ("0.0.0.0:9000", ("0.0.0.0", 9000)),
        ("localhost", ("localhost", 8765)),
        ("[::1]:9000", ("::1", 9000)),
    ],
)
def test_parse_address(text: str, expected: tuple[str, int]) -> None:
    assert parse_address(text) == expected


@pytest.mark.parametrize("text", ["host:70000", "host:port", "a b:80"])
def test_bad_address_is_a_usage_error(text: str) -> None:
    with pytest.raises(UsageError, match="--foxglove"):
        parse_address(text)


def finished_runtime(duration_s: float = 5.0) -> Runtime:
    runtime, _ = build_runtime(
        sim_plan(setpoint_pct=40.0, duration_s=duration_s), clock=VirtualClock()
    )
    runtime.run()
    return runtime


class RecordingSdk:
    """Stands in for the foxglove module: the lowest layer, below our code."""

    def __init__(self) -> None:
        self.server_args: dict[str, Any] = {}
        self.channels: dict[str, RecordingSdk.Channel] = {}
        self.stopped = False
        sdk = self

        class Channel:
            def __init__(self, topic: str, *, schema: Any, message_encoding: str) -> None:
                self.topic, self.schema, self.encoding = topic, schema, message_encoding
                self.messages: list[tuple[dict[str, Any], int]] = []
                sdk.channels[topic] = self

            def log(self, data: bytes, *, log_time: int) -> None:
                self.messages.append((json.loads(data), log_time))

        self.Channel = Channel

    def start_server(self, **kw: Any) -> Any:
        self.server_args = kw
        sdk = self

        class Server:
            port = 8765

            def stop(self) -> None:
                sdk.stopped = True

        return Server()


def test_stream_sends_the_newest_sample_every_event_and_stats_once() -> None:
    runtime = finished_runtime()
    sdk = RecordingSdk()
    stream = FoxgloveStream(runtime, sdk=sdk, relay=False, gains_name="paper")
    stream.open()
    assert sdk.server_args["host"] == "127.0.0.1" and sdk.server_args["port"] == 8765
    assert set(sdk.channels) == {SAMPLE_TOPIC, EVENT_TOPIC, STATS_TOPIC, STATE_TOPIC}
    assert sdk.channels[SAMPLE_TOPIC].schema["title"] == "tankctl.Sample"
    assert sdk.channels[SAMPLE_TOPIC].encoding == "json"
    stream.poll()
    stream.poll()  # nothing new: nothing sent twice
    samples = sdk.channels[SAMPLE_TOPIC].messages
    assert len(samples) == 1
    sample, log_ns = samples[0]
    pub = runtime.publisher
    assert pub.latest is not None
    assert sample["k"] == pub.latest[1] and sample["t_s"] == pytest.approx(5.0)
    assert log_ns == pub.wall0_ns + sample["k"] * pub.period_ns
    events = [m["message"] for m, _ in sdk.channels[EVENT_TOPIC].messages]
    assert events == [e.message for e in pub.recent_events]
    assert len(sdk.channels[STATS_TOPIC].messages) == 1
    pub.event(5.0, "operator", "a new one")
    stream.poll()
    assert [m["message"] for m, _ in sdk.channels[EVENT_TOPIC].messages][-1] == "a new one"
    assert len(sdk.channels[EVENT_TOPIC].messages) == len(events) + 1
    states = sdk.channels[STATE_TOPIC].messages
    assert len(states) == 1  # sent once: nothing changed since
    state = states[0][0]
    assert state["mode"] == "STOPPED" and state["gains"] == "paper" and state["backend"] == "sim"
    assert state["law"] == runtime.controller.name and state["setpoint_pct"] == 40.0
    # a viewer subscribes to the state: it is sent again at the next poll
    stream.listener.on_subscribe(None, type("View", (), {"topic": STATE_TOPIC})())
    stream.poll()
    assert len(sdk.channels[STATE_TOPIC].messages) == 2
    stream.poll()
    assert len(sdk.channels[STATE_TOPIC].messages) == 2
    stream.stop()
    assert sdk.stopped


# --- the real server --------------------------------------------------------------------------


def _recv_exact(sock: socket.socket, n: int) -> bytes:
    buf = b""
    while len(buf) < n:
        chunk = sock.recv(n - len(buf))
        if not chunk:
            raise ConnectionError("closed")
        buf += chunk
    return buf


def _read_frame(sock: socket.socket) -> tuple[int, bytes]:
    b0, b1 = _recv_exact(sock, 2)
    n = b1 & 0x7F
    if n == 126:
        n = struct.unpack(">H", _recv_exact(sock, 2))[0]
    elif n == 127:
        n = struct.unpack(">Q", _recv_exact(sock, 8))[0]
    return b0 & 0x0F, _recv_exact(sock, n)


def _send_text(sock: socket.socket, text: str) -> None:
    data = text.encode()
    mask = os.urandom(4)
    header = bytes([0x81]) + (
        bytes([0x80 | len(data)])
        if len(data) < 126
        else bytes([0x80 | 126]) + struct.pack(">H", len(data))
    )
    sock.sendall(header + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data)))


def test_real_foxglove_server_advertises_and_streams_samples() -> None:
    pytest.importorskip("foxglove", reason="foxglove-sdk is not installed")
    runtime = finished_runtime()
    stream = FoxgloveStream(runtime, port=0)  # any free port on 127.0.0.1
    stream.open()
    try:
        port = stream.bound_port
        assert port > 0
        sock = socket.create_connection(("127.0.0.1", port), timeout=5)
        key = base64.b64encode(os.urandom(16)).decode()
        sock.sendall(
            (
                f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
                f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                "Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n"
            ).encode()
        )
        head = b""
        while b"\r\n\r\n" not in head:
            head += sock.recv(1)
        assert head.startswith(b"HTTP/1.1 101")
        channels: dict[str, int] = {}
        deadline = time.monotonic() + 5
        while SAMPLE_TOPIC not in channels and time.monotonic() < deadline:
            opcode, payload = _read_frame(sock)
            if opcode == 1:
                msg = json.loads(payload)
                if msg.get("op") == "advertise":
                    channels.update({c["topic"]: c["id"] for c in msg["channels"]})
        assert {SAMPLE_TOPIC, EVENT_TOPIC, STATS_TOPIC} <= set(channels)
        sub = {"op": "subscribe", "subscriptions": [{"id": 7, "channelId": channels[SAMPLE_TOPIC]}]}
        _send_text(sock, json.dumps(sub))
        sock.settimeout(0.2)
        got: dict[str, Any] | None = None
        log_ns = 0
        while got is None and time.monotonic() < deadline + 5:
            stream._last_k = -1  # resend until the server has taken the subscription
            stream.poll()
            try:
                opcode, payload = _read_frame(sock)
            except TimeoutError:
                continue
            if opcode == 2 and payload[0] == 1:  # binary MessageData
                sub_id, log_ns = struct.unpack("<IQ", payload[1:13])
                assert sub_id == 7
                got = json.loads(payload[13:])
        assert got is not None, "no sample reached the client"
        assert got["t_s"] == pytest.approx(5.0) and "level_pct" in got
        pub = runtime.publisher
        assert log_ns == pub.wall0_ns + got["k"] * pub.period_ns
        sock.close()
    finally:
        stream.stop()


def test_cli_streams_while_running_and_refuses_a_bad_address(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    pytest.importorskip("foxglove", reason="foxglove-sdk is not installed")
    run = [*tankctl_cmd, "run", "--setpoint", "40", "--speed", "max", "--duration", "5"]
    log = tmp_path / "fox.mcap"
    out = subprocess.run(
        [*run, "--no-console", "--foxglove", "0", "--log", str(log)],
        capture_output=True,
        text=True,
        env=subprocess_env,
        timeout=60,
    )
    assert out.returncode == 0, out.stderr
    line = next(x for x in out.stdout.splitlines() if x.startswith("foxglove "))
    assert line.startswith("foxglove ws://127.0.0.1:") and int(line.rsplit(":", 1)[1]) > 0
    assert read_validated(log)["/tank/sample"]
    bad = subprocess.run(
        [*run, "--no-console", "--foxglove", "host:port", "--log", str(tmp_path / "no.mcap")],
        capture_output=True,
        text=True,
        env=subprocess_env,
        timeout=60,
    )
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines() == [
        "tankctl run: --foxglove host:port: expected [HOST:]PORT with PORT 0..65535"
    ]
    assert not (tmp_path / "no.mcap").exists()


def test_port_in_use_is_one_usage_line() -> None:
    pytest.importorskip("foxglove", reason="foxglove-sdk is not installed")
    first = FoxgloveStream(port=0)
    first.open()
    try:
        with pytest.raises(UsageError, match=r"--foxglove 127\.0\.0\.1:\d+: .*in use"):
            FoxgloveStream(port=first.bound_port).open()
    finally:
        first.stop()
