"""A refused operator command changes nothing: a ``manual V`` or ``output V`` out of
0..5 V, NaN, infinite or not a number leaves the mode and the pump output as they were,
from every source (console keys, command file, FIFO, Python), because every source's
command goes through the runtime's one dispatch (``Runtime._apply``).

The check is strong: the run with the refused command is sample-identical (output and
mode, every cycle) to the same run without it, and its refusal is an event. One real run
through a FIFO repeats the reported case end to end (``manual 5``, ``auto``, then
``manual 50``: the pump went to 5 V)."""

from __future__ import annotations

import math
import os
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap_check import read_validated

from tankctl.console.commandfile import CommandFile
from tankctl.console.keys import Current, KeyHandler, Limits
from tankctl.hal.sim.register import read_register
from tankctl.runtime.assembly import build_runtime
from tankctl.runtime.clock import VirtualClock
from tankctl.runtime.lockstep import sim_plan
from tankctl.runtime.loop import Command, Commands
from tankctl.runtime.scripted import ScheduledCommands

REFUSED_AT_S = 15.0

REFUSED_LINES = [
    "manual 50",
    "manual 5.01",
    "manual -1",
    "manual nan",
    "manual inf",
    "manual abc",
    "manual 1 2",
    "output 50",
    "output -0.5",
    "output nan",
    "output abc",
]

PYTHON_VALUES: dict[str, list[Command]] = {
    # What a script can put into ``runtime.commands`` that no text parser would make.
    "manual 50": [Command("manual", 50.0, "python")],
    "manual 5.01": [Command("manual", 5.01, "python")],
    "manual -1": [Command("manual", -1, "python")],
    "manual nan": [Command("manual", math.nan, "python")],
    "manual inf": [Command("manual", math.inf, "python")],
    "manual abc": [Command("manual", "abc", "python")],
    "manual 1 2": [Command("manual", True, "python")],  # a bool is not 1 V
    "output 50": [Command("output", 50.0, "python")],
    "output -0.5": [Command("output", -0.5, "python")],
    "output nan": [Command("output", math.nan, "python")],
    "output abc": [Command("output", "3", "python")],
}


def from_console(line: str, mode: str) -> list[Command]:
    """The keys an operator types for ``line``: the console enters volts through the
    ``o`` prompt only (MANUAL is ``m``, with no value); ``manual V`` has no key form."""
    kind, _, value = line.partition(" ")
    if kind != "output":
        pytest.skip("the console has no 'manual V' entry (m, then o)")
    keys = KeyHandler(Limits(0.0, 80.0, 0.0, 5.0, ("ntsmc", "pid")), now=lambda: 0.0)
    cur = Current(setpoint_pct=40.0, manual_u_v=2.0, mode=mode)
    out: list[Command] = []
    for key in ["o", *value, "enter"]:
        out += keys.feed(key, cur)
    return out


def from_file(line: str, tmp_path: Path, fifo: bool) -> list[Command]:
    """``line`` written to a command file or FIFO and read by the real reader."""
    path = tmp_path / ("ctl.fifo" if fifo else "ctl.txt")
    if fifo:
        os.mkfifo(path)
    else:
        path.write_text("")
    inbox = Commands()
    feed = CommandFile(path, inbox)
    feed.open()
    try:
        with open(path, "a" if not fifo else "w") as f:
            f.write(line + "\n")
        feed.poll()
        return inbox.drain()
    finally:
        feed.stop()


def source_commands(source: str, line: str, mode: str, tmp_path: Path) -> list[Command]:
    if source == "python":
        return PYTHON_VALUES[line]
    if source == "console":
        return from_console(line, mode)
    if source == "fifo" and not hasattr(os, "mkfifo"):
        pytest.skip("no FIFOs on this platform")
    return from_file(line, tmp_path, fifo=source == "fifo")


