"""End to end: ``tankctl run --speed 10`` inside tmux, driven with send-keys and read
with capture-pane; then the events in the MCAP log. Polls the screen (never a fixed
delay) with a timeout."""

from __future__ import annotations

import json
import os
import shlex
import shutil
import signal
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_check import read_validated

pytestmark = pytest.mark.skipif(shutil.which("tmux") is None, reason="tmux is not installed")

TIMEOUT_S = 30.0


class Pane:
    def __init__(self, socket: Path, env: dict[str, str]):
        self.socket = socket
        self.env = env

    def tmux(self, *args: str) -> str:
        out = subprocess.run(
            ["tmux", "-S", str(self.socket), "-f", os.devnull, *args],
            capture_output=True,
            text=True,
            env=self.env,
            timeout=10,
            check=True,
        )
        return out.stdout

    def screen(self) -> str:
        # -J joins wrapped lines: the one-line stty output must not split a word.
        return self.tmux("capture-pane", "-p", "-J", "-t", "run")

    def keys(self, *keys: str) -> None:
        self.tmux("send-keys", "-t", "run", *keys)

    def wait_for(self, *texts: str, timeout_s: float = TIMEOUT_S) -> str:
        deadline = time.monotonic() + timeout_s
        while True:
            screen = self.screen()
            if all(t in screen for t in texts):
                return screen
            if time.monotonic() > deadline:
                missing = [t for t in texts if t not in screen]
                raise AssertionError(f"not on screen after {timeout_s} s: {missing}\n{screen}")
            time.sleep(0.05)  # polling interval, not a wait for the run


@pytest.fixture
def pane(tmp_path: Path, subprocess_env: dict[str, str]) -> Iterator[Pane]:
    # A socket path in the test's own directory: the cleanup below reaches the same
    # server (it used -L, a socket *name*, and left every failed test's server running).
    p = Pane(tmp_path / "tmux.sock", subprocess_env)
    yield p
    subprocess.run(
        ["tmux", "-S", str(p.socket), "kill-server"], capture_output=True, env=subprocess_env
    )


def test_console_in_tmux(
    pane: Pane, tmp_path: Path, tankctl_cmd: list[str], load_tolerant_config: Path
) -> None:
    log = tmp_path / "console.mcap"
    run = shlex.join(
        [
            *tankctl_cmd,
            *("run", "--config", str(load_tolerant_config)),
            *("--speed", "10", "--setpoint", "40", "--log", str(log)),
        ]
    )
    # After tankctl: its exit code and the terminal mode, to check it was restored.
    shell = f"{run}; echo tankctl-exit=$?; stty -a | tr -s ' \\n' ' '; echo; echo stty-done; read _"
    pane.tmux("new-session", "-d", "-x", "120", "-y", "40", "-s", "run", shell)

    # all in one wait: a capture can fall between two halves of a redraw
    pane.wait_for("SIMULATED TANK (fopdt)", " AUTO ", " NTSMC ", "gains default")
    # The header shortens a long path from the left ("…"): its tail must be there.
    pane.wait_for(f"{log.parent.name}/{log.name}", "LEVEL %", " loop: missed ")
    pane.keys("d")
    pane.wait_for("details (d: back to the summary)", "ntsmc gains (default):")
    pane.keys("d")
    pane.wait_for(" loop: missed ")

    # Resize: 80 × 24 gets the compact values line, back to 120 × 40 the large digits.
    pane.tmux("resize-window", "-t", "run", "-x", "80", "-y", "24")
    screen = pane.wait_for(" %  setpoint ", " %  pump ")
    assert "LEVEL %" not in screen, screen
    pane.tmux("resize-window", "-t", "run", "-x", "120", "-y", "40")
    pane.wait_for("LEVEL %", "SETPOINT %")

    pane.keys("s")
    pane.wait_for("setpoint % (0..80; Enter sets, Esc cancels) >")
    pane.keys("4", "5", "Enter")
    pane.wait_for("setpoint 40 → 45 %  [console]")
    pane.keys("Up")
    pane.wait_for("setpoint 45 → 46 %  [console]")

    pane.keys("m")
    pane.wait_for(" MANUAL ", "AUTO → MANUAL: by console", "manual output")
    pane.keys("o", "2", ".", "5", "Enter")
    pane.wait_for("manual output 2.500 V  [console]", "manual output 2.50 V")
    pane.keys("Left")
    pane.wait_for("manual output 2.400 V  [console]")
    pane.keys("a")
    pane.wait_for(" AUTO ", "MANUAL → AUTO: by console")

    pane.keys("q")
    pane.wait_for("Stop the run? The pump goes to 0 V and the log is finished. [y/N]")
    pane.keys("y")
    screen = pane.wait_for("tankctl-exit=0", "stty-done")
    assert "run ended: stopped by console (exit 0)" in screen
    assert "last events:" in screen
    # The terminal is back in canonical mode with echo, and Ctrl-Z works again.
    stty = screen.split("tankctl-exit=0", 1)[1].split("stty-done")[0].replace("\n", " ")
    assert " icanon " in stty and " echo " in stty and "susp = ^Z" in stty, stty

    events = read_validated(log)["/tank/event"]
    console = [e["message"] for e in events if e["details"].get("source") == "console"]
    assert console[:2] == ["setpoint 40 → 45 %", "setpoint 45 → 46 %"]
    assert "manual output 2.500 V" in console and "manual output 2.400 V" in console
    assert console[-1] == "stop requested"
    modes = [e["message"] for e in events if e["kind"] == "mode"]
    assert "AUTO → MANUAL: by console" in modes and "MANUAL → AUTO: by console" in modes
    assert modes[-1] == "STOPPED: stopped by console; output 0 V"


