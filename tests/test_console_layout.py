"""The console screen rendered to a captured rich Console from fixed snapshot data."""

from __future__ import annotations

import io
import math
import os
from dataclasses import replace

import msgspec
import pytest
from rich.console import Console

from tankctl.console import layout
from tankctl.console.digits import big
from tankctl.console.snapshot import Snapshot, Static
from tankctl.console.trend import TrendBuffer, braille_chart
from tankctl.log.schema import Event, Percentiles, Stats

STATIC = Static(
    backend="sim",
    description="SIMULATED TANK (fopdt)",
    gains_name="tuned",
    log_path="runs/20261213T120000Z-ntsmc.mcap",
    period_s=0.1,
    speed=10.0,
    setpoint_max_pct=80.0,
    u_min_v=0.0,
    u_max_v=5.0,
    laws=("ntsmc", "tsmc", "smc", "pid"),
    alarm_levels=(("HH", 90.0), ("H", 80.0), ("L", 5.0), ("LL", 2.0)),
)


def stats() -> Stats:
    lat = Percentiles(61.0, 95.0, 131.0)
    other = Percentiles(10.0, 20.0, 30.0)
    timings = {f: other for f in Stats.__struct_fields__ if f.endswith("_us")}
    timings["lateness_us"] = lat
    return Stats(t_s=120.0, window_s=1.0, samples=10, misses=3, dropped=0, queue_depth=2, **timings)


def trend() -> TrendBuffer:
    t = TrendBuffer(window_s=300.0)
    for k in range(3000):
        t_s = k * 0.1
        t.add(t_s, (min(t_s / 2.0, 45.0), 45.0 if t_s > 50 else 40.0, 5.0 if t_s < 90 else 3.9))
    return t


def snapshot(**changes: object) -> Snapshot:
    events = (
        Event(121.0, "setpoint", "setpoint 40 → 45 %", {"source": "console"}),
        Event(100.0, "mode", "MANUAL → AUTO: by console", {}),
        Event(0.0, "run", "loop started", {}),
    )
    snap = Snapshot(
        static=STATIC,
        t_s=3723.4,
        started=True,
        mode="AUTO",
        controller="ntsmc",
        gains={"alpha": 0.1, "beta": 0.35, "h1": 4e-05, "k": 0.037},
        setpoint_pct=45.0,
        path_pct=45.0,
        level_pct=40.02,
        u_v=3.13,
        u_unclamped_v=3.13,
        e_v=0.2490,
        s=-0.0031,
        status="OK",
        manual_u_v=0.0,
        alarms=(),
        events=events,
        stats=stats(),
        misses=3,
        dropped=0,
        log_bytes=271 * 1024,
        trend=trend(),
        render_ms=1.5,
    )
    return replace(snap, **changes)  # type: ignore[arg-type]


def screen(snap: Snapshot, width: int = 120, height: int = 40, ascii_only: bool = False) -> str:
    con = Console(file=io.StringIO(), width=width, height=height, record=True, color_system=None)
    con.print(layout.render(snap, width, height, ascii_only=ascii_only))
    return con.export_text()


def test_header_names_the_backend_mode_controller_gains_time_and_log() -> None:
    text = screen(snapshot())
    first, second = text.splitlines()[:2]
    assert first.startswith(" SIMULATED TANK (fopdt) ")
    assert " AUTO " in first and " NTSMC " in first
    assert "run 1:02:03" in first and "10× real time" in first
    assert "gains tuned · period 0.1 s" in second
    assert "runs/20261213T120000Z-ntsmc.mcap (271 KiB)" in second
    assert "alpha=" not in text  # the gains' values are in the details view (d)
    assert "alpha=0.1 beta=0.35 h1=4e-05 k=0.037" in screen(snapshot(details=True))


