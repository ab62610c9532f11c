"""Control-law properties (docs/laws.md): bounded finite output, guards, anti-windup, bumpless."""

from __future__ import annotations

import functools
import math
from pathlib import Path

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from tankctl.config import LAWS, GainSet, OutputLimits
from tankctl.config import load_gains as load_gains_file
from tankctl.control.derivative import DerivativeFilter
from tankctl.control.setpoint import SetpointPath
from tankctl.core.units import clamp
from tankctl.laws import LawInput, make_law
from tankctl.laws.base import NO_TERMS, TERM_FIELDS, LawTerms, law_terms, sig

LIMITS = OutputLimits()


@functools.cache
def load_gains(name: str) -> tuple[GainSet, Path]:
    """Each gain file parsed once (~0.1 s a file; GainSet is frozen): the properties
    below build a law per Hypothesis example. The same name as the loader's keeps the
    test bodies, and so Hypothesis' derandomised examples, as they were."""
    return load_gains_file(name)


GAIN_SETS = ["default", "tuned", "paper"]  # default: the shipped run.yaml gains


def laws_in(gain_set: str) -> list[str]:
    gains = load_gains(gain_set)[0]
    return [law for law in LAWS if getattr(gains, law) is not None]


CASES = [(g, law) for g in GAIN_SETS for law in laws_in(g)]

finite = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e12, max_value=1e12)
inputs = st.builds(
    LawInput,
    r_v=finite,
    r_dot=finite,
    r_ddot=finite,
    theta_v=finite,
    theta_dot=finite,
    dt_s=st.floats(min_value=1e-4, max_value=10.0),
)


@pytest.mark.parametrize(("gain_set", "law_name"), CASES)
@settings(max_examples=300, deadline=None)
@given(history=st.lists(inputs, min_size=1, max_size=20), integral=finite)
def test_output_finite_and_inside_limits(
    gain_set: str, law_name: str, history: list[LawInput], integral: float
) -> None:
    law = make_law(law_name, load_gains(gain_set)[0], LIMITS)
    if hasattr(law, "integral"):
        law.integral = integral  # any internal state, including a saturated history
    for x in history:
        out = law.update(x)
        assert math.isfinite(out.u_v)
        assert LIMITS.u_min_v <= out.u_v <= LIMITS.u_max_v
        if math.isfinite(out.u_raw_v):
            assert out.u_v == clamp(out.u_raw_v, 0.0, 5.0)


@pytest.mark.parametrize(("gain_set", "law_name"), CASES)
def test_zero_error_and_zero_derivative_are_finite(gain_set: str, law_name: str) -> None:
    law = make_law(law_name, load_gains(gain_set)[0], LIMITS)
    for _ in range(3):
        out = law.update(LawInput(2.0, 0.0, 0.0, 2.0, 0.0, 0.1))
        assert math.isfinite(out.u_raw_v) and math.isfinite(out.s)


def test_tsmc_guard_keeps_terminal_term_finite_at_e_zero_with_e_dot() -> None:
    law = make_law("tsmc", load_gains("paper")[0], LIMITS)
    out = law.update(LawInput(2.0, 0.0, 0.0, 2.0, -0.01, 0.1))  # e = 0, ė != 0
    assert math.isfinite(out.u_raw_v)


def test_clamp_sends_nan_to_the_lower_limit() -> None:
    assert clamp(math.nan, 0.0, 5.0) == 0.0
    assert clamp(math.inf, 0.0, 5.0) == 5.0
    assert clamp(-math.inf, 0.0, 5.0) == 0.0
    assert clamp(2.5, 0.0, 5.0) == 2.5


def test_sig_is_odd_and_zero_at_zero() -> None:
    assert sig(0.0, 0.35) == 0.0
    assert sig(-8.0, 1 / 3) == pytest.approx(-2.0)
    assert sig(8.0, 1 / 3) == pytest.approx(2.0)