def test_regulation_view_zoom_cleared_alarm_and_a_whole_header_at_80x24(
    pane: Pane, tmp_path: Path, tankctl_cmd: list[str], load_tolerant_config: Path
) -> None:
    """From an empty tank to 40 %: the L alarm is active, then cleared (grey, not in the
    active style); once the level has settled the trend zooms around the setpoint and
    says so; at 80 × 24 the header is whole."""
    log = tmp_path / "regulate.mcap"
    run = shlex.join(
        [
            *tankctl_cmd,
            *("run", "--config", str(load_tolerant_config)),
            *("--speed", "10", "--setpoint", "40", "--log", str(log)),
        ]
    )
    pane.tmux("new-session", "-d", "-x", "80", "-y", "24", "-s", "run", f"{run}; read _")
    screen = pane.wait_for(" AUTO ", "full range")
    first, second = screen.splitlines()[:2]
    assert first.startswith(" SIMULATED TANK (fopdt)") and " AUTO " in first
    assert " NTSMC " in first and "run 0:" in first and first.rstrip().endswith("10× real time")
    assert second.startswith(" gains default · period 0.1 s · log ")
    assert second.rstrip().endswith(" KiB)") and len(first) <= 80 and len(second) <= 80
    screen = pane.wait_for(" L cleared", timeout_s=60)  # not "LL cleared": that comes first
    # In colour: the cleared alarm is grey, never the active alarm's red background.
    styled = pane.tmux("capture-pane", "-p", "-e", "-t", "run")
    line = next(x for x in styled.splitlines() if " L cleared" in x)
    before = line[: line.index(" L cleared")]
    sgr = before[before.rindex("\x1b[") :]
    assert "41" not in sgr.split(";") and "41m" not in sgr, repr(sgr)  # no red background
    assert "ALARM L" not in screen
    pane.wait_for("zoom 40.00 ± ", timeout_s=120)  # near the setpoint: zoomed (± up to 3 %)
    screen = pane.wait_for("zoom 40.00 ± 1 %", timeout_s=120)  # settled: ±1 %
    chart = screen[screen.index("zoom 40.00 ± 1 %") :]
    assert " 41.00 ┤" in chart and " 39.00 ┤" in chart, screen
    assert "now" in chart and "┴-1m" in chart
    pane.keys("q")
    pane.wait_for("[y/N]")
    pane.keys("y")
    pane.wait_for("run ended: stopped by console (exit 0)")
    alarms = [e for e in read_validated(log)["/tank/event"] if e["kind"] == "alarm"]
    states = [(a["details"]["alarm"], a["details"]["active"]) for a in alarms]
    assert states.index(("L", True)) < states.index(("L", False))


