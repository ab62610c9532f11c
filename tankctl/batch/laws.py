"""Vectorized forms of the control laws: one array element per run.

Each class mirrors the scalar law of the same name in ``tankctl.laws`` (the
reference), expression for expression, so the two agree to rounding (tested to
1e-9 through whole closed-loop runs). Parameters are arrays over runs, so every
run may have its own gains.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from tankctl.config import LawModel, OutputLimits
from tankctl.laws.ntsmc import TRACK_Z
from tankctl.laws.reference import ReferenceArray
from tankctl.laws.smcr import PCT_PER_V, SmcrTuning

Array = np.ndarray


def _col(items: Sequence[Any], name: str) -> Array:
    return np.array([float(getattr(item, name)) for item in items])


def clamp(u_raw: Array, lo: float, hi: float) -> Array:
    """As ``laws.base.clamp``: NaN goes to the lower limit."""
    return np.where(u_raw >= hi, hi, np.where(u_raw > lo, u_raw, lo))


def sig(x: Array, power: Array) -> Array:
    """|x|^power·sgn(x), 0 at 0 (``laws.base.sig``)."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        return np.where(x != 0.0, np.copysign(np.abs(x) ** power, x), 0.0)


def sat(x: Array) -> Array:
    return np.where(x > 1.0, 1.0, np.where(x < -1.0, -1.0, x))


def sgn(x: Array) -> Array:
    return np.where(x > 0.0, 1.0, np.where(x < 0.0, -1.0, 0.0))


def keep_finite(value: Array, fallback: Array) -> Array:
    return np.where(np.isfinite(value), value, fallback)


class _Model:
    def __init__(self, models: Sequence[LawModel], limits: OutputLimits):
        self.a = _col(models, "a")
        self.b = _col(models, "b")
        self.c = _col(models, "c")
        self.lo = limits.u_min_v
        self.hi = limits.u_max_v


class BatchSmc(_Model):
    def __init__(self, gains: Sequence[Any], models: Sequence[LawModel], limits: OutputLimits):
        super().__init__(models, limits)
        self.gamma = _col(gains, "gamma")
        self.rho = _col(gains, "rho")
        self.phi = _col(gains, "phi")

    def update(
        self, r: Array, r_dot: Array, r_ddot: Array, theta: Array, theta_dot: Array, dt: float
    ) -> tuple[Array, Array, Array]:
        e = r - theta
        e_dot = r_dot - theta_dot
        s = e_dot + self.gamma * e
        with np.errstate(divide="ignore", invalid="ignore"):
            switch = np.where(self.phi == 0.0, sgn(s), sat(s / self.phi))
        u_raw = (
            r_ddot + self.a * theta_dot + self.b * theta + self.gamma * e_dot + self.rho * switch
        ) / self.c
        return clamp(u_raw, self.lo, self.hi), u_raw, s


class BatchTsmc(_Model):
    def __init__(self, gains: Sequence[Any], models: Sequence[LawModel], limits: OutputLimits):
        super().__init__(models, limits)
        self.ratio = np.array([g.q / g.p for g in gains])
        self.beta = _col(gains, "beta")
        self.w = _col(gains, "w")
        self.omega = _col(gains, "omega")
        self.eps = _col(gains, "eps")

    def update(
        self, r: Array, r_dot: Array, r_ddot: Array, theta: Array, theta_dot: Array, dt: float
    ) -> tuple[Array, Array, Array]:
        ratio = self.ratio
        e = r - theta
        e_dot = r_dot - theta_dot
        s = e_dot + self.beta * sig(e, ratio)
        terminal = self.beta * ratio * np.maximum(np.abs(e), self.eps) ** (ratio - 1.0) * e_dot
        u_raw = (
            r_ddot + self.a * theta_dot + self.b * theta + terminal + self.w * sat(s / self.omega)
        ) / self.c
        return clamp(u_raw, self.lo, self.hi), u_raw, s