@pytest.mark.parametrize(
    "log_path",
    [
        "runs/20261213T120000Z-ntsmc.mcap",
        "/home/lab/experiments/2026/december/tank-rig-b/runs/20261213T120000Z-ntsmc.mcap",
        "/data/" + "a-very-long-file-name-" * 4 + "ntsmc.mcap",
    ],
)
@pytest.mark.parametrize("mode", ["AUTO", "TRIPPED", "MANUAL"])
def test_header_is_complete_at_80_by_24(log_path: str, mode: str) -> None:
    """Nothing in the header is cut at 80 columns: only the log path is shortened, with
    a visible '…', and its file name's end (.mcap) stays."""
    hw = replace(STATIC, backend="daqmx", description="Dev1 (PCI-6024E)", log_path=log_path)
    for static in (replace(STATIC, log_path=log_path), hw):
        first, second = screen(snapshot(static=static, mode=mode), 80, 24).splitlines()[:2]
        assert len(first) <= 80 and len(second) <= 80
        for needle in (f" {mode} ", " NTSMC ", "run 1:02:03"):
            assert needle in first
        assert first.rstrip().endswith("real time")
        relay = " · relay OFF" if static is hw else ""  # a rig whose relay is not driven
        assert f"gains tuned · period 0.1 s{relay} · log " in second
        assert second.rstrip().endswith(".mcap (271 KiB)")
        assert (log_path in second) != ("…" in second)


@pytest.mark.parametrize(
    ("backend", "relay", "shown"),
    [
        ("sim", "off", None),
        ("sim", "held", "relay held"),
        ("sim", "dropped", "relay DROPPED"),
        ("daqmx", "toggling", "relay toggling"),
        ("daqmx", "off", "relay OFF"),
    ],
)
def test_the_header_shows_the_heartbeat_relay(backend: str, relay: str, shown: str | None) -> None:
    static = replace(STATIC, backend=backend)
    second = screen(snapshot(static=static, heartbeat_relay=relay), 80, 24).splitlines()[1]
    if shown is None:
        assert "relay" not in second
    else:
        assert f"period 0.1 s · {shown} · log " in second


def test_hardware_banner_cannot_look_like_the_sim() -> None:
    hw = replace(STATIC, backend="daqmx", description="Dev1 (PCI-6024E)", speed=1.0)
    text = screen(snapshot(static=hw))
    assert text.splitlines()[0].startswith(" HARDWARE Dev1 (PCI-6024E) ")
    assert "SIMULATED" not in text and "real time" in text
    assert layout.banner(snapshot(static=hw))[1] == layout.HW_BANNER
    assert layout.banner(snapshot())[1] == layout.SIM_BANNER


def test_large_values_and_details() -> None:
    lines = screen(snapshot()).splitlines()
    labels = next(i for i, line in enumerate(lines) if "LEVEL %" in line)
    assert "SETPOINT %" in lines[labels] and "PUMP V" in lines[labels]
    for r, row in enumerate(big("40.02")):
        assert row in lines[labels + 1 + r]
    for r, row in enumerate(big("45.00")):  # as many decimals as the level
        assert row in lines[labels + 1 + r]
    for r, row in enumerate(big("3.13")):
        assert row in lines[labels + 1 + r]
    block = "\n".join(lines[labels : labels + 4])
    assert "error  +4.98 % (+0.2490 V)" in block
    assert "s      -0.0031" in block
    assert "pump   in range (law 3.13 V)" in block
    assert "sensor OK" in block


def test_clamped_manual_and_tripped_pump_notes() -> None:
    assert "CLAMPED (law asks 7.20 V)" in screen(snapshot(u_v=5.0, u_unclamped_v=7.2))
    manual = screen(snapshot(mode="MANUAL", manual_u_v=2.5, u_v=2.5, u_unclamped_v=math.nan))
    assert " MANUAL " in manual.splitlines()[0] and "manual output 2.50 V" in manual
    tripped = screen(snapshot(mode="TRIPPED", u_v=0.0, alarms=("HH", "H"), status="SENSOR_FAULT"))
    assert " TRIPPED " in tripped.splitlines()[0]
    assert "forced to 0 V (TRIPPED)" in tripped
    assert "ALARM HH H" in tripped and "sensor SENSOR_FAULT" in tripped


def test_events_newest_first_with_their_source() -> None:
    text = screen(snapshot())
    a = text.index("setpoint 40 → 45 %  [console]")
    b = text.index("MANUAL → AUTO: by console")
    c = text.index("loop started")
    assert a < b < c
    assert "alarms: none active" in text


