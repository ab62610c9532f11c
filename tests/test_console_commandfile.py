"""Operator commands from a file or FIFO: parsing, tailing, and a run driven through a FIFO."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest
from mcap_check import read_validated

from tankctl.console.commandfile import CommandFile, parse_line, prepare
from tankctl.core.errors import UsageError
from tankctl.runtime.loop import Command, Commands

RUN = ["run", "--setpoint", "40", "--no-console"]


def c(kind: str, value: float | str | None = None) -> Command:
    return Command(kind, value, "file")


@pytest.mark.parametrize(
    ("line", "expected"),
    [
        ("setpoint 45", c("setpoint", 45.0)),
        ("  SETPOINT   45.5  # comment", c("setpoint", 45.5)),
        ("manual", c("manual")),
        ("manual 2.5", c("manual", 2.5)),
        ("output 3.1", c("output", 3.1)),
        ("auto", c("auto")),
        ("controller PID", c("controller", "pid")),
        ("ack", c("ack")),
        ("stop", c("stop")),
        ("", None),
        ("   # only a comment", None),
    ],
)
def test_parse_good_lines(line: str, expected: Command | None) -> None:
    assert parse_line(line) == expected


@pytest.mark.parametrize(
    ("line", "why"),
    [
        ("setpoint", "expected: setpoint PCT"),
        ("setpoint abc", "'abc' is not a number"),
        ("setpoint nan", "not a finite number"),
        ("output 1 2", "expected: output VOLTS"),
        ("stop now", "stop takes no value"),
        ("controller", "expected: controller NAME"),
        ("launch", "unknown command"),
        ("x" * 300, "longer than 200"),
    ],
)
def test_bad_lines_become_invalid_commands(line: str, why: str) -> None:
    cmd = parse_line(line, where="ctl:3")
    assert cmd is not None and cmd.kind == "invalid" and cmd.source == "file"
    assert isinstance(cmd.value, str) and why in cmd.value and cmd.value.startswith("ctl:3: ")


def test_regular_file_is_tailed_from_its_end(tmp_path: Path) -> None:
    path = tmp_path / "ctl.txt"
    path.write_text("stop\n")  # an old command: must not be replayed
    inbox = Commands()
    feed = CommandFile(path, inbox)
    feed.open()
    try:
        assert feed.poll() == 0
        with path.open("a") as f:
            f.write("setpoint 45\nbogus\nmanu")
        assert feed.poll() == 2
        assert inbox.drain() == [
            c("setpoint", 45.0),
            c(
                "invalid",
                "ctl.txt:2: 'bogus': unknown command (known: setpoint, manual, "
                "output, auto, controller, ack, stop)",
            ),
        ]
        with path.open("a") as f:
            f.write("al 1.5\n")  # the rest of a line written in two goes
        assert feed.poll() == 1 and inbox.drain() == [c("manual", 1.5)]
        path.write_text("auto\n")  # truncated and rewritten: read from the top
        assert feed.poll() == 1 and inbox.drain() == [c("auto")]
    finally:
        feed.stop()


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this platform")
def test_fifo_survives_writers_coming_and_going(tmp_path: Path) -> None:
    path = tmp_path / "ctl"
    os.mkfifo(path)
    inbox = Commands()
    feed = CommandFile(path, inbox)
    feed.open()
    try:
        assert feed.poll() == 0  # nothing written yet: no block, no EOF
        for line in ("setpoint 42\n", "ack\n"):
            with open(path, "w") as f:  # one writer per line, as `echo x > ctl` does
                f.write(line)
            feed.poll()
        assert inbox.drain() == [c("setpoint", 42.0), c("ack")]
    finally:
        feed.stop()


def test_prepare_checks_the_path_before_the_run(tmp_path: Path) -> None:
    made = prepare(str(tmp_path / "new.txt"))
    assert made.exists() and made.read_text() == ""
    with pytest.raises(UsageError, match="not a regular file or a FIFO"):
        prepare(str(tmp_path))
    with pytest.raises(UsageError, match="cannot create it"):
        prepare(str(tmp_path / "missing-dir" / "ctl"))


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this platform")
def test_run_driven_through_a_fifo(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    """A real run at 10× with --no-console: every line is an event, bad ones are refused."""
    fifo = tmp_path / "ctl"
    os.mkfifo(fifo)
    log = tmp_path / "run.mcap"
    proc = subprocess.Popen(
        [*tankctl_cmd, *RUN, "--speed", "10", "--commands", str(fifo), "--log", str(log)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=subprocess_env,
    )
    try:
        # Opening for writing waits until tankctl has opened its end: no sleep needed.
        with open(fifo, "w") as f:
            f.write("setpoint 45\nsetpoint 95\nmanual 2.5\nfly away\ncontroller pid\nauto\n")
            f.write("stop\n")
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "stopped by file" in out
    events = read_validated(log)["/tank/event"]
    from_file = [e["message"] for e in events if e["details"].get("source") == "file"]
    assert from_file[:3] == [
        "setpoint 40 → 45 %",
        "setpoint refused: setpoint 95 % is above the H alarm (80 %)",
        "manual output 2.500 V",
    ]
    assert any(m.startswith("refused: ctl:4: 'fly away': unknown command") for m in from_file)
    assert "controller ntsmc → pid" in from_file
    assert "stop requested" in from_file
    modes = [e["message"] for e in events if e["kind"] == "mode"]
    assert any("AUTO → MANUAL: by file" in m for m in modes)
    assert any("MANUAL → AUTO: by file" in m for m in modes)


def test_bad_commands_path_is_one_line_exit_2(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    args = ["--speed", "max", "--duration", "1", "--commands", str(tmp_path)]
    out = subprocess.run(
        [*tankctl_cmd, *RUN, *args, "--log", str(tmp_path / "x.mcap")],
        capture_output=True,
        text=True,
        env=subprocess_env,
        timeout=60,
    )
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        f"tankctl run: --commands {tmp_path}: not a regular file or a FIFO"
    ]
    assert not (tmp_path / "x.mcap").exists()


def test_a_full_command_ring_holds_the_rest_back_without_blocking(tmp_path: Path) -> None:
    """In the log writer process the file feeds the command ring (32 slots) and must
    never wait for room: what the ring refuses is offered again at the next poll, in
    order, and the loop takes at most its per-cycle limit."""
    from tankctl.log.ring import COMMAND_SLOTS, Rings
    from tankctl.log.writerprocess import CommandSink
    from tankctl.runtime.commandring import RingCommands
    from tankctl.runtime.loop import COMMANDS_PER_CYCLE

    rings = Rings.init(bytearray(Rings.nbytes(2, 2)), 2, 2)
    loop_side = RingCommands(rings)
    path = tmp_path / "ctl.txt"
    path.write_text("")
    feed = CommandFile(path, CommandSink(rings), wait_for_room=False)
    feed.open()
    try:
        n = COMMAND_SLOTS + 20
        with path.open("a") as f:
            f.write("".join(f"setpoint {i}\n" for i in range(n)))
        assert feed.poll() == COMMAND_SLOTS  # the ring is full: returns at once
        assert feed.poll() == 0
        taken: list[float] = []
        for _ in range(n):  # more cycles than needed: a stall fails, never hangs
            if len(taken) == n:
                break
            batch = loop_side.drain(COMMANDS_PER_CYCLE)  # one cycle of the loop
            assert 0 < len(batch) <= COMMANDS_PER_CYCLE
            taken += [cmd.value for cmd in batch if isinstance(cmd.value, float)]
            feed.poll()
        assert taken == [float(i) for i in range(n)] and loop_side.empty()
    finally:
        feed.stop()
