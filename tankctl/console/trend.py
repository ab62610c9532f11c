"""Trends of the last few minutes: a bucketed min/max buffer and a braille chart.

The render thread feeds ``TrendBuffer.add`` with the newest sample each time it
looks (20 Hz of wall time), so the buffer costs the loop nothing. Each bucket
keeps the min and max of each series, so a chattering pump shows as a band,
not as a line that happens to be sampled at one end of its swing.

A braille cell holds 2 × 4 dots, so a chart of W × H cells draws 2W columns
and 4H rows. Each column draws the [lo, hi] span of its bucket(s), stretched to
touch the previous column so steep changes stay connected.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

from rich.text import Text

Span = tuple[float, float] | None
"""The [lo, hi] of one series in one chart column, or None for no data."""

# Braille dot bits, [row][col], row 0 at the top of the cell (Unicode order).
_DOTS = ((0x01, 0x08), (0x02, 0x10), (0x04, 0x20), (0x40, 0x80))
_BRAILLE0 = 0x2800

SERIES = ("level_pct", "setpoint_pct", "u_v")


@dataclass
class _Bucket:
    index: int
    lo: list[float]
    hi: list[float]


class TrendBuffer:
    """min/max per ``bucket_s`` of run time, for ``window_s`` of run time."""

    def __init__(self, window_s: float = 300.0, buckets: int = 600):
        self.window_s = window_s
        self.bucket_s = window_s / buckets
        self._buckets: deque[_Bucket] = deque(maxlen=buckets + 1)
        self.t_s = 0.0

    def add(self, t_s: float, values: Sequence[float]) -> None:
        """One observation of every series (NaN = no data for that series)."""
        if self._buckets and t_s < self.t_s:
            self._buckets.clear()  # time went backwards: a new run, start over
        self.t_s = t_s
        index = math.floor(t_s / self.bucket_s)
        last = self._buckets[-1] if self._buckets else None
        if last is None or last.index != index:
            last = _Bucket(index, [math.inf] * len(values), [-math.inf] * len(values))
            self._buckets.append(last)
        lo, hi = last.lo, last.hi
        for i, v in enumerate(values):
            if v == v:  # skip NaN: a sensor fault leaves a gap
                if v < lo[i]:
                    lo[i] = v
                if v > hi[i]:
                    hi[i] = v

    def columns(self, series: int, n: int) -> list[Span]:
        """``n`` columns covering the window that ends now; oldest first."""
        out: list[Span] = [None] * n
        if not self._buckets or n <= 0:
            return out
        scale = n / self.window_s
        offset = (0.5 * self.bucket_s - (self.t_s - self.window_s)) * scale
        bucket_cols = self.bucket_s * scale
        last = n - 1
        for b in self._buckets:
            lo, hi = b.lo[series], b.hi[series]
            if lo > hi:
                continue
            col = math.floor(b.index * bucket_cols + offset)
            if col < 0:
                continue
            if col > last:
                col = last
            cur = out[col]
            if cur is None:
                out[col] = (lo, hi)
            elif lo < cur[0] or hi > cur[1]:
                out[col] = (lo if lo < cur[0] else cur[0], hi if hi > cur[1] else cur[1])
        return out

    def value_range(
        self, series: Sequence[int], since_s: float | None = None
    ) -> tuple[float, float] | None:
        """[min, max] of ``series`` over the window, or over its last ``since_s``."""
        lo, hi = math.inf, -math.inf
        first = -math.inf if since_s is None else math.floor((self.t_s - since_s) / self.bucket_s)
        for b in self._buckets:
            if b.index < first:
                continue
            for s in series:
                v = b.lo[s]
                if v < lo:
                    lo = v
                v = b.hi[s]
                if v > hi:
                    hi = v
        return (lo, hi) if lo <= hi else None


def _column_masks() -> tuple[tuple[tuple[int, ...], ...], ...]:
    """[dot column][first dot row][last dot row] → the bits of that vertical run in a cell."""
    out = []
    for dc in range(2):
        by_first = []
        for first in range(4):
            by_first.append(
                tuple(sum(_DOTS[r][dc] for r in range(first, last + 1)) for last in range(4))
            )
        out.append(tuple(by_first))
    return tuple(out)


_MASKS = _column_masks()


Mark = tuple[Sequence[float | None], str, str]
"""A line drawn with a character instead of dots: (a value per cell column or None,
character, style). Level (dots) and setpoint (a line of ─) differ without colour."""


def braille_chart(
    series: Sequence[tuple[Sequence[Span], str]],
    width: int,
    height: int,
    y_lo: float,
    y_hi: float,
    *,
    ascii_only: bool = False,
    marks: Sequence[Mark] = (),
) -> list[Text]:
    """Rows of a ``width`` × ``height`` cell chart. Series are (2·width columns, style);
    a later series is drawn over an earlier one where both have dots in a cell. Marks go
    into cells without dots (a later mark over an earlier one); values off the chart are
    not marked."""
    if width <= 0 or height <= 0:
        return []
    rows_n, cols_n = height * 4, width * 2
    span = (y_hi - y_lo) or 1.0
    bits = [[0] * width for _ in range(height)]
    owner = [[-1] * width for _ in range(height)]
    for si, (cols, _style) in enumerate(series):
        prev: Span = None
        for c in range(min(cols_n, len(cols))):
            sp = cols[c]
            if sp is None:
                prev = None
                continue
            lo, hi = sp
            if prev is not None:  # connect to the previous column
                if prev[1] < lo:
                    lo = prev[1]
                elif prev[0] > hi:
                    hi = prev[0]
            prev = sp
            r_top = _row(hi, y_lo, span, rows_n)
            r_bot = _row(lo, y_lo, span, rows_n)
            cell_c, dot_c = divmod(c, 2)
            masks = _MASKS[dot_c]
            cell_top, cell_bot = r_top >> 2, r_bot >> 2
            for cell_r in range(cell_top, cell_bot + 1):
                first = r_top & 3 if cell_r == cell_top else 0
                last = r_bot & 3 if cell_r == cell_bot else 3
                bits[cell_r][cell_c] |= masks[first][last]
                owner[cell_r][cell_c] = si
    styles = [style for _, style in series]
    mark_at: dict[tuple[int, int], int] = {}
    for mi, (values, _ch, _st) in enumerate(marks):
        for c in range(min(width, len(values))):
            v = values[c]
            if v is None or not (y_lo <= v <= y_hi):
                continue
            cell_r = _row(v, y_lo, span, rows_n) >> 2
            if not bits[cell_r][c]:
                mark_at[(cell_r, c)] = mi
    for (r, c), mi in mark_at.items():
        owner[r][c] = len(series) + mi
    styles += [style for _, _, style in marks]
    out = []
    for r in range(height):
        row_bits, row_owner = bits[r], owner[r]
        if ascii_only:
            chars = ["*" if b else " " for b in row_bits]
        else:
            chars = [chr(_BRAILLE0 + b) if b else " " for b in row_bits]
        for c in range(width):
            m = mark_at.get((r, c))
            if m is not None:
                chars[c] = marks[m][1]
        line = Text(no_wrap=True, overflow="crop")
        # One span per run of the same series; blank cells join whatever run they are in.
        start, run_owner = 0, -1
        for c in range(width):
            o = row_owner[c]
            if (row_bits[c] or (r, c) in mark_at) and o != run_owner:
                if c > start:
                    line.append(
                        "".join(chars[start:c]), styles[run_owner] if run_owner >= 0 else None
                    )
                start, run_owner = c, o
        line.append("".join(chars[start:]), styles[run_owner] if run_owner >= 0 else None)
        out.append(line)
    return out


def _row(y: float, y_lo: float, span: float, rows_n: int) -> int:
    """Dot row of value y, 0 at the top; values off the chart are pinned to its edge."""
    r = rows_n - 1 - math.floor((y - y_lo) / span * rows_n)
    return 0 if r < 0 else rows_n - 1 if r >= rows_n else r


def nice_range(lo: float, hi: float, min_span: float) -> tuple[float, float]:
    """A y range around [lo, hi], at least ``min_span`` wide, with 10 % headroom."""
    span = max(hi - lo, min_span)
    mid = (hi + lo) / 2.0
    half = span * 0.55
    return mid - half, mid + half
