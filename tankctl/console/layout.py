"""The console screen, composed line by line from a ``Snapshot``.

``render(snap, width, height)`` returns exactly ``height`` lines, each cropped to
``width``: header, current values, two trends, events | loop health, key
legend, input line. Sections shrink or drop out as the terminal gets smaller
(values go from large digits to one line, trends go last). Plain ``Text``
lines, no tables or panels: rich's layout engine would cost several ms of GIL
per frame, and the render thread shares the interpreter with the loop.
"""

from __future__ import annotations

import math

from rich.console import Console, ConsoleOptions, RenderResult
from rich.segment import Segment
from rich.text import Text

from tankctl.console.digits import big, big_width
from tankctl.console.keys import LEGEND
from tankctl.console.snapshot import Snapshot
from tankctl.console.trend import Mark, braille_chart, nice_range
from tankctl.core.units import v_to_pct
from tankctl.laws.base import TERM_FIELDS

LEVEL_STYLE = "bold green"
SETPOINT_STYLE = "bold yellow"
PUMP_STYLE = "bold cyan"
MODE_STYLES = {
    "AUTO": "bold white on dark_green",
    "MANUAL": "bold black on cyan",
    "TRIPPED": "bold white on red",
    "STOPPED": "bold white on grey35",
}
EVENT_STYLES = {
    "fault": "bold red",
    "alarm": "red",
    "mode": "cyan",
    "setpoint": "yellow",
    "controller": "magenta",
    "operator": "bright_white",
    "overrun": "magenta",
    "dropped": "bold magenta",
    "run": "dim",
}
SIM_BANNER = "bold black on yellow"
HW_BANNER = "bold white on red"
BIG_MIN_WIDTH = 96
HEALTH_WIDTH = 44


class Frame:
    """Lines that already fit: rendered span by span, skipping rich's wrapping pass
    (about half the cost of a frame)."""

    def __init__(self, lines: list[Text]):
        self.lines = lines

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> RenderResult:
        newline = Segment.line()
        for line in self.lines:
            yield from line.render(console)
            yield newline

    def plain(self) -> str:
        return "\n".join(line.plain for line in self.lines)


