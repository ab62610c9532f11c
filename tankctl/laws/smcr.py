"""SMCr: sliding-mode control for first-order-plus-dead-time processes.

O. Camacho and C. A. Smith, "Sliding mode control: an approach to regulate
nonlinear chemical processes", ISA Transactions 39 (2000) 205–218. For the
FOPDT model K e^(−t0·s)/(τs + 1) (the dead time by a first-order Taylor
approximation) the paper gives

    S = sign(K)·(−dX/dt + λ1·e + λ0·∫e dt)
    u = (t0·τ/K)·(X/(t0·τ) + λ0·e) + K_D·S/(|S| + δ)

with the tuning  λ1 = (t0 + τ)/(t0·τ),  λ0 <= λ1²/4 (critically damped surface),
K_D = (0.51/|K|)(τ/t0)^0.76,  δ = 0.68 + 0.12·|K|·K_D·λ1.
The formulas here are the ones the issue and docs/laws.md quote; the paper text itself
was not available in this workplace (its tuning is also restated in Camacho,
Rojas and García-Gabín, ISA Transactions 46 (2007) 95–101).

Units are the paper's percent of span (level %, controller output %), not volts:
δ is an empirical constant and does not scale (docs/laws.md). The law converts at its
edges: θ, r and θ̇ come in as volts, u goes out as volts.

∫e integrates after the output is computed and freezes while the output is
clamped and e pushes further into the clamp (the NTSMC rule).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from tankctl.core.bounds import MAX_DEAD_TIME_S, MAX_PLANT_GAIN, NONNEGATIVE, POSITIVE, TAU
from tankctl.core.units import PCT_PER_V, clamp
from tankctl.laws import arrays
from tankctl.laws.arrays import Array, Params
from tankctl.laws.base import LawInput, LawModel, LawOutput, LawTerms, OutputLimits, finite_or

_NAN = float("nan")

# Level and output both span 0–5 V = 0–100 % (PCT_PER_V of core.units).


@dataclass(frozen=True)
class SmcrGains:
    """SMCr (Camacho & Smith 2000) for an FOPDT model, in percent of span.

    The model is the identified FOPDT (K in level % per output %, which equals
    volts per volt on the 0–5 V spans). The tuning parameters left out (None)
    take the published values: λ1 = (t0 + τ)/(t0·τ), λ0 = λ1²/4,
    K_D = (0.51/|K|)(τ/t0)^0.76, δ = 0.68 + 0.12·|K|·K_D·λ1.
    """

    gain: float = field(default=0.64, metadata={"ge": -MAX_PLANT_GAIN, "le": MAX_PLANT_GAIN})
    tau_s: float = field(default=35.0, metadata=TAU)
    dead_time_s: float = field(default=4.0, metadata={"gt": 0.0, "le": MAX_DEAD_TIME_S})
    lambda1: float | None = field(default=None, metadata=POSITIVE)
    """Surface weight on e (1/s)."""
    lambda0: float | None = field(default=None, metadata=POSITIVE)
    """Surface weight on ∫e (1/s²); stable for λ0 <= λ1²/4 (published: equal)."""
    kd: float | None = field(default=None, metadata=NONNEGATIVE)
    """Switching gain K_D (output %)."""
    delta: float | None = field(default=None, metadata=POSITIVE)
    """Smoothing δ of S/(|S| + δ) (level %/s)."""
    derivative_tau_s: float | None = field(default=None, metadata=POSITIVE)
    """This law's derivative filter τ; None: the gain set's ``derivative_tau_s``."""

    def check(self) -> None:
        if self.gain == 0.0 or not math.isfinite(self.gain):
            raise ValueError("smcr.gain must be a non-zero finite number")


class SmcrTuning:
    """The resolved parameters: the model plus λ1, λ0, K_D, δ (published or given)."""

    def __init__(self, g: SmcrGains):
        k, tau, t0 = g.gain, g.tau_s, g.dead_time_s
        self.k = k
        self.sign_k = 1.0 if k > 0.0 else -1.0
        self.t0_tau = t0 * tau
        self.lambda1 = g.lambda1 if g.lambda1 is not None else (t0 + tau) / (t0 * tau)
        self.lambda0 = g.lambda0 if g.lambda0 is not None else self.lambda1**2 / 4.0
        self.kd = g.kd if g.kd is not None else (0.51 / abs(k)) * (tau / t0) ** 0.76
        self.delta = (
            g.delta if g.delta is not None else 0.68 + 0.12 * abs(k) * self.kd * self.lambda1
        )
        # u% = θ%/K + (t0τ/K)·λ0·e% + K_D·S/(|S| + δ)
        self.p_gain = self.t0_tau / k * self.lambda0


class Smcr:
    """SMCr (Camacho & Smith 2000) for an FOPDT model, computed in percent of span
    (docs/laws.md); its integral state gives a bumpless start.

    :param gains: this law's parameters (``SmcrGains``).
    :param model: the law model θ̈ = −Aθ̇ − Bθ + Cu the equations use.
    :param limits: the output clamp.
    """

    name = "smcr"

    def __init__(self, gains: SmcrGains, model: LawModel, limits: OutputLimits):
        self.gains = gains
        self.model = model  # unused: SMCr carries its own FOPDT model
        self.tuning = SmcrTuning(gains)
        self.u_min_v = limits.u_min_v
        self.u_max_v = limits.u_max_v
        self.integral = 0.0
        """∫e dt in %·s."""
        self._x: LawInput | None = None
        self._s = _NAN

    def reset(self) -> None:
        self.integral = 0.0

    def _terms(self, x: LawInput) -> tuple[float, float, float]:
        """(e %, the part of S without ∫e, the part of u % without the switching term)."""
        t = self.tuning
        theta = x.theta_v * PCT_PER_V
        e = (x.r_v - x.theta_v) * PCT_PER_V
        s_part = -x.theta_dot * PCT_PER_V + t.lambda1 * e
        base = theta / t.k + t.p_gain * e
        return e, s_part, base

    def update(self, x: LawInput) -> LawOutput:
        t = self.tuning
        e, s_part, base = self._terms(x)
        s = t.sign_k * (s_part + t.lambda0 * self.integral)
        u_raw = (base + t.kd * s / (abs(s) + t.delta)) / PCT_PER_V
        self._x = x  # the terms are recomputed from these on demand
        self._s = s
        if not ((u_raw > self.u_max_v and e > 0.0) or (u_raw < self.u_min_v and e < 0.0)):
            self.integral = finite_or(self.integral + x.dt_s * e, self.integral)
        return LawOutput(clamp(u_raw, self.u_min_v, self.u_max_v), u_raw, s)

    def terms(self) -> tuple[float, ...]:
        """The last update's ``LawTerms`` (as a plain tuple: the loop logs it)."""
        x, t, s = self._x, self.tuning, self._s
        if x is None:
            return (_NAN,) * 7
        base = self._terms(x)[2]
        sw = t.kd * s / (abs(s) + t.delta)
        return (_NAN, base / PCT_PER_V, sw / PCT_PER_V, _NAN, _NAN, _NAN, _NAN)

    @property
    def components(self) -> LawTerms:
        return LawTerms(*self.terms())

    def initialize(self, u_v: float, x: LawInput) -> None:
        # Solve u% = base + K_D·z, z = S/(|S| + δ), for ∫e; |z| < 1 is reachable.
        t = self.tuning
        _, s_part, base = self._terms(x)
        if t.kd == 0.0:
            return
        target = self._integral_for((u_v * PCT_PER_V - base) / t.kd, s_part)
        # Where the clamp gives the same output over a range of ∫e (the last output is
        # out of reach, or at a limit), start at the value of that range nearest 0: the
        # clipped solution would park ∫e ~1e6 deep and never come back (as NTSMC).
        s = t.sign_k * (s_part + t.lambda0 * target)
        u_pct = base + t.kd * s / (abs(s) + t.delta)
        u = clamp(u_pct / PCT_PER_V, self.u_min_v, self.u_max_v)
        if u >= self.u_max_v or u <= self.u_min_v:
            limit = self.u_max_v if u >= self.u_max_v else self.u_min_v
            z_edge = (limit * PCT_PER_V - base) / t.kd
            if abs(z_edge) >= 1.0:
                target = 0.0  # every ∫e gives the clamped output
            else:
                edge = self._integral_for(z_edge, s_part)
                # u rises with ∫e when sign(K) > 0 (falls when < 0), so the clamped set is
                # the half-line beyond `edge` in the direction that pushes u into the limit.
                # Decided from that direction, not from `target`'s side: the last output
                # exactly at the limit puts `target` on `edge`, where its side says nothing.
                into_limit = t.sign_k if limit == self.u_max_v else -t.sign_k
                inside = (0.0 - edge) * into_limit >= 0.0
                target = 0.0 if inside else edge
        self.integral = finite_or(target, 0.0)

    def _integral_for(self, z: float, s_part: float) -> float:
        """∫e at which the switching term K_D·S/(|S| + δ) equals K_D·z."""
        t = self.tuning
        z = min(max(z, -0.999999), 0.999999)
        s = z * t.delta / (1.0 - abs(z))
        return (t.sign_k * s - s_part) / t.lambda0


