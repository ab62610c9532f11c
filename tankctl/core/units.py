"""Unit conversions, in one place (docs/units.md).

Inside the laws the level θ and setpoint r are volts of the 0–5 V span and the
pump command is volts. Operators see percent. The level transmitter gives
4–20 mA for 0–100 %, turned into 0–5 V by the I/V converter.
"""

SPAN_V = 5.0
"""Full scale of the level signal: 100 % level = 5 V."""

LOOP_LOW_MA = 4.0
LOOP_HIGH_MA = 20.0

PCT_PER_V = 100.0 / SPAN_V
"""Percent of span per volt of the level signal."""
MA_PER_V = (LOOP_HIGH_MA - LOOP_LOW_MA) / SPAN_V
"""Transmitter loop current per volt of level (the I/V converter's inverse)."""
V_PER_MA = SPAN_V / (LOOP_HIGH_MA - LOOP_LOW_MA)
"""I/V converter: volts per mA of loop current."""

NE43_LOW_MA = 3.6
"""NAMUR NE43: below this the transmitter or its loop has failed."""
NE43_HIGH_MA = 21.0
"""NAMUR NE43: above this the signal is over-range or shorted."""


def pct_to_v(level_pct: float) -> float:
    return level_pct * (SPAN_V / 100.0)


def v_to_pct(level_v: float) -> float:
    return level_v * (100.0 / SPAN_V)


def ma_to_v(current_ma: float) -> float:
    """I/V converter: 4 mA -> 0 V, 20 mA -> 5 V (so 0 mA, a broken loop, is -1.25 V)."""
    return (current_ma - LOOP_LOW_MA) * V_PER_MA


def v_to_ma(signal_v: float) -> float:
    return LOOP_LOW_MA + signal_v * MA_PER_V


NE43_LOW_V = ma_to_v(NE43_LOW_MA)  # -0.125 V
NE43_HIGH_V = ma_to_v(NE43_HIGH_MA)  # 5.3125 V


def s_to_ns(t_s: float) -> int:
    return round(t_s * 1e9)


def ns_to_s(t_ns: int) -> float:
    return t_ns / 1e9


def clamp(u_raw_v: float, u_min_v: float, u_max_v: float) -> float:
    """Clamp to the output limits. NaN goes to u_min (pump off): never out of range."""
    if u_raw_v >= u_max_v:
        return u_max_v
    if u_raw_v > u_min_v:
        return u_raw_v
    return u_min_v


# Two-point identification: fractions of the final change at which t28 and t63 are read.
F28 = 0.283
F63 = 0.632