class BatchNtsmc(_Model):
    def __init__(
        self,
        gains: Sequence[Any],
        models: Sequence[LawModel],
        limits: OutputLimits,
        derivative_tau_s: Array | None = None,
    ):
        super().__init__(models, limits)
        self.reference: ReferenceArray | None = None
        if any(g.reference_gain > 0.0 for g in gains):
            if derivative_tau_s is None:  # as the scalar law built without the gain set
                derivative_tau_s = np.array([g.derivative_tau_s or 1.0 for g in gains])
            self.reference = ReferenceArray(gains, limits.u_min_v, limits.u_max_v, derivative_tau_s)
        self.alpha = _col(gains, "alpha")
        self.beta = _col(gains, "beta")
        self.h1 = _col(gains, "h1")
        self.h2 = _col(gains, "h2")
        self.h3 = _col(gains, "h3")
        self.h4 = _col(gains, "h4")
        self.k = _col(gains, "k")
        self.omega = _col(gains, "omega")
        self.weight = _col(gains, "setpoint_weight")
        self.tracking = _col(gains, "tracking_s")
        self.wa = _col(gains, "model_weight_a")
        self.wb = _col(gains, "model_weight_b")
        self.ff = _col(gains, "feedforward_weight")
        self.integral = np.zeros(len(gains))
        level_tau = _col(gains, "level_tau_s")
        self.filtered = level_tau > 0.0
        self.level_tau = np.where(self.filtered, level_tau, 1.0)
        self.lp: list[Array] | None = None

    def _filter(self, xs: list[Array], dt: float) -> list[Array]:
        """``laws.levelfilter.LevelFilter`` on (θ, θ̇, r, ṙ) for the runs with one."""
        if self.lp is None:
            self.lp = [x.copy() for x in xs]
            self.lp_a = 1.0 - np.exp(-dt / self.level_tau)  # the batch's dt is fixed
            return xs
        a = self.lp_a
        self.lp = [old + a * (x - old) for old, x in zip(self.lp, xs, strict=True)]
        return [np.where(self.filtered, f, x) for f, x in zip(self.lp, xs, strict=True)]

    def update(
        self, r: Array, r_dot: Array, r_ddot: Array, theta: Array, theta_dot: Array, dt: float
    ) -> tuple[Array, Array, Array]:
        ref = self.reference
        theta_raw = theta
        if ref is not None:
            u_ff, y_ref, y_ref_dot = ref.now(r, theta, dt)
            r = np.where(ref.on, y_ref, r)
            r_dot = np.where(ref.on, y_ref_dot, r_dot)
            r_ddot = np.where(ref.on, 0.0, r_ddot)
        if self.filtered.any():
            theta, theta_dot, r_f, r_dot_f = self._filter([theta, theta_dot, r, r_dot], dt)
            if ref is not None:
                r = np.where(ref.on, r_f, r)
                r_dot = np.where(ref.on, r_dot_f, r_dot)
        e = r - theta
        e_dot = r_dot - theta_dot
        d_term = self.h4 * sig(e_dot, self.beta)
        g = self.h1 * sig(e, self.alpha) + self.h2 * e + self.h3 * e * e * e + d_term
        e_w = self.weight * r - theta
        g_out = self.h1 * sig(e_w, self.alpha) + self.h2 * e_w + self.h3 * e_w * e_w * e_w + d_term
        b_level = self.wb * theta + self.ff * r
        base = (r_ddot + self.a * self.wa * theta_dot + self.b * b_level) + g_out
        if ref is not None:
            base = np.where(ref.on, base + self.c * u_ff, base)
            ref.advance()
        if ref is not None and ref.handing:
            self._hand_over(ref.weight * ref.handover)
        s = e_dot + self.integral
        u_raw = (base + self.k * np.tanh(s / self.omega)) / self.c
        high, low = u_raw > self.hi, u_raw < self.lo
        freeze = (high & (g > 0.0)) | (low & (g < 0.0))
        plain = np.where(freeze, self.integral, keep_finite(self.integral + dt * g, self.integral))
        track = (self.tracking > 0.0) & (self.k > 0.0) & (high | low)
        if track.any():
            with np.errstate(divide="ignore", invalid="ignore"):
                limit = np.where(high, self.hi, self.lo)
                z = np.clip((self.c * limit - base) / self.k, -TRACK_Z, TRACK_Z)
                edge = self.omega * np.arctanh(z) - e_dot
                frac = np.minimum(1.0, dt / self.tracking)
                moved = self.integral + dt * g + frac * (edge - self.integral)
            plain = np.where(track, keep_finite(moved, self.integral), plain)
        self.integral = plain
        u = clamp(u_raw, self.lo, self.hi)
        if ref is not None:
            ref.observe(u, theta_raw, dt)
        return u, u_raw, s

    def _hand_over(self, u_v: Array) -> None:
        """``Ntsmc._hand_over`` for the runs whose reference line changed."""
        with np.errstate(divide="ignore", invalid="ignore"):
            z = np.clip(
                np.tanh(self.integral / self.omega) - self.c * u_v / self.k, -0.999999, 0.999999
            )
            moved = keep_finite(self.omega * np.arctanh(z), self.integral)
        self.integral = np.where((u_v != 0.0) & (self.k > 0.0), moved, self.integral)


