"""``tankctl.live_plot``: at most 2 updates a second, every sample and event of the log
in the figure, status lines where there is no display, and a session's ``rig.plot()``."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
from mcap_check import read_validated

import tankctl
from tankctl.api.follow import Follow
from tankctl.api.liveplot import MARKED, LivePlot
from tankctl.core.errors import UsageError
from tankctl.log.read import read_run


class FakeClock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


@pytest.fixture(scope="module")
def log_bytes(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    path = tmp_path_factory.mktemp("liveplot") / "run.mcap"
    tankctl.run(setpoint_pct=40, speed="max", duration_s=250, log=path)
    read_validated(path)
    return path.read_bytes()


def test_a_growing_log_is_redrawn_at_most_twice_a_second_to_its_end(
    log_bytes: bytes, tmp_path: Path
) -> None:
    path = tmp_path / "growing.mcap"
    path.write_bytes(b"")
    clock, out = FakeClock(), io.StringIO()
    plot = LivePlot(Follow(path, clock=clock), every_s=0.5, display="text", out=out, clock=clock)
    step = len(log_bytes) // 40
    draws = []
    for i in range(1, 41):  # the file grows every 0.1 s; polled every 0.1 s
        with open(path, "ab") as f:
            f.write(log_bytes[(i - 1) * step : i * step if i < 40 else None])
        clock.t = i * 0.1
        if plot.update():
            draws.append(clock.t)
    assert plot.end is not None and plot.end.kind == "finished"
    gaps = np.diff(draws[:-1])  # the last one: the run ended, drawn at once
    assert len(draws) >= 3 and (gaps >= 0.5 - 1e-9).all()
    full = read_run(path)
    assert (plot.samples["level_pct"] == full.samples["level_pct"]).all()
    text = out.getvalue().splitlines()
    assert text[-1] == "ended: finished: finished; output 0 V"
    assert sum(line.startswith("t ") for line in text) == len(draws)
    assert sum("alarm: LL level" in line for line in text) == 1  # each event once


def test_the_figure_holds_every_sample_and_marks_the_events(
    log_bytes: bytes, tmp_path: Path
) -> None:
    pytest.importorskip("matplotlib")
    path = tmp_path / "done.mcap"
    path.write_bytes(log_bytes)
    plot = tankctl.live_plot(path, display="text", out=io.StringIO())
    assert plot.end is not None and plot.end.kind == "finished"
    fig = plot.figure()
    top, bottom = fig.axes
    level, setpoint = top.get_lines()[:2]
    full = read_run(path)
    assert (level.get_ydata() == full.samples["level_pct"]).all()
    assert (setpoint.get_ydata() == full.samples["setpoint_pct"]).all()
    assert (bottom.get_lines()[0].get_ydata() == full.samples["u_v"]).all()
    marked = [e for e in full.events if e["kind"] in MARKED]
    assert len(top.get_lines()) - 2 == len(bottom.get_lines()) - 1 == len(marked) >= 4  # marks
    assert plot.png()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_session_updates_its_plot_from_its_own_loop(tmp_path: Path) -> None:
    out = io.StringIO()
    with tankctl.open_rig("sim", speed="max", setpoint_pct=40, log=tmp_path / "s.mcap") as rig:
        for _t in rig.clock(300):
            rig.set_output_v(3.1 + 0.5 * (40.0 - rig.level_pct()))
            plot = rig.plot(every=50, display="text", out=out, every_s=0.5)
        assert tankctl.live_plot(rig) is plot  # the session's one plot
    assert plot.end is None  # lock-step: the log is written 1000 samples at a time
    assert rig.plot() is plot and plot.end is not None and plot.end.kind == "finished"
    assert len(plot.samples["t_s"]) == len(rig.read()) > 3000
    assert out.getvalue().splitlines()[-1] == "ended: finished: session closed; output 0 V"
    read_validated(tmp_path / "s.mcap")


def test_bad_live_plot_options_are_one_clear_error(tmp_path: Path) -> None:
    with pytest.raises(UsageError, match=r"every_s must be >= 0.5 s"):
        tankctl.live_plot(tmp_path / "x.mcap", every_s=0.1)
    with pytest.raises(UsageError, match=r"display must be auto, notebook or text"):
        tankctl.live_plot(tmp_path / "x.mcap", display="tv")
    with tankctl.open_rig("sim", speed="max", log=tmp_path / "e.mcap") as rig:
        for _t in rig.clock(1):
            with pytest.raises(UsageError, match="every must be a whole number of cycles"):
                rig.plot(every=0)


class ThreadsSeen(io.StringIO):
    """Status lines, and the threads that wrote them."""

    def __init__(self) -> None:
        super().__init__()
        self.threads: set[str] = set()

    def write(self, text: str) -> int:
        import threading

        self.threads.add(threading.current_thread().name)
        return super().write(text)


def test_a_real_time_session_redraws_from_a_thread_of_its_own(tmp_path: Path) -> None:
    """In real time the redraw must not hold up the session's answer to the next cycle."""
    out = ThreadsSeen()
    with tankctl.open_rig("sim", speed=1, log=tmp_path / "rt.mcap") as rig:
        for _t in rig.clock(2.5):
            rig.set_output_v(3.0)
            plot = rig.plot(every=5, display="text", out=out, every_s=0.5)
    assert plot.draws >= 2 and "tankctl-plot" in out.threads
    rig.plot()  # after the block: in this thread, to the end
    assert plot.end is not None and plot.end.kind == "finished"
    read_validated(tmp_path / "rt.mcap")
