"""An independent Foxglove-protocol client (the ``websockets`` package speaking the
ws-protocol by hand, no foxglove code) against ``tankctl run --foxglove``: both
subprotocols connect, every channel is subscribed, every message is parsed and
validated against its advertised schema (which must pass the viewers' parser
rules), and a viewer that connects late gets ``/tank/state`` within a second.

Wall-clock bounded (a live server), never waited on: each wait has a deadline and
the run is stopped with SIGINT as soon as the checks are done."""

from __future__ import annotations

import json
import signal
import struct
import subprocess
import time
from pathlib import Path
from typing import Any

import jsonschema
import pytest
from foxglove_rules import datatypes
from mcap_check import read_validated

pytest.importorskip("foxglove", reason="foxglove-sdk is not installed")
ws_client = pytest.importorskip("websockets.sync.client")

TOPICS = {"/tank/sample", "/tank/event", "/tank/stats", "/tank/state"}
PROFILE = """\
name: fox-test
duration_s: 600
setpoints:
  - {t_s: 0, pct: 40}
  - {t_s: 4, pct: 45}
faults:
  - {kind: nan, t_s: 2, duration_s: 1}
"""


class Viewer:
    """What a viewer does: hello, advertise, subscribe, binary MessageData frames."""

    def __init__(self, ws: Any):
        self.ws = ws
        self.subprotocol = self.ws.subprotocol
        self.server_info: dict[str, Any] = {}
        self.channels: dict[int, dict[str, Any]] = {}
        self.validators: dict[int, jsonschema.Draft202012Validator] = {}
        self.subs: dict[int, int] = {}
        """subscription id -> channel id"""
        self.messages: dict[str, list[dict[str, Any]]] = {t: [] for t in TOPICS}
        self.first_at: dict[str, float] = {}

    def handshake(self, deadline_s: float = 10.0) -> None:
        end = time.monotonic() + deadline_s
        while not {c["topic"] for c in self.channels.values()} >= TOPICS:
            self._one(end)

    def subscribe(self, topics: set[str]) -> float:
        subs = []
        for cid, ch in self.channels.items():
            if ch["topic"] in topics:
                sid = len(self.subs) + 1
                self.subs[sid] = cid
                subs.append({"id": sid, "channelId": cid})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        return time.monotonic()

    def collect(self, until: Any, deadline_s: float) -> None:
        end = time.monotonic() + deadline_s
        while not until(self) and time.monotonic() < end:
            self._one(end)

    def _one(self, end: float) -> None:
        frame = self.ws.recv(timeout=max(0.05, end - time.monotonic()))
        if isinstance(frame, str):
            msg = json.loads(frame)
            if msg["op"] == "serverInfo":
                self.server_info = msg
            elif msg["op"] == "advertise":
                for ch in msg["channels"]:
                    assert ch["encoding"] == "json" and ch["schemaEncoding"] == "jsonschema"
                    schema = json.loads(ch["schema"])
                    datatypes(schema, ch["topic"])  # the viewers' parser accepts it
                    self.channels[ch["id"]] = ch
                    self.validators[ch["id"]] = jsonschema.Draft202012Validator(schema)
            return
        assert frame[0] == 0x01, f"unexpected binary opcode {frame[0]}"
        sid, _log_ns = struct.unpack("<IQ", frame[1:13])
        cid = self.subs[sid]
        doc = json.loads(frame[13:])
        self.validators[cid].validate(doc)
        topic = self.channels[cid]["topic"]
        self.first_at.setdefault(topic, time.monotonic())
        self.messages[topic].append(doc)


def _start(tmp_path: Path, cmd: list[str], env: dict[str, str]) -> tuple[Any, str]:
    profile = tmp_path / "fox.yaml"
    profile.write_text(PROFILE)
    args = ["--profile", str(profile), "--speed", "4", "--no-console", "--foxglove", "0"]
    proc = subprocess.Popen(
        [*cmd, "run", *args, "--log", str(tmp_path / "fox.mcap")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    assert proc.stdout is not None
    for line in proc.stdout:
        if line.startswith("foxglove ws://"):
            return proc, line.split()[1]
    proc.kill()
    raise AssertionError(f"no foxglove line: {proc.communicate()[1]}")


def test_viewers_of_both_protocols_parse_every_channel_and_late_ones_get_the_state(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    proc, url = _start(tmp_path, tankctl_cmd, subprocess_env)
    try:
        with (
            ws_client.connect(url, subprotocols=["foxglove.websocket.v1"], open_timeout=10) as a,
            ws_client.connect(url, subprotocols=["foxglove.sdk.v1"], open_timeout=10) as b,
        ):
            _check_viewers(Viewer(a), Viewer(b))
    finally:
        proc.send_signal(signal.SIGINT)
        _out, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err  # SIGINT: an operator stop, output 0 V
    assert read_validated(tmp_path / "fox.mcap")["/tank/sample"]


def _check_viewers(old: Viewer, new: Viewer) -> None:
    """The old-protocol viewer subscribes to everything; the new one connects at the same
    time but subscribes to the state only after the run has moved on (a late viewer)."""
    assert old.subprotocol == "foxglove.websocket.v1"  # Foxglove Studio 1.x, Lichtblick
    old.handshake()
    assert old.server_info["name"] == "tankctl"
    old.subscribe(TOPICS)

    def saw_all(v: Viewer) -> bool:
        s = v.messages["/tank/sample"]
        return (
            all(v.messages[t] for t in TOPICS)
            and any("level_pct" not in m for m in s)
            and any(m["setpoint_pct"] == 45.0 for m in s)
        )

    old.collect(saw_all, deadline_s=20.0)
    assert all(old.messages[t] for t in TOPICS), {t: len(m) for t, m in old.messages.items()}
    samples = old.messages["/tank/sample"]
    assert any("level_pct" not in m for m in samples), "the NaN fault did not reach the viewer"
    assert any(m["setpoint_pct"] == 45.0 for m in samples)
    state = old.messages["/tank/state"][-1]
    assert state["backend"] == "sim" and state["law"] and state["gains"]
    assert {m["kind"] for m in old.messages["/tank/event"]} >= {"fault", "mode"}

    # the Foxglove app, Lichtblick with the SDK; connected, but only now subscribing
    assert new.subprotocol == "foxglove.sdk.v1"
    new.handshake()
    asked = new.subscribe({"/tank/state"})
    new.collect(lambda v: bool(v.messages["/tank/state"]), deadline_s=5.0)
    assert new.messages["/tank/state"], "a late viewer never got the state"
    assert new.first_at["/tank/state"] - asked < 1.0
    late = new.messages["/tank/state"][0]
    assert late["mode"] in ("AUTO", "TRIPPED", "MANUAL") and late["setpoint_pct"] == 45.0


def test_a_client_without_a_foxglove_subprotocol_is_refused(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    from websockets.exceptions import InvalidHandshake

    proc, url = _start(tmp_path, tankctl_cmd, subprocess_env)
    try:
        with (
            pytest.raises(InvalidHandshake),
            ws_client.connect(url, subprotocols=["chat"], open_timeout=10),
        ):
            pass
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=30)
