"""Non-singular terminal sliding-mode control (paper §3.3, errata per docs/laws.md).

g = h1 |e|^α sgn(e) + h2 e + h3 e³ + h4 |ė|^β sgn(ė)
s = ė + I,   I = ∫ g dt
u = (1/C)[r̈ + Aθ̇ + Bθ + g + K tanh(s/Ω)]

I integrates after the output is computed, and freezes while the output is
clamped and g pushes further into the clamp (without that I reaches ~220
during the first saturation and s never comes back to zero).

Added to the paper's structure (docs/control.md; each is off at its default):

- setpoint weight w (two degrees of freedom): the g inside u is evaluated on
  e_w = w·r − θ; I integrates g of the true error e, so the steady state is the same.
- model weights λa, λb and a feedforward φ:
  u = (1/C)[r̈ + λa·Aθ̇ + B(λb·θ + φ·r) + g + K tanh(s/Ω)]; at λ = 1, φ = 0 (the
  paper's) the equivalent control cancels the plant's damping and self-regulation.
- back-calculation (tracking_s = T_t > 0) instead of the freeze: while the output
  is clamped, I also moves by (dt/T_t)·(I_edge − I), I_edge being the I that puts
  u at the limit (|tanh| capped at TRACK_Z, so I_edge stays finite).
- a reference model (reference_gain > 0, laws/reference.py): the FOPDT model under
  its own fast loop gives a feedforward u_ff and an achievable setpoint y_ref (the
  model's output one dead time ago); the law then regulates θ to y_ref, with
  r := y_ref, ṙ := D(y_ref), r̈ := 0 in every term above, and u gains κ·u_ff.
- a level filter (level_tau_s > 0, laws/levelfilter.py): θ and θ̇ (and y_ref, D(y_ref)
  with a reference model) through one first-order low-pass before the law.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from tankctl.core.bounds import NONNEGATIVE, POSITIVE
from tankctl.core.errors import ConfigError
from tankctl.core.units import clamp
from tankctl.laws import arrays
from tankctl.laws.arrays import Array, Params
from tankctl.laws.base import (
    LawInput,
    LawModel,
    LawOutput,
    LawTerms,
    OutputLimits,
    finite_or,
    sig,
)
from tankctl.laws.levelfilter import LevelFilter, LevelFilterArray
from tankctl.laws.reference import Reference, ReferenceArray, ReferenceModel

_NAN = float("nan")


@dataclass(frozen=True)
class NtsmcGains:
    alpha: float = field(default=0.1, metadata={"gt": 0.0, "lt": 1.0})
    beta: float = field(default=0.35, metadata={"gt": 0.0, "lt": 1.0})
    h1: float = field(default=3.8, metadata=NONNEGATIVE)
    h2: float = field(default=2.068, metadata=NONNEGATIVE)
    h3: float = field(default=0.5, metadata=NONNEGATIVE)
    h4: float = field(default=2.75, metadata=NONNEGATIVE)
    k: float = field(default=1.5, metadata=NONNEGATIVE)
    omega: float = field(default=0.035, metadata=POSITIVE)
    derivative_tau_s: float | None = field(default=None, metadata=POSITIVE)
    """This law's derivative filter τ; None: the gain set's ``derivative_tau_s``."""
    setpoint_weight: float = field(default=1.0, metadata={"ge": 0.0, "le": 2.0})
    """Two-degree-of-freedom weight w: the g term of the output sees w·r − θ, the
    integral I still integrates g of the true error (added to the paper's law; 1: off)."""
    tracking_s: float = field(default=0.0, metadata=NONNEGATIVE)
    """Back-calculation anti-windup: while clamped, I also moves toward the value that
    puts the output at the limit with this time constant (added; 0: the freeze rule)."""
    model_weight_a: float = field(default=1.0, metadata={"ge": 0.0, "le": 1.0})
    """Share of the equivalent control's A·θ̇ term in u (added; 1: the paper's). The
    term cancels the plant's own damping: with dead time that cancellation is fragile."""
    model_weight_b: float = field(default=1.0, metadata={"ge": 0.0, "le": 1.0})
    """Share λb of the equivalent control's B·θ term in u (added; 1: the paper's). At 1
    it cancels the plant's self-regulation (positive feedback of θ/K): a plant with a
    larger gain than the model's is then open-loop unstable."""
    feedforward_weight: float = field(default=0.0, metadata={"ge": 0.0, "le": 1.0})
    """φ: u gains B·φ·r/C, a feedforward of the target's steady-state input (added;
    0: the paper's law)."""
    setpoint_tau_s: float = field(default=0.0, metadata=NONNEGATIVE)
    """The gain set's setpoint filter for this law (used when the run and profile set no
    setpoint ramp or filter; added; 0: steps as steps)."""
    reference_gain: float = field(default=0.0, metadata=NONNEGATIVE)
    """K of the reference model (V/V; added, laws/reference.py); 0: no reference model,
    the law regulates to the setpoint path itself (the paper's)."""
    reference_tau_s: float = field(default=0.0, metadata=NONNEGATIVE)
    """T of the reference model (s); needed (> 0) with a reference_gain."""
    reference_dead_time_s: float = field(default=0.0, metadata=NONNEGATIVE)
    """L of the reference model (s): y_ref is the model's output this long ago."""
    reference_lag_s: float = field(default=2.0, metadata=POSITIVE)
    """λ: the reference loop's time constant once out of the clamp (s); smaller is
    closer to time-optimal (full pump, then the steady input)."""
    reference_headroom_v: float = field(default=0.0, metadata={"ge": 0.0, "le": 5.0})
    """Output the reference model leaves to feedback: u_m ≤ u_max − headroom (V)."""
    level_tau_s: float = field(default=0.0, metadata=NONNEGATIVE)
    """τ of a first-order filter on the level and its derivative the law sees, and on
    the reference with a reference model (s; added, laws/levelfilter.py); 0: off."""
    reference_gain_range: float = field(default=1.0, metadata={"ge": 1.0, "le": 4.0})
    """> 1: the reference model is scheduled over the run's settled setpoints: at each
    setpoint change its line is the one through the two settled points (mean output,
    mean level) around the new setpoint, the slope within [K/range, K·range]
    (laws/reference.py); 1: the model's K and u₀ throughout."""
    reference_offset_v: float = field(default=0.0, metadata={"ge": -5.0, "le": 5.0})
    """u₀ of the affine reference model y = K·(u − u₀): the input at which the model's
    level is zero (a pump's dead zone; V); 0: through the origin (Eq 29)."""
    reference_weight: float = field(default=1.0, metadata={"ge": 0.0, "le": 1.0})
    """κ: share of the reference model's input fed forward (u gains κ·u_ff); below 1
    the integral carries the rest, which tolerates a plant gain above the model's."""


TRACK_Z = 0.99
"""|tanh| of the edge back-calculation tracks to, when the limit is out of the law's
reach (I would otherwise run off toward ±∞ while tanh is saturated)."""


class Ntsmc:
    """Non-singular terminal sliding mode (the paper's NTSMC, docs/laws.md).

    s = ė + I, I = ∫ g, g = h₁|e|^α sgn e + h₂e + h₃e³ + h₄|ė|^β sgn ė;
    u = (1/C)[r̈ + Aθ̇ + Bθ + g + K tanh(s/Ω)], clamped. The integral is frozen while the
    output is clamped and g pushes further into the clamp (anti-windup).

    :param gains: this law's parameters (``NtsmcGains``).
    :param model: the law model θ̈ = −Aθ̇ − Bθ + Cu the equations use.
    :param limits: the output clamp.
    """

    name = "ntsmc"

    def __init__(
        self,
        gains: NtsmcGains,
        model: LawModel,
        limits: OutputLimits,
        *,
        derivative_tau_s: float | None = None,
    ):
        self.gains = gains
        self.model = model
        self.u_min_v = limits.u_min_v
        self.u_max_v = limits.u_max_v
        self.integral = 0.0
        self.reference: ReferenceModel | None = None
        if gains.reference_gain > 0.0:
            if gains.reference_tau_s <= 0.0:
                raise ConfigError(
                    "ntsmc.reference_tau_s must be > 0 with a reference_gain",
                    key="ntsmc.reference_tau_s",
                )
            self.reference = ReferenceModel(
                gain=gains.reference_gain,
                tau_s=gains.reference_tau_s,
                dead_time_s=gains.reference_dead_time_s,
                lag_s=gains.reference_lag_s,
                u_min_v=limits.u_min_v,
                u_max_v=limits.u_max_v - gains.reference_headroom_v,
                derivative_tau_s=(
                    derivative_tau_s
                    if derivative_tau_s is not None
                    else (gains.derivative_tau_s or 1.0)
                ),
                gain_range=gains.reference_gain_range,
                offset_v=gains.reference_offset_v,
            )
        self.level_filter = LevelFilter(gains.level_tau_s) if gains.level_tau_s > 0.0 else None
        self._base = self._s = _NAN
        self._ref: Reference | None = None

    def reset(self) -> None:
        self.integral = 0.0
        if self.reference is not None:
            self.reference.reset()
        if self.level_filter is not None:
            self.level_filter.reset()

    def _terms(self, x: LawInput) -> tuple[float, float, float]:
        """(g of e for I, ė, the part of C·u that does not depend on I)."""
        g, m = self.gains, self.model
        # Locals, not LawInput._replace: this runs every cycle (a _replace is ~1 µs).
        r, r_dot, r_ddot, theta, theta_dot = x.r_v, x.r_dot, x.r_ddot, x.theta_v, x.theta_dot
        u_ff = 0.0
        if self.reference is not None:
            self._ref = ref = self.reference.now(r, theta, x.dt_s)
            r, r_dot, r_ddot = ref.r_v, ref.r_dot, 0.0
            u_ff = g.reference_weight * ref.u_ff_v
        if self.level_filter is not None:
            theta, theta_dot, r_f, r_dot_f = self.level_filter.peek(
                theta, theta_dot, r, r_dot, x.dt_s
            )
            if self.reference is not None:
                r, r_dot = r_f, r_dot_f
        e = r - theta
        e_dot = r_dot - theta_dot
        d_term = g.h4 * sig(e_dot, g.beta)
        g_int = g.h1 * sig(e, g.alpha) + g.h2 * e + g.h3 * e * e * e + d_term
        if g.setpoint_weight == 1.0:
            g_out = g_int
        else:
            e_w = g.setpoint_weight * r - theta
            g_out = g.h1 * sig(e_w, g.alpha) + g.h2 * e_w + g.h3 * e_w * e_w * e_w + d_term
        # B acts on λb·θ + φ·r: φ is a feedforward of r (the model's steady-state input).
        b_level = g.model_weight_b * theta + g.feedforward_weight * r
        base = (r_ddot + m.a * g.model_weight_a * theta_dot + m.b * b_level) + g_out
        if u_ff != 0.0:
            base += m.c * u_ff
        return g_int, e_dot, base

    def update(self, x: LawInput) -> LawOutput:
        gains = self.gains
        g_term, e_dot, base = self._terms(x)
        ref = self.reference
        if ref is not None and ref.handover_v != 0.0 and gains.k > 0.0:
            self._hand_over(gains.reference_weight * ref.handover_v)
        s = e_dot + self.integral
        u_raw = (base + gains.k * math.tanh(s / gains.omega)) / self.model.c
        self._base = base  # the terms are recomputed from these on demand
        self._s = s
        high, low = u_raw > self.u_max_v, u_raw < self.u_min_v
        if gains.tracking_s > 0.0 and gains.k > 0.0 and (high or low):
            limit = self.u_max_v if high else self.u_min_v
            z = (self.model.c * limit - base) / gains.k
            z = TRACK_Z if z > TRACK_Z else (-TRACK_Z if z < -TRACK_Z else z)
            edge = gains.omega * math.atanh(z) - e_dot
            frac = min(1.0, x.dt_s / gains.tracking_s)
            moved = self.integral + x.dt_s * g_term + frac * (edge - self.integral)
            self.integral = finite_or(moved, self.integral)
        elif not ((high and g_term > 0.0) or (low and g_term < 0.0)):
            self.integral = finite_or(self.integral + x.dt_s * g_term, self.integral)
        u_v = clamp(u_raw, self.u_min_v, self.u_max_v)
        if self.reference is not None:
            self.reference.observe(u_v, x.theta_v, x.dt_s)
            self.reference.advance(x.dt_s)
        if self.level_filter is not None:
            self.level_filter.commit()
        return LawOutput(u_v, u_raw, s)

    def _hand_over(self, u_v: float) -> None:
        """The feedforward now carries ``u_v`` more of the steady input: take it off the
        integral's share K·tanh(I/Ω)/C (the steady part, ė = 0)."""
        g = self.gains
        z = math.tanh(self.integral / g.omega) - self.model.c * u_v / g.k
        z = min(max(z, -0.999999), 0.999999)
        self.integral = finite_or(g.omega * math.atanh(z), self.integral)

    def terms(self) -> tuple[float, ...]:
        """The last update's ``LawTerms`` (as a plain tuple: the loop logs it)."""
        g, c, ref = self.gains, self.model.c, self._ref
        sw = g.k * math.tanh(self._s / g.omega) / c
        if ref is None:
            return (_NAN, self._base / c, sw, _NAN, _NAN, _NAN, _NAN)
        ff = g.reference_weight * ref.u_ff_v
        return (ff, (self._base - c * ff) / c, sw, ref.r_v, _NAN, _NAN, _NAN)

    @property
    def components(self) -> LawTerms:
        return LawTerms(*self.terms())

    def initialize(self, u_v: float, x: LawInput) -> None:
        # Solve C·u = base + K·tanh((ė + I)/Ω) for I; if u is out of the law's reach
        # (|tanh| would have to be >= 1) take the nearest reachable I.
        _, e_dot, base = self._terms(x)
        k = self.gains.k
        if k == 0.0:
            return
        z = (self.model.c * u_v - base) / k
        z = min(max(z, -0.999999), 0.999999)
        target = finite_or(self.gains.omega * math.atanh(z) - e_dot, 0.0)
        self.integral = self._nearest_to_zero(target, e_dot, base)

    def _nearest_to_zero(self, target: float, e_dot: float, base: float) -> float:
        """Where the clamp gives the same output over a range of I (the last output is
        out of the law's reach, or at a limit), the I of that range nearest 0: parking I
        deep in tanh's saturation (|I| ~ 7·Ω) can take minutes of ∫g to undo."""
        g, c = self.gains, self.model.c
        u = clamp(
            (base + g.k * math.tanh((e_dot + target) / g.omega)) / c, self.u_min_v, self.u_max_v
        )
        if u >= self.u_max_v:
            z_edge = (c * self.u_max_v - base) / g.k  # tanh must be at least this
            if z_edge <= -1.0:
                return 0.0
            edge = g.omega * math.atanh(min(z_edge, 0.999999)) - e_dot
            return finite_or(max(0.0, edge) if edge <= target else target, target)
        if u <= self.u_min_v:
            z_edge = (c * self.u_min_v - base) / g.k  # tanh must be at most this
            if z_edge >= 1.0:
                return 0.0
            edge = g.omega * math.atanh(max(z_edge, -0.999999)) - e_dot
            return finite_or(min(0.0, edge) if edge >= target else target, target)
        return target


class NtsmcArray:
    """``Ntsmc`` over arrays of runs, expression for expression (tankctl/laws/arrays.py).

    ``reference`` is the reference model's array form for the runs whose gains have
    one (its ``on`` mask); None when no run has one."""

    def __init__(
        self,
        gains: Sequence[NtsmcGains],
        models: Sequence[LawModel],
        limits: OutputLimits,
        reference: ReferenceArray | None = None,
    ):
        self.p, self.m = Params(gains), Params(models)
        self.lo, self.hi = limits.u_min_v, limits.u_max_v
        self.reference = reference
        self.integral = np.zeros(len(gains))
        self.level_filter = LevelFilterArray(self.p.level_tau_s)

    def update(
        self, r: Array, r_dot: Array, r_ddot: Array, theta: Array, theta_dot: Array, dt: float
    ) -> tuple[Array, Array, Array]:
        p, m, ref, sig = self.p, self.m, self.reference, arrays.sig
        theta_raw = theta
        if ref is not None:
            u_ff, y_ref, y_ref_dot = ref.now(r, theta, dt)
            r = np.where(ref.on, y_ref, r)
            r_dot = np.where(ref.on, y_ref_dot, r_dot)
            r_ddot = np.where(ref.on, 0.0, r_ddot)
        if self.level_filter.on.any():
            theta, theta_dot, r_f, r_dot_f = self.level_filter.update(
                [theta, theta_dot, r, r_dot], dt
            )
            if ref is not None:
                r = np.where(ref.on, r_f, r)
                r_dot = np.where(ref.on, r_dot_f, r_dot)
        e = r - theta
        e_dot = r_dot - theta_dot
        d_term = p.h4 * sig(e_dot, p.beta)
        g = p.h1 * sig(e, p.alpha) + p.h2 * e + p.h3 * e * e * e + d_term
        e_w = p.setpoint_weight * r - theta
        g_out = p.h1 * sig(e_w, p.alpha) + p.h2 * e_w + p.h3 * e_w * e_w * e_w + d_term
        b_level = p.model_weight_b * theta + p.feedforward_weight * r
        base = (r_ddot + m.a * p.model_weight_a * theta_dot + m.b * b_level) + g_out
        if ref is not None:
            base = np.where(ref.on, base + m.c * u_ff, base)
            ref.advance()
            if ref.handing:
                self._hand_over(ref.weight * ref.handover)
        s = e_dot + self.integral
        u_raw = (base + p.k * np.tanh(s / p.omega)) / m.c
        self.integral = self._integrate(g, e_dot, base, u_raw, dt)
        u = arrays.clamp(u_raw, self.lo, self.hi)
        if ref is not None:
            ref.observe(u, theta_raw, dt)
        return u, u_raw, s

    def _hand_over(self, u_v: Array) -> None:
        """``Ntsmc._hand_over`` for the runs whose reference line changed."""
        p = self.p
        with np.errstate(divide="ignore", invalid="ignore"):
            z = np.clip(
                np.tanh(self.integral / p.omega) - self.m.c * u_v / p.k, -0.999999, 0.999999
            )
            moved = arrays.keep_finite(p.omega * np.arctanh(z), self.integral)
        self.integral = np.where((u_v != 0.0) & (p.k > 0.0), moved, self.integral)

    def _integrate(self, g: Array, e_dot: Array, base: Array, u_raw: Array, dt: float) -> Array:
        """I after this cycle: the freeze rule, or back-calculation where tracking_s > 0."""
        p, keep = self.p, arrays.keep_finite
        high, low = u_raw > self.hi, u_raw < self.lo
        freeze = (high & (g > 0.0)) | (low & (g < 0.0))
        plain = np.where(freeze, self.integral, keep(self.integral + dt * g, self.integral))
        track = (p.tracking_s > 0.0) & (p.k > 0.0) & (high | low)
        if track.any():
            with np.errstate(divide="ignore", invalid="ignore"):
                limit = np.where(high, self.hi, self.lo)
                z = np.clip((self.m.c * limit - base) / p.k, -TRACK_Z, TRACK_Z)
                edge = p.omega * np.arctanh(z) - e_dot
                frac = np.minimum(1.0, dt / p.tracking_s)
                moved = self.integral + dt * g + frac * (edge - self.integral)
            plain = np.where(track, keep(moved, self.integral), plain)
        return plain