def test_ntsmc_matches_spec_formula() -> None:
    gains = load_gains("paper")[0]
    g, m = gains.ntsmc, gains.model
    assert g is not None
    law = make_law("ntsmc", gains, LIMITS)
    law.integral = 0.01  # type: ignore[attr-defined]
    x = LawInput(2.0, 0.0, 0.0, 1.99, 0.002, 0.1)
    e, ed = 0.01, -0.002
    gt = g.h1 * e**g.alpha + g.h2 * e + g.h3 * e**3 - g.h4 * abs(ed) ** g.beta
    s = ed + 0.01
    expected = (m.a * 0.002 + m.b * 1.99 + gt + g.k * math.tanh(s / g.omega)) / m.c
    out = law.update(x)
    assert out.u_raw_v == pytest.approx(expected, rel=1e-12)
    assert out.s == pytest.approx(s)
    pushing = (expected > 5.0 and gt > 0) or (expected < 0.0 and gt < 0)
    assert law.integral == pytest.approx(0.01 if pushing else 0.01 + 0.1 * gt)  # type: ignore[attr-defined]


def test_ntsmc_integrates_g_inside_the_limits() -> None:
    gains = load_gains("tuned")[0]
    g = gains.ntsmc
    assert g is not None
    law = make_law("ntsmc", gains, LIMITS)
    x = LawInput(2.0, 0.0, 0.0, 1.99, 0.0, 0.1)
    e = 0.01
    gt = g.h1 * e**g.alpha + g.h2 * e + g.h3 * e**3
    out = law.update(x)
    assert 0.0 < out.u_raw_v < 5.0
    assert law.integral == pytest.approx(0.1 * gt, rel=1e-12)  # type: ignore[attr-defined]


def test_ntsmc_integral_freezes_while_clamped_and_pushing() -> None:
    law = make_law("ntsmc", load_gains("paper")[0], LIMITS)
    far_below = LawInput(2.0, 0.0, 0.0, 0.0, 0.0, 0.1)  # e = 2 V: u_raw >> 5 V, g > 0
    for _ in range(1000):
        out = law.update(far_below)
        assert out.u_raw_v > 5.0 and out.u_v == 5.0
    assert law.integral == 0.0  # type: ignore[attr-defined]
    far_above = LawInput(0.0, 0.0, 0.0, 4.0, 0.0, 0.1)  # e = -4 V: u_raw << 0, g < 0
    for _ in range(1000):
        out = law.update(far_above)
        assert out.u_v == 0.0
    assert law.integral == 0.0  # type: ignore[attr-defined]


def test_ntsmc_integral_moves_when_the_clamp_is_not_pushed() -> None:
    law = make_law("ntsmc", load_gains("tuned")[0], LIMITS)
    x = LawInput(2.0, 0.0, 0.0, 1.95, 0.0, 0.1)
    out = law.update(x)
    assert 0.0 < out.u_v < 5.0
    assert law.integral > 0.0  # type: ignore[attr-defined]


def test_pid_conditional_integration_stops_windup() -> None:
    law = make_law("pid", load_gains("tuned")[0], LIMITS)
    for _ in range(10_000):
        law.update(LawInput(2.0, 0.0, 0.0, 0.0, 0.0, 0.1))
    assert law.integral <= 5.0  # type: ignore[attr-defined]
    # The error reverses: output must leave the clamp at once, not after unwinding.
    out = law.update(LawInput(2.0, 0.0, 0.0, 2.5, 0.0, 0.1))
    assert out.u_v < 5.0


@pytest.mark.parametrize("law_name", ["ntsmc", "pid"])
@given(
    u_last=st.floats(min_value=0.0, max_value=5.0),
    theta=st.floats(min_value=0.0, max_value=4.5),
    theta_dot=st.floats(min_value=-0.05, max_value=0.05),
)
@example(u_last=2.0, theta=2.328125, theta_dot=0.0)  # beyond NTSMC's reach: its edge
@settings(max_examples=200, deadline=None)
def test_bumpless_initialisation_reproduces_last_output(
    law_name: str, u_last: float, theta: float, theta_dot: float
) -> None:
    law = make_law(law_name, load_gains("tuned")[0], LIMITS)
    x = LawInput(2.0, 0.0, 0.0, theta, theta_dot, 0.1)
    law.initialize(u_last, x)
    out = law.update(x)
    probe = make_law(law_name, load_gains("tuned")[0], LIMITS)
    # Where the law has the freedom (its reachable range) the first output equals u_last;
    # outside it, the nearest output the law can give.
    lo, hi = _reachable(probe, x)
    # Beyond the reachable range NTSMC only approaches its edge: its integral is solved
    # with tanh clamped at 1 − 1e-6 (not parked deep in saturation), which is K/C·1e-6 V
    # short of the edge (3e-5 V with the tuned gains).
    reach = 1e-6
    if law_name == "ntsmc" and not lo <= u_last <= hi:
        reach = 2e-6 * probe.gains.k / probe.model.c  # type: ignore[attr-defined]
    assert out.u_v == pytest.approx(clamp(u_last, lo, hi), abs=reach)