class BatchPid:
    def __init__(self, gains: Sequence[Any], models: Sequence[LawModel], limits: OutputLimits):
        self.kp = _col(gains, "kp")
        self.ki = _col(gains, "ki")
        self.kd = _col(gains, "kd")
        self.tracking = _col(gains, "tracking_s")
        self.lo = limits.u_min_v
        self.hi = limits.u_max_v
        self.integral = np.zeros(len(gains))

    def update(
        self, r: Array, r_dot: Array, r_ddot: Array, theta: Array, theta_dot: Array, dt: float
    ) -> tuple[Array, Array, Array]:
        e = r - theta
        u_raw = self.kp * e + self.integral - self.kd * theta_dot
        u = clamp(u_raw, self.lo, self.hi)
        freeze = ((u_raw > self.hi) & (e > 0.0)) | ((u_raw < self.lo) & (e < 0.0))
        plain = np.where(
            freeze, self.integral, keep_finite(self.integral + self.ki * e * dt, self.integral)
        )
        track = self.tracking > 0.0
        if track.any():
            with np.errstate(divide="ignore", invalid="ignore"):
                frac = np.minimum(1.0, dt / self.tracking)
                moved = self.integral + self.ki * e * dt + frac * (u - u_raw)
            plain = np.where(track, keep_finite(moved, self.integral), plain)
        self.integral = plain
        return u, u_raw, e


class BatchSmcr:
    def __init__(self, gains: Sequence[Any], models: Sequence[LawModel], limits: OutputLimits):
        tunings = [SmcrTuning(g) for g in gains]
        self.k = _col(tunings, "k")
        self.sign_k = _col(tunings, "sign_k")
        self.lambda1 = _col(tunings, "lambda1")
        self.lambda0 = _col(tunings, "lambda0")
        self.kd = _col(tunings, "kd")
        self.delta = _col(tunings, "delta")
        self.p_gain = _col(tunings, "p_gain")
        self.lo = limits.u_min_v
        self.hi = limits.u_max_v
        self.integral = np.zeros(len(gains))

    def update(
        self, r: Array, r_dot: Array, r_ddot: Array, theta: Array, theta_dot: Array, dt: float
    ) -> tuple[Array, Array, Array]:
        theta_pct = theta * PCT_PER_V
        e = (r - theta) * PCT_PER_V
        s_part = -theta_dot * PCT_PER_V + self.lambda1 * e
        base = theta_pct / self.k + self.p_gain * e
        s = self.sign_k * (s_part + self.lambda0 * self.integral)
        u_raw = (base + self.kd * s / (np.abs(s) + self.delta)) / PCT_PER_V
        freeze = ((u_raw > self.hi) & (e > 0.0)) | ((u_raw < self.lo) & (e < 0.0))
        self.integral = np.where(
            freeze, self.integral, keep_finite(self.integral + dt * e, self.integral)
        )
        return clamp(u_raw, self.lo, self.hi), u_raw, s


BatchLaw = BatchSmc | BatchTsmc | BatchNtsmc | BatchPid | BatchSmcr

BATCH_LAWS: dict[str, type[BatchLaw]] = {
    "smc": BatchSmc,
    "tsmc": BatchTsmc,
    "ntsmc": BatchNtsmc,
    "pid": BatchPid,
    "smcr": BatchSmcr,
}


class ScalarLaws:
    """The batch form of a law without a vectorised one (a user's law): one scalar law
    per run, stepped in a Python loop. Slower, the same numbers as the runtime's. A law
    that raises gives NaN for that run, which the batch loop trips (0 V) as the runtime
    does."""

    def __init__(self, law: str, gains: Sequence[Any], limits: OutputLimits):
        from tankctl.laws import LawInput, make_law

        self._input = LawInput
        self.laws = [make_law(law, g, limits) for g in gains]

    def update(
        self, r: Array, r_dot: Array, r_ddot: Array, theta: Array, theta_dot: Array, dt: float
    ) -> tuple[Array, Array, Array]:
        n = len(self.laws)
        u, u_raw, s = np.empty(n), np.empty(n), np.empty(n)
        make = self._input
        for i, law in enumerate(self.laws):
            try:
                out = law.update(
                    make(
                        float(r[i]),
                        float(r_dot[i]),
                        float(r_ddot[i]),
                        float(theta[i]),
                        float(theta_dot[i]),
                        dt,
                    )
                )
                u[i], u_raw[i], s[i] = out
            except Exception:
                u[i], u_raw[i], s[i] = 0.0, np.nan, np.nan
        return u, u_raw, s