def render(snap: Snapshot, width: int, height: int, *, ascii_only: bool = False) -> Frame:
    width = max(width, 20)
    height = max(height, 1)
    header = _header(snap, width)
    values = _values(snap, width, big_digits=width >= BIG_MIN_WIDTH and height >= 30)
    legend = _legend(width)
    bottom_line = _input_line(snap)
    fixed = len(header) + len(values) + len(legend) + 1
    rest = height - fixed
    lower_n = min(max(rest // 3, 4), 10) if rest >= 8 else max(rest, 0)
    chart_n = rest - lower_n
    lines = header + values
    if chart_n >= 6:
        level_n = (chart_n * 3) // 5
        lines += _level_chart(snap, width, level_n, ascii_only)
        lines += _pump_chart(snap, width, chart_n - level_n, ascii_only)
    else:
        lower_n = rest
    if lower_n > 0:
        lines += _lower(snap, width, lower_n)
    lines += legend
    lines.append(bottom_line)
    lines = lines[:height]
    while len(lines) < height:
        lines.append(Text())
    for line in lines:
        line.truncate(width, overflow="ellipsis")
    return Frame(lines)


# --- header ---------------------------------------------------------------------------------


RELAY_STYLES = {"dropped": "bold white on red", "off": "bold yellow", "held": "bold green"}
"""The heartbeat relay's state (``hal.relay.RelayState``) in the header."""


def banner(snap: Snapshot) -> tuple[str, str]:
    """(text, style) of the backend banner: it must be impossible to mistake sim for rig."""
    desc = snap.static.description
    if snap.static.backend == "sim":
        return (desc if "SIMULATED" in desc.upper() else f"SIMULATED TANK {desc}"), SIM_BANNER
    return (desc if desc.upper().startswith("HARDWARE") else f"HARDWARE {desc}"), HW_BANNER


def _clock(t_s: float) -> str:
    t = max(int(t_s), 0)
    return f"{t // 3600}:{t // 60 % 60:02d}:{t % 60:02d}"


def _speed(speed: float) -> str:
    if speed == 1.0:
        return "real time"
    if math.isinf(speed):
        return "lock-step"
    return f"{speed:g}× real time"


def _num(x: float | None, fmt: str, missing: str = "—") -> str:
    return format(x, fmt) if isinstance(x, int | float) and math.isfinite(x) else missing


def _us(us: float) -> str:
    return f"{us:.0f} µs" if abs(us) < 10_000 else f"{us / 1000:.1f} ms"


def _header(snap: Snapshot, width: int) -> list[Text]:
    """Two lines that fit whole at 80 columns: what runs (backend, mode, law, run time,
    speed) on the first, the rest on the second; only the log path is shortened."""
    st = snap.static
    text, style = banner(snap)
    line1 = Text(no_wrap=True)
    line1.append(f" {text} ", style)
    line1.append(" ")
    line1.append(f" {snap.mode} ", MODE_STYLES.get(snap.mode, "bold reverse"))
    line1.append(f"  {snap.controller.upper()}", "bold")
    if snap.started:
        line1.append(f"  run {_clock(snap.t_s)}", "bold")
    else:
        line1.append("  opening the rig…", "italic")
    line1.append(f"  {_speed(st.speed)}")
    line2 = Text(no_wrap=True)
    line2.append(" gains ", "dim")
    line2.append(st.gains_name, "bold")
    line2.append(f" · period {st.period_s:g} s", "dim")
    relay = snap.heartbeat_relay
    if relay != "off" or st.backend != "sim":  # a rig whose pump enable tankctl does not hold
        line2.append(" · relay ", "dim")
        shown = relay.upper() if relay in ("dropped", "off") else relay
        line2.append(shown, RELAY_STYLES.get(relay, "bold"))
    line2.append(" · log ", "dim")
    size = f" ({_size(snap.log_bytes)})"
    room = width - line2.cell_len - len(size) - 1
    line2.append(_short_path(st.log_path or "none (not logged)", room), "bold")
    line2.append(size, "dim")
    return [line1, line2]


def _short_path(path: str, room: int) -> str:
    """The path, or its end after '…' when it does not fit (the file name stays whole)."""
    if len(path) <= room:
        return path
    name = path.rsplit("/", 1)[-1]
    if len(name) + 2 > room:  # even the name is too long: keep its start and its end
        keep = max(room - 1, 8)
        return name[: keep - keep // 2] + "…" + name[len(name) - keep // 2 :]
    return "…" + path[len(path) - (room - 1) :]


def _gain(v: object) -> str:
    return format(v, ".4g") if isinstance(v, float) else str(v)


def _size(n: int) -> str:
    if n < 1024 * 1024:
        return f"{n / 1024:.0f} KiB"
    return f"{n / (1024 * 1024):.1f} MiB"


# --- current values ---------------------------------------------------------------------------


def _pump_note(snap: Snapshot) -> tuple[str, str]:
    if snap.mode == "MANUAL":
        return f"manual output {snap.manual_u_v:.2f} V", "bold black on cyan"
    if snap.mode in ("TRIPPED", "STOPPED"):
        return f"forced to 0 V ({snap.mode})", "bold white on red"
    if snap.clamped:
        return f"CLAMPED (law asks {_num(snap.u_unclamped_v, '.2f')} V)", "bold black on yellow"
    return f"in range (law {_num(snap.u_unclamped_v, '.2f')} V)", "green"


def _values(snap: Snapshot, width: int, *, big_digits: bool) -> list[Text]:
    level = _num(snap.level_pct, ".2f", "--.--")
    sp = _num(snap.setpoint_pct, ".2f", "--.--")  # as many decimals as the level
    u = _num(snap.u_v, ".2f", "-.--")
    e_pct = snap.e_v * 20.0  # 5 V span = 100 %
    note, note_style = _pump_note(snap)
    details = [
        Text.assemble(("error  ", "dim"), f"{_num(e_pct, '+.2f')} % ({_num(snap.e_v, '+.4f')} V)"),
        Text.assemble(("s      ", "dim"), _num(snap.s, "+.4g")),
        Text.assemble(("pump   ", "dim"), (note, note_style)),
        Text.assemble(
            ("sensor ", "dim"), (snap.status, "bold green" if snap.status == "OK" else "bold red")
        ),
    ]
    path = ""
    if math.isfinite(snap.path_pct) and abs(snap.path_pct - snap.setpoint_pct) > 0.005:
        path = f" (path {snap.path_pct:.2f})"
    if not big_digits:
        line = Text(no_wrap=True)
        line.append(" level ", "dim")
        line.append(f"{level} %", LEVEL_STYLE)
        line.append("  setpoint ", "dim")
        line.append(f"{sp} %{path}", SETPOINT_STYLE)
        line.append("  pump ", "dim")
        line.append(f"{u} V", PUMP_STYLE)
        line2 = Text(" ", no_wrap=True)
        for d in (details[2], details[0], details[1]):
            line2.append_text(d)
            line2.append("  ")
        return [line, line2]
    cols = (
        ("LEVEL %", level, LEVEL_STYLE),
        (f"SETPOINT %{path}", sp, SETPOINT_STYLE),
        ("PUMP V", u, PUMP_STYLE),
    )
    col_w = max(21, max(big_width(v) + 3 for _, v, _ in cols))
    rows = [Text(no_wrap=True) for _ in range(4)]
    for label, value, style in cols:
        rows[0].append(f" {label:<{col_w - 1}}", "dim")
        glyphs = big(value)
        for r in range(3):
            rows[r + 1].append(" ")
            rows[r + 1].append(f"{glyphs[r]:<{col_w - 1}}", style)
    for r in range(4):
        rows[r].append_text(details[r])
    return rows


# --- trends -----------------------------------------------------------------------------------

_GUTTER = 8


ZOOM_NEAR_PCT = 3.0
"""The level trend zooms around the setpoint once the level has stayed within this
many percent of it for ZOOM_SETTLE_S (full range during a transient)."""
ZOOM_SETTLE_S = 20.0
ZOOM_MIN_HALF_PCT = 1.0
SETPOINT_MARK = ("─", "-")
LIMIT_MARK = ("┈", ".")
LIMIT_STYLE = "red"


def _chart_title(parts: list[tuple[str, str | None]], window_s: float, extra: str = "") -> Text:
    title = Text(no_wrap=True)
    title.append(" ── ", "dim")
    for text, style in parts:
        title.append(text, style)
    if extra:
        title.append(f"  {extra}", "bold")
    title.append(f"  last {window_s / 60:g} min ──", "dim")
    return title


def _axis(
    rows: list[Text], y_lo: float, y_hi: float, fmt: str, marks: dict[int, str] | None = None
) -> list[Text]:
    out = []
    n = len(rows)
    marks = marks or {}
    for i, row in enumerate(rows):
        if i in marks:
            label = marks[i]
        elif i == 0:
            label = format(y_hi, fmt)
        elif i == n - 1:
            label = format(y_lo, fmt)
        else:
            label = ""
        line = Text(f"{label:>{_GUTTER - 2}} ┤", "dim", no_wrap=True)
        line.append_text(row)
        out.append(line)
    return out


def _time_axis(window_s: float, plot_w: int) -> Text:
    """Tick labels under a trend: minutes before now, 'now' at the right edge."""
    step_s = 60.0 if window_s >= 120.0 else window_s / 4.0
    cells = [" "] * plot_w
    k = 1
    while k * step_s <= window_s + 1e-9:
        col = plot_w - 1 - round(k * step_s / window_s * (plot_w - 1))
        mins = k * step_s / 60.0
        label = f"-{mins:g}m" if step_s >= 60.0 else f"-{k * step_s:g}s"
        text = label if col == 0 else "┴" + label  # at col 0 the gutter's └ is the tick
        free = all(c == " " for c in cells[max(col - 1, 0) : col + len(text) + 1])
        if col >= 0 and col + len(text) <= plot_w - 4 and free:
            cells[col : col + len(text)] = list(text)
        k += 1
    cells[plot_w - 3 :] = list("now")
    line = Text(" " * (_GUTTER - 1) + "└", "dim", no_wrap=True)
    line.append("".join(cells), "dim")
    return line


def level_range(snap: Snapshot) -> tuple[float, float, str]:
    """(y_lo, y_hi, label) of the level trend: around the setpoint once the level has
    settled near it, else the whole range of the window."""
    trend = snap.trend
    sp = snap.setpoint_pct
    recent = trend.value_range((0,), since_s=ZOOM_SETTLE_S)
    settled = trend.t_s >= ZOOM_SETTLE_S
    if recent is not None and settled and math.isfinite(sp):
        dev = max(abs(recent[0] - sp), abs(recent[1] - sp))
        if dev <= ZOOM_NEAR_PCT:
            half = max(ZOOM_MIN_HALF_PCT, math.ceil(dev * 1.25 * 2.0) / 2.0)
            return sp - half, sp + half, f"zoom {sp:.2f} ± {half:g} %"
    rng = trend.value_range((0, 1))
    y_lo, y_hi = nice_range(*rng, min_span=2.0) if rng else (0.0, 100.0)
    return y_lo, y_hi, f"full range {y_lo:.1f}…{y_hi:.1f} %"


def _clip(span: tuple[float, float] | None, lo: float, hi: float) -> tuple[float, float] | None:
    if span is None or span[1] < lo or span[0] > hi:
        return None
    return max(span[0], lo), min(span[1], hi)


def _level_chart(snap: Snapshot, width: int, n: int, ascii_only: bool) -> list[Text]:
    trend = snap.trend
    with_ticks = n >= 6
    rows_n = n - 1 - (1 if with_ticks else 0)
    plot_w = width - _GUTTER
    y_lo, y_hi, range_label = level_range(snap)
    sp_cells: list[float | None] = [None if c is None else c[1] for c in trend.columns(1, plot_w)]
    limits = [(name, pct) for name, pct in snap.static.alarm_levels if y_lo <= pct <= y_hi]
    marks: list[Mark] = [([pct] * plot_w, LIMIT_MARK[ascii_only], LIMIT_STYLE) for _, pct in limits]
    marks.append((sp_cells, SETPOINT_MARK[ascii_only], SETPOINT_STYLE))
    level_cols = trend.columns(0, plot_w * 2)
    if range_label.startswith("zoom"):  # a transient off the zoom leaves a gap, not a line
        level_cols = [_clip(c, y_lo, y_hi) for c in level_cols]
    rows = braille_chart(
        [(level_cols, LEVEL_STYLE)],
        plot_w,
        rows_n,
        y_lo,
        y_hi,
        ascii_only=ascii_only,
        marks=marks,
    )
    span = (y_hi - y_lo) or 1.0
    fmt = ".2f" if span < 10 else ".1f"
    axis_marks: dict[int, str] = {}
    for name, pct in limits:
        row = (rows_n * 4 - 1 - math.floor((pct - y_lo) / span * rows_n * 4)) >> 2
        if 0 <= row < rows_n:  # two alarms on one row: "L/LL"
            axis_marks[row] = f"{axis_marks[row]}/{name}" if row in axis_marks else name
    dots = "*" if ascii_only else "⣿"
    title = _chart_title(
        [
            (f"level % {dots}", LEVEL_STYLE),
            ("  ", None),
            (f"setpoint % {SETPOINT_MARK[ascii_only] * 2}", SETPOINT_STYLE),
            (f"  H/L {LIMIT_MARK[ascii_only] * 2}", LIMIT_STYLE) if limits else ("", None),
        ],
        trend.window_s,
        range_label,
    )
    out = [title, *_axis(rows, y_lo, y_hi, fmt, axis_marks)]
    if with_ticks:
        out.append(_time_axis(trend.window_s, plot_w))
    return out


def _pump_chart(snap: Snapshot, width: int, n: int, ascii_only: bool) -> list[Text]:
    trend = snap.trend
    plot_w = width - _GUTTER
    y_lo, y_hi = snap.static.u_min_v, snap.static.u_max_v
    rows = braille_chart(
        [(trend.columns(2, plot_w * 2), PUMP_STYLE)],
        plot_w,
        n - 1,
        y_lo,
        y_hi,
        ascii_only=ascii_only,
    )
    title = _chart_title([("pump output V", PUMP_STYLE)], trend.window_s)
    return [title, *_axis(rows, y_lo, y_hi, ".1f")]


# --- events and loop health ---------------------------------------------------------------------


ALARM_ACTIVE = "bold white on red"
ALARM_CLEARED = "grey50"
"""Cleared alarms: grey, never in the active style (NO_COLOR: the word 'cleared')."""


def alarm_states(snap: Snapshot) -> list[tuple[str, str]]:
    """(name, 'active' | 'cleared') of every alarm seen in the recent events, plus the
    active ones; the newest state wins."""
    seen: dict[str, str] = {
        name: "active" if active else "cleared" for name, active in snap.alarm_history
    }
    for ev in reversed(snap.events):  # oldest first: newer events overwrite
        if ev.kind != "alarm" or not isinstance(ev.details, dict):
            continue
        name = ev.details.get("alarm")
        if isinstance(name, str):
            seen[name] = "active" if ev.details.get("active") else "cleared"
    for name in snap.alarms:
        seen[name] = "active"
    order = ("HH", "H", "L", "LL")
    return sorted(seen.items(), key=lambda kv: order.index(kv[0]) if kv[0] in order else 9)


def _alarm_line(snap: Snapshot) -> Text:
    line = Text(no_wrap=True)
    states = alarm_states(snap)
    active = [n for n, st in states if st == "active"]
    if snap.mode == "TRIPPED":
        line.append(" TRIP LATCHED ", "bold white on red")
        line.append(" (k acknowledges)", "bold")
    if active:
        line.append(f" ALARM {' '.join(active)} ", ALARM_ACTIVE)
    elif snap.mode != "TRIPPED":
        line.append(" alarms: none active", "dim")
    for name, st in states:
        if st == "cleared":
            line.append(f"  {name} cleared", ALARM_CLEARED)
    line.append("   events, newest first:", "dim")
    return line


def _event_style(kind: str, message: str, details: object) -> str:
    style = EVENT_STYLES.get(kind, "")
    if kind == "operator" and "refused" in message:
        return "bold yellow"
    if kind == "alarm" and isinstance(details, dict) and not details.get("active", True):
        return ALARM_CLEARED
    return style


def _event_lines(snap: Snapshot, width: int, n: int) -> list[Text]:
    lines: list[Text] = [_alarm_line(snap)]
    for ev in snap.events[: n - 1]:
        line = Text(no_wrap=True)
        line.append(f"{ev.t_s:9.1f} s ", "dim")
        style = _event_style(ev.kind, ev.message, ev.details)
        line.append(f"{ev.kind:<10} ", style)
        line.append(ev.message, style)
        source = ev.details.get("source") if isinstance(ev.details, dict) else None
        if source:
            line.append(f"  [{source}]", "dim")
        lines.append(line)
    return lines


P99_MIN_SAMPLES = 100
"""Below this many samples in a stats window a p99 is just the max: not shown."""


def _pcts(p: object, name: str, samples: int = P99_MIN_SAMPLES) -> str:
    p50, p99, mx = (getattr(p, k, None) for k in ("p50", "p99", "max"))
    if p50 is None or mx is None:
        return f"{name} —"
    if p99 is None or samples < P99_MIN_SAMPLES:
        return f"{name} p50 {_us(p50)}  max {_us(mx)}"
    return f"{name} p50 {_us(p50)}  p99 {_us(p99)}  max {_us(mx)}"


TERM_LABELS = {
    "u_ff_v": "ff",
    "u_eq_v": "eq",
    "u_sw_v": "sw",
    "r_ref_v": "y_ref",
    "u_p_v": "P",
    "u_i_v": "I",
    "u_d_v": "D",
}
"""Short names of the law's terms (tankctl.laws.base.LawTerms) in the details view."""


def law_terms_items(terms: tuple[float, ...]) -> list[str]:
    """['ff 1.20', 'eq 0.31', 'sw -0.02', 'y_ref 39.8 %']: the terms the law has (V)."""
    parts = []
    for name, value in zip(TERM_FIELDS, terms, strict=True):
        if math.isfinite(value):
            if name == "r_ref_v":
                parts.append(f"{TERM_LABELS[name]} {v_to_pct(value):.1f} %")
            else:
                parts.append(f"{TERM_LABELS[name]} {value:.2f}")
    return parts


def _wrapped(items: list[str]) -> list[Text]:
    lines, line = [], Text(" ")
    for item in items:
        if line.cell_len > 1 and line.cell_len + len(item) + 1 > HEALTH_WIDTH - 1:
            lines.append(line)
            line = Text(" ")
        line.append(f" {item}")
    lines.append(line)
    return lines


def _health_lines(snap: Snapshot) -> list[Text]:
    """The details view, most wanted first (a narrow terminal shows the first lines)."""
    st, stats = snap.static, snap.stats
    hz = 1.0 / st.period_s if st.period_s > 0 else math.nan
    lines = [Text(" details (d: back to the summary)", "dim")]
    lines.append(Text(f" {snap.controller} gains ({st.gains_name}):", "dim"))
    lines += _wrapped([f"{k}={_gain(v)}" for k, v in snap.gains.items()] or ["—"])
    terms = law_terms_items(snap.terms)
    if terms:
        lines.append(Text(" law terms (V; sum = u before the clamp):", "dim"))
        lines += _wrapped(terms)
    if stats is not None:
        lines.append(Text(f" lateness, run time, last {stats.window_s:.0f} s:", "dim"))
        lines.append(Text(" " + _pcts(stats.lateness_us, "", stats.samples)))
        cyc = stats.cycle_us.max
        law = stats.law_us.max
        lines.append(Text(f" cycle max {_num(cyc, '.0f')} µs, law max {_num(law, '.0f')} µs"))
        queue = stats.queue_depth
    else:
        lines.append(Text(" lateness — (first stats after 1 s of run)"))
        queue = 0
    misses = Text(" missed deadlines ")
    misses.append(str(snap.misses), "bold red" if snap.misses else "green")
    misses.append("  dropped ")
    misses.append(str(snap.dropped), "bold red" if snap.dropped else "green")
    misses.append(f"  queue {queue}")
    lines.append(misses)
    lines.append(Text(f" period {st.period_s:g} s ({hz:g} Hz), {_speed(st.speed)}"))
    lines.append(Text(f" log {_size(snap.log_bytes)}"))
    if math.isfinite(snap.render_ms):
        lines.append(Text(f" console {snap.render_ms:.1f} ms CPU per frame", "dim"))
    lines.extend(Text(f" {note}", "dim") for note in st.notes)
    return lines


def _lower(snap: Snapshot, width: int, n: int) -> list[Text]:
    if not snap.details:
        # The default: one summary line (d opens the details), then the events.
        events = _event_lines(snap, width, max(n - 1, 1))
        out = [_health_compact(snap), *events][:n]
        return out + [Text() for _ in range(n - len(out))]
    health = _health_lines(snap)
    if width >= 90:
        left_w = width - HEALTH_WIDTH
        events = _event_lines(snap, left_w, n)
        out = []
        for i in range(n):
            left = events[i].copy() if i < len(events) else Text()
            left.truncate(left_w - 1, overflow="ellipsis", pad=True)
            left.append("│", "dim")
            if i < len(health):
                left.append_text(health[i])
            out.append(left)
        return out
    # Narrow: the details instead of the events.
    return [line.copy() for line in health[:n]] + [Text() for _ in range(n - len(health))]


def _health_compact(snap: Snapshot) -> Text:
    """The loop in one line: what needs attention first (misses, drops), then lateness."""
    line = Text(" loop: missed ", no_wrap=True)
    line.append(str(snap.misses), "bold red" if snap.misses else "green")
    line.append("  dropped ")
    line.append(str(snap.dropped), "bold red" if snap.dropped else "green")
    lat = snap.stats.lateness_us if snap.stats is not None else None
    if lat is not None and lat.max is not None:
        line.append(f"  late max {_us(lat.max)} run time")
    line.append(f"  log {_size(snap.log_bytes)}")
    line.append("   d: details", "dim")
    return line


# --- legend and input line ------------------------------------------------------------------------


def _legend(width: int) -> list[Text]:
    lines: list[Text] = []
    line = Text(no_wrap=True)
    for key, what in LEGEND:
        item_len = len(key) + len(what) + 4
        if line.cell_len and line.cell_len + item_len > width:
            lines.append(line)
            line = Text(no_wrap=True)
        line.append(f" {key} ", "reverse")
        line.append(f" {what} ")
    lines.append(line)
    return lines


def _input_line(snap: Snapshot) -> Text:
    if snap.prompt:
        return Text(f" {snap.prompt}", "bold black on bright_white", no_wrap=True)
    if snap.notice:
        return Text(f" {snap.notice}", "bold yellow", no_wrap=True)
    if not snap.keys:
        return Text(" keys off (stdin is not this terminal): use --commands PATH or Ctrl-C", "dim")
    return Text(" Ctrl-C: safe stop (0 V) without confirmation", "dim")