class SmcrArray:
    """``Smcr`` over arrays of runs, expression for expression (tankctl/laws/arrays.py)."""

    def __init__(
        self, gains: Sequence[SmcrGains], models: Sequence[LawModel], limits: OutputLimits
    ):
        self.t = Params([SmcrTuning(g) for g in gains])
        self.lo, self.hi = limits.u_min_v, limits.u_max_v
        self.integral = np.zeros(len(gains))

    def update(
        self, r: Array, r_dot: Array, r_ddot: Array, theta: Array, theta_dot: Array, dt: float
    ) -> tuple[Array, Array, Array]:
        t = self.t
        theta_pct = theta * PCT_PER_V
        e = (r - theta) * PCT_PER_V
        s_part = -theta_dot * PCT_PER_V + t.lambda1 * e
        base = theta_pct / t.k + t.p_gain * e
        s = t.sign_k * (s_part + t.lambda0 * self.integral)
        u_raw = (base + t.kd * s / (np.abs(s) + t.delta)) / PCT_PER_V
        freeze = ((u_raw > self.hi) & (e > 0.0)) | ((u_raw < self.lo) & (e < 0.0))
        self.integral = np.where(
            freeze, self.integral, arrays.keep_finite(self.integral + dt * e, self.integral)
        )
        return arrays.clamp(u_raw, self.lo, self.hi), u_raw, s