def test_loop_health_is_one_line_until_d_opens_the_details() -> None:
    text = screen(snapshot())
    assert " loop: missed 3  dropped 0  late max 131 µs run time  log 271 KiB   d: details" in text
    assert "missed deadlines" not in text and "period 0.1 s (10 Hz)" not in text
    text = screen(snapshot(details=True))
    assert "details (d: back to the summary)" in text
    assert "period 0.1 s (10 Hz), 10× real time" in text
    # 10 samples in the 1 s window: a p99 would be the max, so it is not shown
    assert "lateness, run time, last 1 s:" in text
    assert "  p50 61 µs  max 131 µs" in text and "p99" not in text
    assert "missed deadlines 3  dropped 0  queue 2" in text
    assert "log 271 KiB" in text
    assert "console 1.5 ms CPU per frame" in text
    many = msgspec.structs.replace(stats(), samples=1000)
    assert "  p50 61 µs  p99 95 µs  max 131 µs" in screen(snapshot(details=True, stats=many))
    narrow = screen(snapshot(details=True), 80, 24)
    assert "ntsmc gains (tuned):" in narrow and "alpha=0.1" in narrow


def test_legend_lists_every_key_and_prompt_replaces_the_hint() -> None:
    text = screen(snapshot())
    for key in ("↑/↓ +/-", "PgUp/PgDn", "type setpoint", "MANUAL", "AUTO", "output ±0.1 V"):
        assert key in text
    for key in ("controller", "acknowledge", "details", "stop"):
        assert key in text
    assert "Ctrl-C: safe stop" in text.splitlines()[-1]
    prompt = screen(snapshot(prompt="setpoint % (0..80; Enter sets, Esc cancels) > 45_"))
    assert prompt.splitlines()[-1].strip() == "setpoint % (0..80; Enter sets, Esc cancels) > 45_"
    nokeys = screen(snapshot(keys=False))
    assert "keys off" in nokeys.splitlines()[-1]


def test_trends_show_level_setpoint_and_pump() -> None:
    text = screen(snapshot())
    assert "level % ⣿  setpoint % ──" in text and "pump output V" in text
    pump = text.index("pump output V")
    assert "5.0 ┤" in text[pump:] and "0.0 ┤" in text[pump:]
    braille = [ch for ch in text if 0x2800 < ord(ch) <= 0x28FF]
    assert len(braille) > 150


@pytest.mark.parametrize(("width", "height"), [(120, 40), (80, 24), (200, 60), (60, 15), (30, 6)])
def test_every_size_fills_the_screen_exactly(width: int, height: int) -> None:
    text = screen(snapshot(), width, height)
    lines = text.split("\n")
    if lines[-1] == "":
        lines.pop()
    assert len(lines) == height
    assert all(len(line) <= width for line in lines)
    assert lines[0].startswith(" SIMULATED TANK")  # the banner survives every size


def test_small_terminal_keeps_values_on_one_line() -> None:
    text = screen(snapshot(), 80, 24)
    assert "level 40.02 %  setpoint 45.00 %  pump 3.13 V" in text
    assert " loop: missed 3  dropped 0  late max 131 µs run time" in text
    assert "┗━┛" not in text.split("\n")[2]


def test_ascii_only_terminal_gets_no_braille() -> None:
    text = screen(snapshot(), ascii_only=True)
    assert not any(0x2800 <= ord(ch) <= 0x28FF for ch in text)
    assert "*" in text and "level % *  setpoint % --" in text


# --- the level trend for regulation ---------------------------------------------------------


def settled_trend(sp: float = 45.0, ripple: float = 0.3) -> TrendBuffer:
    """A step to ``sp`` at 50 s, then 150 s of regulation within ±ripple/2."""
    t = TrendBuffer(window_s=300.0)
    for k in range(3000):
        t_s = k * 0.1
        level = min(t_s / 2.0, sp) if t_s < 150 else sp + ripple * ((k % 37) / 37 - 0.5)
        t.add(t_s, (level, sp if t_s > 50 else 40.0, 3.9))
    return t


def chart_lines(text: str) -> list[str]:
    lines = text.splitlines()
    top = next(i for i, line in enumerate(lines) if "level % " in line)
    end = next(i for i, line in enumerate(lines) if "pump output V" in line)
    return lines[top:end]


def test_level_trend_zooms_around_the_setpoint_once_settled() -> None:
    snap = snapshot(trend=settled_trend(), level_pct=45.02, setpoint_pct=45.0, t_s=300.0)
    chart = chart_lines(screen(snap))
    assert "zoom 45.00 ± 1 %" in chart[0]
    assert chart[1].startswith(" 46.00 ┤") and chart[-2].startswith(" 44.00 ┤")
    # the setpoint is a line of ─ beside the level's braille dots (no colour needed)
    assert "─" in "".join(chart[1:-1])
    # time ticks: minutes before now
    assert "-5m" in chart[-1] and "┴-1m" in chart[-1] and chart[-1].rstrip().endswith("now")
    # H/L lines are outside a ±1 % zoom: not drawn
    assert "┈" not in "".join(chart)