def _reachable(law: object, x: LawInput) -> tuple[float, float]:
    """Outputs the law can give for x by choice of its integral state."""
    values = []
    for integral in (-1e6, 1e6):
        law.integral = integral  # type: ignore[attr-defined]
        values.append(law.update(x).u_v)  # type: ignore[attr-defined]
    return min(values), max(values)


def test_derivative_filter_tracks_a_ramp_and_ignores_the_first_sample() -> None:
    f = DerivativeFilter(tau_s=1.0)
    assert f.update(1.0, 0.1) == 0.0
    value = 0.0
    for k in range(1, 400):
        value = f.update(1.0 + 0.01 * k, 0.1)  # slope 0.1 V/s
    assert value == pytest.approx(0.1, rel=1e-6)


def test_derivative_filter_attenuates_quantization_steps() -> None:
    raw = DerivativeFilter(tau_s=0.0)
    filt = DerivativeFilter(tau_s=1.0)
    lsb = 20 / 4096
    worst_raw = worst_filt = 0.0
    for k in range(1000):
        v = 2.0 + (lsb if k % 7 == 0 else 0.0)
        worst_raw = max(worst_raw, abs(raw.update(v, 0.01)))
        worst_filt = max(worst_filt, abs(filt.update(v, 0.01)))
    assert worst_raw == pytest.approx(lsb / 0.01)  # ~0.5 V/s of noise from one LSB
    assert worst_filt < worst_raw / 50


def test_setpoint_path_step_ramp_and_filter() -> None:
    step = SetpointPath()
    step.set_target(2.0)
    assert step.update(0.1) == (2.0, 0.0, 0.0)

    ramp = SetpointPath(ramp_v_per_s=0.1)
    ramp.set_target(2.0)
    ramp.start_at(1.0)
    r, rd, rdd = ramp.update(1.0)
    assert (r, rd, rdd) == (pytest.approx(1.1), 0.1, 0.0)
    for _ in range(20):
        r, rd, _ = ramp.update(1.0)
    assert r == 2.0 and rd == 0.0

    filt = SetpointPath(tau_s=10.0)
    filt.set_target(2.0)
    filt.start_at(0.0)
    r, rd, rdd = filt.update(10.0)
    assert r == pytest.approx(2.0 * (1 - math.exp(-1)))
    assert rd == pytest.approx((2.0 - r) / 10.0)
    assert rdd == pytest.approx(-rd / 10.0)


@pytest.mark.parametrize(("gain_set", "law_name"), [(g, law) for g, law in CASES if g != "paper"])
@settings(max_examples=100, deadline=None)
@given(history=st.lists(inputs, min_size=1, max_size=8))
def test_components_add_up_to_the_unclamped_output(
    gain_set: str, law_name: str, history: list[LawInput]
) -> None:
    """docs/laws.md: each built-in law's terms (LawTerms) sum to its u_raw."""
    law = make_law(law_name, load_gains(gain_set)[0], LIMITS)
    for x in history:
        out = law.update(x)
        c = law.components  # type: ignore[attr-defined]
        assert isinstance(c, LawTerms) and tuple(c) == law_terms(law)
        parts = [c.u_p_v, c.u_i_v, c.u_d_v] if law_name == "pid" else [c.u_eq_v, c.u_sw_v]
        if not math.isnan(c.u_ff_v):
            parts.append(c.u_ff_v)
        total = math.fsum(parts)
        if math.isfinite(out.u_raw_v) and math.isfinite(total):
            scale = max(1.0, *(abs(p) for p in parts))
            assert total == pytest.approx(out.u_raw_v, abs=1e-9 * scale)
        else:  # a non-finite output shows in its terms
            assert not all(math.isfinite(p) for p in parts)
    assert math.isnan(c.r_ref_v) == (getattr(law, "reference", None) is None)


def test_a_law_without_terms_logs_none() -> None:
    assert law_terms(object()) == NO_TERMS
    assert len(NO_TERMS) == len(TERM_FIELDS) and all(math.isnan(v) for v in NO_TERMS)
