"""Gains from an FOPDT model K·e^(−L·s)/(T·s + 1), by formula: no search, seconds.

``tankctl tune --from-model MODEL.yaml`` writes one gain set with every law:

- the law model A, B, C by the paper's reduction e^(−Ls) ≈ 1/(1 + Ls)
  (``identify.taylor_reduction``);
- ``smcr``: Camacho & Smith's published tuning, from K, T, L (``laws.smcr``);
- ``pid``: a λ-tuned PI (IMC), λ = 3·L: Kc = T/(K·(λ + L)), Ti = T;
- ``ntsmc``, ``tsmc``, ``smc``: the base gain set's sections (the shipped default)
  rescaled in time, by the rule below; NTSMC's reference model (laws/reference.py),
  where the base set has one, becomes the model itself (K, T, L), fed forward in
  full (κ = 1: the default's κ < 1 hedges the grid's gain spread around Eq 29).

The scaling rule. With the model in the law, u = (1/C)[r̈ + Aθ̇ + Bθ + ...] cancels
the model's A, B, C, so on the model the error obeys a plant-free equation:
NTSMC ë = −g(e, ė) − k·tanh(s/Ω) with s = ė + ∫g; TSMC ṡ = −w·sat(s/Ω);
SMC ṡ = −ρ·sat(s/φ). K and T enter only through A, B, C, which the model file
gives. What the inversion cannot cancel is the dead time (the reduction is
exact only for L → 0), and it sets how fast the loop may be: a plant whose
dead time is σ times the base model's needs the same error dynamics σ times
slower. Substituting t' = σ·t into those equations gives, per law,

- NTSMC: h1, h2, h3, k ∝ 1/σ², h4 ∝ σ^(β−2), Ω ∝ 1/σ; α, β unchanged;
- TSMC: β ∝ 1/σ, w ∝ 1/σ², Ω ∝ 1/σ; p, q and the guard ε (volts) unchanged;
- SMC: γ ∝ 1/σ, ρ ∝ 1/σ², φ ∝ 1/σ;
- every derivative filter τ ∝ σ, and any other parameter by the unit in its
  name: a time (``…_s``) ∝ σ, a rate (``…_per_s``) ∝ 1/σ,

with σ = L / L_base, L_base the dead time of the base set's own law model
(from its A and B: T + L = A/B, T·L = 1/B, L the smaller root). Level
amplitudes do not scale (the steps are in % of span on every rig).
Parameters a later version adds that this rule does not know are copied
unscaled and listed in the provenance.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from tankctl.analysis.identify import Fopdt, taylor_reduction
from tankctl.config import (
    LAWS,
    GainSet,
    LawModel,
    PidGains,
    SmcrGains,
)

LAMBDA_PER_DEAD_TIME = 3.0
"""λ-tuning: closed-loop time constant λ = 3·L (robust to the paper's +100 % dead time)."""

# Exponent of σ per parameter (value' = value·σ^exp); "beta-2" for NTSMC's h4.
NTSMC_EXP: dict[str, float | str] = {
    "h1": -2.0, "h2": -2.0, "h3": -2.0, "h4": "beta-2", "k": -2.0, "omega": -1.0,
    "alpha": 0.0, "beta": 0.0, "derivative_tau_s": 1.0,
    "reference_lag_s": 1.0, "reference_headroom_v": 0.0, "reference_weight": 0.0,
    "reference_gain_range": 0.0, "reference_offset_v": 0.0,
    # The reference model is the model itself (set in from_model, not scaled).
    "reference_gain": 0.0, "reference_tau_s": 0.0, "reference_dead_time_s": 0.0,
}  # fmt: skip
TSMC_EXP: dict[str, float | str] = {
    "beta": -1.0, "w": -2.0, "omega": -1.0, "p": 0.0, "q": 0.0, "eps": 0.0,
    "derivative_tau_s": 1.0,
}  # fmt: skip
SMC_EXP: dict[str, float | str] = {
    "gamma": -1.0, "rho": -2.0, "phi": -1.0, "derivative_tau_s": 1.0,
}  # fmt: skip
EXPONENTS = {"ntsmc": NTSMC_EXP, "tsmc": TSMC_EXP, "smc": SMC_EXP}


def simc_pi(model: Fopdt) -> PidGains:
    """Skogestad's SIMC PI with τc = θ: Kc = T/(K(τc + θ)), Ti = min(T, 4(τc + θ))."""
    k, tau, theta = _checked(model)
    tau_c = theta
    kc = tau / (k * (tau_c + theta))
    ti = min(tau, 4.0 * (tau_c + theta))
    return PidGains(kp=kc, ki=kc / ti, kd=0.0)


def lambda_pi(model: Fopdt, lambda_s: float | None = None) -> PidGains:
    """λ-tuning (IMC PI): Kc = T/(K(λ + θ)), Ti = T; λ = 3θ unless given."""
    k, tau, theta = _checked(model)
    lam = LAMBDA_PER_DEAD_TIME * theta if lambda_s is None else lambda_s
    kc = tau / (k * (lam + theta))
    return PidGains(kp=kc, ki=kc / tau, kd=0.0)


def smcr_for(model: Fopdt, derivative_tau_s: float | None = None) -> SmcrGains:
    """SMCr on the model with the published tuning (λ1, λ0, K_D, δ left to the law)."""
    k, tau, theta = _checked(model)
    return SmcrGains(gain=k, tau_s=tau, dead_time_s=theta, derivative_tau_s=derivative_tau_s)


def _checked(model: Fopdt) -> tuple[float, float, float]:
    k, tau, theta = model.gain, model.tau_s, model.dead_time_s
    for name, value in (("gain", k), ("tau_s", tau), ("dead_time_s", theta)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"model {name} must be a finite number > 0, got {value!r}")
    return k, tau, theta


def model_plant(law_model: LawModel) -> tuple[float, float]:
    """(T, L) of the FOPDT whose reduction is this law model (L the smaller root)."""
    a, b = law_model.a, law_model.b
    if not (b > 0.0 and a > 0.0):
        raise ValueError("the law model needs A > 0 and B > 0 to stand for an FOPDT")
    total, product = a / b, 1.0 / b
    disc = max(0.0, total * total - 4.0 * product)
    small = (total - math.sqrt(disc)) / 2.0
    return total - small, small


def time_scale(model: Fopdt, base: GainSet) -> float:
    """σ = L / L_base (see the module doc)."""
    _, _, theta = _checked(model)
    _, l_base = model_plant(base.model)
    return theta / l_base


def _by_unit(name: str) -> float | None:
    """A parameter the rule does not list, by the unit in its name: a time (``_s``)
    scales with σ, a rate (``_per_s``) with 1/σ; anything else is not known."""
    if name.endswith("_per_s"):
        return -1.0
    if name.endswith("_s"):
        return 1.0
    return None


def scaled_section(law: str, section: Any, sigma: float) -> tuple[Any, list[str]]:
    """The law's section time-scaled by σ, and the fields the rule does not know."""
    rule = EXPONENTS[law]
    changes: dict[str, Any] = {}
    unknown: list[str] = []
    for f in dataclasses.fields(section):
        value = getattr(section, f.name)
        if value is None or isinstance(value, bool):
            continue
        exp = rule.get(f.name)
        if exp is None:
            exp = _by_unit(f.name)
        if exp is None:
            unknown.append(f.name)
            continue
        if exp == "beta-2":
            exp = float(section.beta) - 2.0
        assert isinstance(exp, float)
        if exp != 0.0:
            changes[f.name] = float(value) * sigma**exp
    return dataclasses.replace(section, **changes), unknown


def from_model(
    base: GainSet,
    model: Fopdt,
    *,
    name: str,
    source: str,
    law_model: LawModel | None = None,
    reference_offset_v: float = 0.0,
) -> GainSet:
    """A gain set for every law from the model (see the module doc); ``law_model``: the
    model file's own A, B, C (default: the reduction of ``model``); ``reference_offset_v``
    the reference model's u₀ (a staircase's, ``ModelFile.reference_offset_v``)."""
    _checked(model)
    law_model = law_model or taylor_reduction(model)
    sigma = time_scale(model, base)
    _, l_base = model_plant(base.model)
    provenance: dict[str, Any] = {}
    sections: dict[str, Any] = {}
    common = {
        "tool": "tankctl tune --from-model",
        "model_file": source,
        "model": {"gain": model.gain, "tau_s": model.tau_s, "dead_time_s": model.dead_time_s},
        **({"reference_offset_v": round(reference_offset_v, 6)} if reference_offset_v else {}),
    }
    for law in ("ntsmc", "tsmc", "smc"):
        section = getattr(base, law)
        if section is None:
            continue
        if getattr(section, "derivative_tau_s", "absent") is None:
            # The set-wide τ applied to this law: scale it as its own.
            section = dataclasses.replace(section, derivative_tau_s=base.derivative_tau_s)
        scaled, unknown = scaled_section(law, section, sigma)
        if getattr(scaled, "reference_gain", 0.0) > 0.0:
            scaled = dataclasses.replace(
                scaled,
                reference_gain=model.gain,
                reference_tau_s=model.tau_s,
                reference_dead_time_s=model.dead_time_s,
                reference_offset_v=reference_offset_v,
                # A share κ < 1 hedges a plant gain unlike the model's (the default's
                # grid around Eq 29); a rig's own identified model feeds forward fully.
                reference_weight=1.0,
            )
        sections[law] = scaled
        provenance[law] = {
            **common,
            "method": f"{base.name!r} {law} time-scaled by sigma = L/L_base = "
            f"{model.dead_time_s:g}/{l_base:.4g} = {sigma:.4g} (see tankctl.analysis.model_gains)",
            "base_gain_set": base.name,
            "sigma": sigma,
            **({"copied_unscaled": unknown} if unknown else {}),
        }
    base_smcr_tau = None if base.smcr is None else base.smcr.derivative_tau_s
    smcr_tau = None if base_smcr_tau is None else base_smcr_tau * sigma
    sections["smcr"] = smcr_for(model, smcr_tau)
    provenance["smcr"] = {**common, "method": "Camacho & Smith 2000 published tuning"}
    sections["pid"] = lambda_pi(model)
    lam = LAMBDA_PER_DEAD_TIME * model.dead_time_s
    provenance["pid"] = {
        **common,
        "method": f"lambda-tuned PI (IMC), lambda = 3 L = {lam:g} s: Kc = T/(K(lambda + L)), "
        "Ti = T; no derivative",
    }
    # Gain-set-wide parameters besides the model and the laws: by their unit, as above.
    own = {"name", "description", "provenance", "model", *LAWS}
    extra: dict[str, Any] = {}
    for f in dataclasses.fields(base):
        value = getattr(base, f.name)
        if f.name in own or not isinstance(value, int | float) or isinstance(value, bool):
            continue
        exp = _by_unit(f.name)
        if exp is None:
            for rec in provenance.values():
                rec.setdefault("copied_unscaled", []).append(f"gain set {f.name}")
        else:
            extra[f.name] = float(value) * sigma**exp
    return dataclasses.replace(
        base,
        **extra,
        name=name,
        description=f"gains by formula from the model {source} "
        f"(K {model.gain:g}, T {model.tau_s:g} s, L {model.dead_time_s:g} s)",
        provenance={k: provenance[k] for k in LAWS if k in provenance},
        model=law_model,
        **sections,
    )