def test_level_trend_shows_the_full_range_with_h_and_l_during_a_transient() -> None:
    t = TrendBuffer(window_s=300.0)
    for k in range(600):  # rising through 0..85 %, far from the 45 % setpoint
        t.add(k * 0.1, (k * 0.14, 45.0, 5.0))
    chart = chart_lines(screen(snapshot(trend=t, t_s=60.0, level_pct=84.0), 120, 40))
    assert "full range" in chart[0]
    gutter = [line[:7].strip() for line in chart[1:-1]]
    assert "H" in gutter and any("L" in g for g in gutter)  # alarm lines labelled on the axis
    assert "┈" in "".join(chart)


def test_a_wider_ripple_zooms_out_and_a_big_error_leaves_zoom() -> None:
    wide = snapshot(trend=settled_trend(ripple=2.0), t_s=300.0)
    assert "zoom 45.00 ± 1.5 %" in chart_lines(screen(wide))[0]
    far = snapshot(trend=settled_trend(sp=45.0), setpoint_pct=55.0, t_s=300.0)
    assert "full range" in chart_lines(screen(far))[0]


# --- alarms ------------------------------------------------------------------------------------


def _spans(snap: Snapshot, needle: str) -> set[str]:
    frame = layout.render(snap, 120, 40)
    for line in frame.lines:
        at = line.plain.find(needle)
        if at >= 0:
            return {str(sp.style) for sp in line.spans if sp.start <= at < sp.end}
    raise AssertionError(f"{needle!r} not on screen")


def test_cleared_alarms_are_grey_active_ones_red_and_a_trip_is_marked_latched() -> None:
    events = (
        Event(130.0, "alarm", "L level 5.3 % back above 5 %", {"alarm": "L", "active": False}),
        Event(20.0, "alarm", "H level 81 % above 80 %", {"alarm": "H", "active": True}),
        Event(2.0, "alarm", "L level 0.0 % below 5 %", {"alarm": "L", "active": True}),
    )
    snap = snapshot(events=events, alarms=("H",))
    text = screen(snap)
    assert "ALARM H" in text and "L cleared" in text and "TRIP LATCHED" not in text
    assert _spans(snap, "ALARM H") == {layout.ALARM_ACTIVE}
    assert _spans(snap, "L cleared") == {layout.ALARM_CLEARED}
    assert layout.ALARM_CLEARED != layout.ALARM_ACTIVE
    assert _spans(snap, "L level 5.3 % back above 5 %") == {layout.ALARM_CLEARED}
    assert _spans(snap, "L level 0.0 % below 5 %") == {"red"}
    tripped = screen(snapshot(events=events, alarms=("HH",), mode="TRIPPED"))
    assert "TRIP LATCHED  (k acknowledges)" in tripped and "ALARM HH" in tripped


def test_before_the_first_sample() -> None:
    snap = snapshot(started=False, level_pct=math.nan, u_v=math.nan, stats=None, t_s=0.0)
    text = screen(snap)
    assert "opening the rig" in text
    assert "lateness — (first stats" in screen(replace(snap, details=True))


# --- trend buffer and chart ---------------------------------------------------------------


def test_trend_columns_keep_min_and_max_and_gaps() -> None:
    t = TrendBuffer(window_s=10.0, buckets=10)
    for k in range(100):
        t_s = k * 0.1
        pump = 5.0 if k % 2 else 0.0  # chattering every sample
        level = math.nan if 50 <= k < 70 else 40.0
        t.add(t_s, (level, 40.0, pump))
    cols = t.columns(2, 10)
    assert all(c == (0.0, 5.0) for c in cols if c is not None)
    level = t.columns(0, 10)
    assert level.count(None) >= 2  # the NaN stretch is a gap, not a zero
    assert t.value_range((0,)) == (40.0, 40.0)


def test_trend_restarts_when_time_goes_back() -> None:
    t = TrendBuffer(window_s=10.0, buckets=10)
    t.add(5.0, (1.0, 1.0, 1.0))
    t.add(1.0, (2.0, 2.0, 2.0))
    assert t.value_range((0,)) == (2.0, 2.0)