def test_terminal_hangup_stops_at_zero_with_a_finished_log(
    pane: Pane, tmp_path: Path, tankctl_cmd: list[str]
) -> None:
    """The SSH link drops (here: the tmux server dies): SIGHUP, 0 V, log finished, and
    the supervisor (the pane's process) ends after its child."""
    log = tmp_path / "hup.mcap"
    run = shlex.join([*tankctl_cmd, "run", "--speed", "10", "--setpoint", "40"])
    pane.tmux("new-session", "-d", "-x", "100", "-y", "30", "-s", "run", f"{run} --log {log}")
    pane.wait_for(" AUTO ", " loop: missed ")
    # The pane's process is tankctl (the supervisor; sh -c execs a single command).
    pid = int(pane.tmux("display-message", "-p", "-t", "run", "#{pane_pid}"))
    cmdline = Path(f"/proc/{pid}/cmdline")
    if cmdline.exists():
        assert b"tankctl" in cmdline.read_bytes()
    pane.tmux("kill-server")
    deadline = time.monotonic() + TIMEOUT_S
    while _alive(pid):
        assert time.monotonic() < deadline, "tankctl still running after the hangup"
        time.sleep(0.05)
    events = read_validated(log)["/tank/event"]
    last = events[-1]
    assert last["kind"] == "mode"
    # SIGHUP reaches the loop process itself, or as SIGTERM from the supervisor: first wins.
    assert last["message"] in (
        "STOPPED: terminated (hang-up (SIGHUP)); output 0 V",
        "STOPPED: terminated (SIGTERM); output 0 V",
    ), last["message"]
    assert last["details"]["exit_code"] == 130


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_console_in_a_child_process_and_ctrl_c(
    pane: Pane, tmp_path: Path, tankctl_cmd: list[str]
) -> None:
    """As under a supervisor: tankctl is a child that inherits the terminal, and the
    parent ignores SIGINT. Keys still work, and Ctrl-C typed on the terminal (SIGINT to
    the foreground process group) is still a safe stop."""
    log = tmp_path / "child.mcap"
    child = [*tankctl_cmd, "run", "--speed", "10", "--setpoint", "40", "--log", str(log)]
    parent = (
        "import signal, subprocess, sys; signal.signal(signal.SIGINT, signal.SIG_IGN); "
        f"sys.exit(subprocess.call({child!r}))"
    )
    shell = f"{shlex.join([tankctl_cmd[0], '-c', parent])}; echo parent-exit=$?; read _"
    pane.tmux("new-session", "-d", "-x", "120", "-y", "40", "-s", "run", shell)
    pane.wait_for("SIMULATED TANK (fopdt)", " AUTO ")
    pane.keys("PPage")
    pane.wait_for("setpoint 40 → 45 %  [console]")
    pane.keys("C-c")
    screen = pane.wait_for("parent-exit=130")
    assert "run ended: interrupted (Ctrl-C) (exit 130)" in screen
    events = read_validated(log)["/tank/event"]
    assert events[-1]["message"] == "STOPPED: interrupted (Ctrl-C); output 0 V"


def _children(pid: int) -> list[int]:
    found = []
    for status in Path("/proc").glob("[0-9]*/status"):
        try:
            fields = dict(
                line.split(":\t", 1) for line in status.read_text().splitlines() if ":\t" in line
            )
        except OSError:
            continue  # ended while we looked
        if int(fields.get("PPid", "0").strip()) == pid:
            found.append(int(status.parent.name))
    return found


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="finds the loop process through /proc")
def test_a_killed_loop_leaves_the_terminal_usable(
    pane: Pane, tmp_path: Path, tankctl_cmd: list[str]
) -> None:
    """SIGKILL to the loop process while the console has the keyboard in no-echo mode:
    the supervisor drives 0 V, puts the terminal mode back and says what happened."""
    log = tmp_path / "killed.mcap"
    run = shlex.join([*tankctl_cmd, "run", "--speed", "10", "--setpoint", "40", "--log", str(log)])
    shell = f"{run}; echo tankctl-exit=$?; stty -a | tr -s ' \\n' ' '; echo; echo stty-done; read _"
    pane.tmux("new-session", "-d", "-x", "120", "-y", "40", "-s", "run", shell)
    pane.wait_for("SIMULATED TANK (fopdt)", " AUTO ", " loop: missed ")
    shell_pid = int(pane.tmux("display-message", "-p", "-t", "run", "#{pane_pid}"))
    (supervisor,) = _children(shell_pid)
    # The loop process is the supervisor's child that is not the console's view process.
    loops = [
        pid
        for pid in _children(supervisor)
        if b"tankctl.console.view" not in Path(f"/proc/{pid}/cmdline").read_bytes()
    ]
    assert len(loops) == 1, loops
    os.kill(loops[0], signal.SIGKILL)
    screen = pane.wait_for("tankctl-exit=1", "stty-done")
    assert "was killed by SIGKILL; supervisor: virtual output register at 0 V" in screen
    stty = screen.split("tankctl-exit=1", 1)[1].split("stty-done")[0].replace("\n", " ")
    assert " icanon " in stty and " echo " in stty, stty
    read_validated(log)  # finished and schema-valid
    # The supervisor's notes are the last records written. In file order: by log time
    # they need not be last, since at --speed 10 the loop's events carry run time
    # (10x wall time) and the notes wall time.
    with open(log, "rb") as f:
        written = [
            json.loads(m.data)
            for _, channel, m in make_reader(f).iter_messages(log_time_order=False)
            if channel.topic == "/tank/event"
        ]
    assert [e["details"].get("source") for e in written[-2:]] == ["supervisor", "supervisor"]