def run(schedule: list[tuple[float, Command]]) -> tuple[dict[str, Any], list[str]]:
    plan = sim_plan(controller="ntsmc", setpoint_pct=40.0, duration_s=30.0, seed=3)
    commands = ScheduledCommands(schedule)
    runtime, _ = build_runtime(plan, clock=VirtualClock(), commands=commands)
    commands.bind(lambda: runtime.t_s)
    runtime.publisher.kept = []
    runtime.run()
    kept = runtime.publisher.kept or []
    samples = {"u_v": np.array([s[6] for s in kept]), "mode": [str(s[10]) for s in kept]}
    events = [e.message for e in runtime.publisher.recent_events]
    return samples, events


CONTEXTS: dict[str, list[tuple[float, Command]]] = {
    # the reported case: a manual value, back to AUTO, then the typo
    "AUTO": [(5.0, Command("manual", 0.5, "test")), (10.0, Command("auto", None, "test"))],
    "MANUAL": [(5.0, Command("manual", 2.0, "test"))],
}


@pytest.mark.parametrize("context", ["AUTO", "MANUAL"])
@pytest.mark.parametrize("line", REFUSED_LINES)
@pytest.mark.parametrize("source", ["console", "file", "fifo", "python"])
def test_a_refused_command_changes_nothing(
    source: str, line: str, context: str, tmp_path: Path
) -> None:
    refused = source_commands(source, line, context, tmp_path)
    assert refused, f"{source} made no command of {line!r}"
    before = CONTEXTS[context]
    base, _ = run(before)
    got, events = run([*before, *((REFUSED_AT_S, cmd) for cmd in refused)])
    assert got["mode"] == base["mode"], "a refused command switched the mode"
    assert np.array_equal(got["u_v"], base["u_v"]), "a refused command moved the output"
    k = int(REFUSED_AT_S / 0.1) + 1
    assert got["mode"][k] == context
    if context == "AUTO":
        assert got["u_v"][k] != 0.5  # the law's output, not the stale manual value
    else:
        assert got["u_v"][k] == 2.0
    assert any("refused" in m for m in events), events[-5:]


def test_a_bare_manual_still_holds_the_last_output_and_a_good_value_is_taken() -> None:
    """What is not refused still works: ``manual`` holds, ``manual 3`` sets 3 V."""
    held, _ = run([(5.0, Command("manual", None, "test"))])
    k = 52
    assert held["mode"][k] == "MANUAL" and held["u_v"][k] == held["u_v"][50]
    taken, _ = run([(5.0, Command("manual", 3.0, "test"))])
    assert taken["mode"][k] == "MANUAL" and taken["u_v"][k] == 3.0


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this platform")
def test_the_reported_fifo_case_never_drives_the_stale_manual_value(
    tmp_path: Path, tankctl_cmd: list[str], subprocess_env: dict[str, str]
) -> None:
    """``manual 5``, ``auto``, ``manual 50`` through a FIFO into a real run: the last is
    refused, the run stays in AUTO, and the pump is at 0 V after the processes are gone."""
    fifo, log, reg = tmp_path / "ctl", tmp_path / "run.mcap", tmp_path / "ao.reg"
    os.mkfifo(fifo)
    proc = subprocess.Popen(
        [*tankctl_cmd, "run", "--setpoint", "40", "--no-console", "--speed", "5",
         "--commands", str(fifo), "--log", str(log), "--sim-ao", str(reg)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=subprocess_env,
    )  # fmt: skip
    try:
        with open(fifo, "w") as f:  # waits for tankctl to open its end: no sleep
            f.write("manual 5\nauto\nmanual 50\nsetpoint 41\nstop\n")
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert read_register(reg).u_v == 0.0
    topics = read_validated(log)
    messages = [e["message"] for e in topics["/tank/event"]]
    assert "output 50 V refused: outside 0..5 V" in messages
    i = messages.index("output 50 V refused: outside 0..5 V")
    modes_after = [m for m in messages[i:] if "→" in m and ("MANUAL" in m or "AUTO" in m)]
    assert not any("→ MANUAL" in m for m in modes_after), modes_after
    t_refused = topics["/tank/event"][i]["t_s"]
    after = [s for s in topics["/tank/sample"] if s["t_s"] > t_refused]
    assert all(s["mode"] != "MANUAL" for s in after)
