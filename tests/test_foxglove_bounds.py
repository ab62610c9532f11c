"""The Foxglove relay shares the loop's process, so what a client sends is bounded
(issue 25, D2, D9): a huge frame is refused before it is buffered, viewers are capped,
running out of file descriptors is survived and logged once, and nothing of asyncio's
reaches the terminal. Wall-clock bounded (a live server); the loop's missed deadlines
over the frame are printed (timings are measured, not asserted)."""

from __future__ import annotations

import contextlib
import resource
import signal
import socket
import subprocess
import time
from pathlib import Path
from typing import Any

import pytest
from mcap_check import read_validated

pytest.importorskip("foxglove", reason="foxglove-sdk is not installed")
ws_client = pytest.importorskip("websockets.sync.client")

from tankctl.console.wsbridge import MAX_VIEWER_FRAME_BYTES, MAX_VIEWERS  # noqa: E402


def _start(tmp_path: Path, cmd: list[str], env: dict[str, str], **popen: Any) -> tuple[Any, str]:
    args = ["--setpoint", "40", "--period", "0.01", "--no-console", "--foxglove", "0"]
    proc = subprocess.Popen(
        [*cmd, "run", *args, "--log", str(tmp_path / "fox.mcap"), "--sim-ao",
         str(tmp_path / "ao.reg")],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, **popen,
    )  # fmt: skip
    assert proc.stdout is not None
    for line in proc.stdout:
        if line.startswith("foxglove ws://"):
            return proc, line.split()[1]
    proc.kill()
    raise AssertionError(f"no foxglove line: {proc.communicate()[1]}")


def _stop(proc: Any) -> tuple[str, str]:
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    return out, err


def _writer_of(run_pid: int) -> int:
    """The log writer process of the run started as ``run_pid`` (a descendant of it whose
    command line is ``python -m tankctl.log.writerbody``)."""

    def ppid(pid: int) -> int:
        return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])

    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            if b"tankctl.log.writerbody" not in (entry / "cmdline").read_bytes():
                continue
            pid = int(entry.name)
            up = pid
            while up > 1:
                up = ppid(up)
                if up == run_pid:
                    return pid
        except OSError:
            continue
    raise AssertionError("no log writer process")


def _rss_kib(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise AssertionError("no VmRSS")


def test_a_huge_frame_is_refused_before_it_is_buffered(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    from websockets.exceptions import ConnectionClosed

    proc, url = _start(tmp_path, tankctl_cmd, subprocess_env)
    try:
        relay_pid = _writer_of(proc.pid)  # the relay runs in the log writer's process
        before = _rss_kib(relay_pid)
        with ws_client.connect(url, subprotocols=["foxglove.websocket.v1"], open_timeout=10) as ws:
            ended: BaseException | None = None
            try:
                ws.send(b"\0" * (64 << 20))  # 64 MiB: the relay takes 1 MiB at most
                for _ in range(100):  # the server's hello frames may come before the close
                    ws.recv(timeout=10)
            except TimeoutError:
                raise  # the relay neither closed nor answered: a failure
            except (ConnectionClosed, OSError) as exc:
                ended = exc
            # The relay closes with 1009 once it has read its limit. The client sees that
            # close frame or, when the close races the rest of the 64 MiB still being
            # sent, a reset connection; either way the relay ended it.
            rcvd = ws.protocol.close_rcvd
            assert rcvd is not None or ended is not None
            if rcvd is not None:
                assert rcvd.code == 1009  # message too big
            grown_kib = _rss_kib(relay_pid) - before
    finally:
        _, err = _stop(proc)
    print(f"the relay's process (the log writer) grew by {grown_kib} KiB over a 64 MiB frame")
    assert grown_kib < 2 * MAX_VIEWER_FRAME_BYTES // 1024 + 16 * 1024
    assert "Traceback" not in err and "Task exception" not in err
    events = read_validated(tmp_path / "fox.mcap")["/tank/event"]
    missed = sum(e["details"].get("missed", 0) for e in events if e["kind"] == "overrun")
    print(f"deadlines missed during the run: {missed}")


def test_viewers_beyond_the_cap_are_refused_with_503_and_one_event(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    from websockets.exceptions import InvalidStatus

    proc, url = _start(tmp_path, tankctl_cmd, subprocess_env)

    def viewer() -> Any:
        return ws_client.connect(url, subprotocols=["foxglove.sdk.v1"], open_timeout=10)

    try:
        with contextlib.ExitStack() as viewers:
            first = viewers.enter_context(viewer())
            for _ in range(MAX_VIEWERS - 1):
                viewers.enter_context(viewer())
            for _ in range(2):
                with pytest.raises(InvalidStatus) as info, viewer():
                    pass
                assert info.value.response.status_code == 503
            first.close()
            deadline = time.monotonic() + 10
            while True:  # the relay sees the close, then there is room for one
                try:
                    viewers.enter_context(viewer())
                    break
                except InvalidStatus:
                    assert time.monotonic() < deadline
                    time.sleep(0.05)
    finally:
        _, err = _stop(proc)
    assert "Traceback" not in err
    events = read_validated(tmp_path / "fox.mcap")["/tank/event"]
    capped = [e for e in events if e["kind"] == "foxglove" and "refused" in e["message"]]
    assert len(capped) == 1


def test_out_of_file_descriptors_is_survived_and_logged_once(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    """``ulimit -n 256`` and 300 connections that never handshake: the relay runs out of
    descriptors, says so once in the log, prints nothing, and serves again when they go."""

    def low_limit() -> None:
        resource.setrlimit(resource.RLIMIT_NOFILE, (256, 256))

    proc, url = _start(tmp_path, tankctl_cmd, subprocess_env, preexec_fn=low_limit)
    host, port = url.removeprefix("ws://").rsplit(":", 1)
    socks = []
    try:
        for _ in range(300):
            s = socket.create_connection((host, int(port)), timeout=5)
            socks.append(s)
        time.sleep(1.5)  # the relay's accept fails and is retried every second
        for s in socks:
            s.close()
        socks.clear()
        deadline = time.monotonic() + 20
        while True:  # served again once the descriptors are free
            try:
                with ws_client.connect(url, subprotocols=["foxglove.sdk.v1"], open_timeout=5):
                    break
            except Exception:  # refused or reset while the descriptors are short
                assert time.monotonic() < deadline, "the relay never served again"
                time.sleep(0.2)
    finally:
        for s in socks:
            s.close()
        out, err = _stop(proc)
    assert "Traceback" not in err and "socket.accept" not in err, err[-2000:]
    assert len(err) < 2000, err[-2000:]
    events = read_validated(tmp_path / "fox.mcap")["/tank/event"]
    fds = [e for e in events if e["kind"] == "foxglove" and "file descriptors" in e["message"]]
    assert len(fds) == 1, [e for e in events if e["kind"] == "foxglove"]
    assert out.count("run ended") == 1