def test_braille_chart_draws_a_flat_line_on_the_right_row() -> None:
    # 4 cells = 16 dot rows over 0..100: 25 % is dot row 11 from the top, the
    # bottom dots of the third cell row.
    cols = [(25.0, 25.0)] * 20
    rows = braille_chart([(cols, "green")], 10, 4, 0.0, 100.0)
    plain = [r.plain for r in rows]
    assert plain[2] == "⣀" * 10
    assert plain[0].strip() == plain[1].strip() == plain[3].strip() == ""
    # A full-range band fills every cell.
    band = braille_chart([([(0.0, 100.0)] * 20, "cyan")], 10, 4, 0.0, 100.0)
    assert all(ch == "⣿" for r in band for ch in r.plain)


def test_braille_chart_later_series_wins_a_shared_cell() -> None:
    a = [(50.0, 50.0)] * 4
    rows = braille_chart([(a, "yellow"), (a, "green")], 2, 2, 0.0, 100.0)
    styles = {str(span.style) for row in rows for span in row.spans}
    assert styles == {"green"}


# --- the wire to the view process -------------------------------------------------------------


def test_snapshot_survives_the_wire_to_the_view_process() -> None:
    from tankctl.console.view import (
        decode_static,
        decode_update,
        read_message,
        static_message,
        update_message,
    )

    snap = snapshot(prompt="q?", notice="n", alarms=("H",), u_unclamped_v=math.nan)
    stream = io.BytesIO(
        static_message(STATIC)
        + update_message(snap, [(1.0, 40.0, 45.0, 2.5), (2.0, 41.0, 45.0, 2.6)])
    )
    static_data, update_data = read_message(stream), read_message(stream)
    assert read_message(stream) is None and static_data and update_data
    static = decode_static(static_data)
    assert static == STATIC
    trend = TrendBuffer()
    got = decode_update(update_data, static, trend, render_ms=2.0)
    assert trend.value_range((0,)) == (40.0, 41.0)
    assert got.render_ms == 2.0 and got.trend is trend
    for name in ("mode", "setpoint_pct", "level_pct", "alarms", "events", "stats", "prompt"):
        assert getattr(got, name) == getattr(snap, name), name
    assert math.isnan(got.u_unclamped_v) and got.gains == snap.gains
    assert (
        screen(got).splitlines()[0]
        == screen(replace(snap, trend=trend, render_ms=2.0)).splitlines()[0]
    )


def test_view_process_draws_and_ends_at_end_of_input(tankctl_cmd: list[str]) -> None:
    import subprocess

    from tankctl.console.view import static_message, update_message

    data = static_message(STATIC) + update_message(snapshot(), [(1.0, 40.0, 45.0, 2.5)])
    out = subprocess.run(
        [tankctl_cmd[0], "-m", "tankctl.console.view"],
        input=data,
        capture_output=True,
        timeout=60,
        env={**os.environ, "COLUMNS": "120", "LINES": "40", "TTY_COMPATIBLE": "1"},
    )
    assert out.returncode == 0, out.stderr
    text = out.stdout.decode()
    assert "SIMULATED TANK (fopdt)" in text and "console: 1 frames" in text


def test_a_cleared_alarm_stays_listed_when_newer_events_push_it_off_the_list() -> None:
    overruns = tuple(Event(200.0 - i, "overrun", "2 deadline(s) missed", {}) for i in range(40))
    snap = snapshot(events=overruns[:30], alarm_history=(("L", False), ("LL", False)))
    text = screen(snap)
    assert "L cleared" in text and "LL cleared" in text and "ALARM" not in text
    assert _spans(snap, "L cleared") == {layout.ALARM_CLEARED}


def test_the_alarm_history_crosses_the_wire() -> None:
    from tankctl.console.view import decode_update, read_message, update_message

    snap = snapshot(alarm_history=(("L", False), ("H", True)))
    data = read_message(io.BytesIO(update_message(snap, [])))
    assert data is not None
    got = decode_update(data, STATIC, TrendBuffer())
    assert got.alarm_history == (("L", False), ("H", True))


def test_details_show_the_laws_terms() -> None:
    nan = float("nan")
    terms = (0.5, 1.25, -0.125, 2.0, nan, nan, nan)  # NTSMC: ff, eq, sw, y_ref
    text = screen(snapshot(details=True, terms=terms))
    assert "law terms (V; sum = u before the clamp):" in text
    assert "ff 0.50 eq 1.25 sw -0.12 y_ref 40.0 %" in text
    assert "law terms" not in screen(snapshot(details=True))  # a law without terms
    assert "law terms" not in screen(snapshot(terms=terms))  # the summary view
