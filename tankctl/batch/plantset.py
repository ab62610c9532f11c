"""Named plant variants for tuning and sweeps (``--plants eq29,eq31,torricelli``), model
files (``tankctl identify -o``) and the plants around a model that its uncertainty spans."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from tankctl.config import (
    FopdtPlant,
    Plant,
    SecondOrderPlant,
    TorricelliPlant,
    load_file,
    read_yaml,
    resolve,
)
from tankctl.core.errors import UsageError

if TYPE_CHECKING:
    from tankctl.analysis.model_file import ModelFile

NAMED_PLANTS: dict[str, tuple[Plant, str]] = {
    "eq29": (FopdtPlant(), "identified plant 0.64 e^-4s/(35s+1) (nominal)"),
    "eq31": (
        FopdtPlant(gain=0.832, tau_s=45.5, dead_time_s=2.8),
        "robustness plant 0.832 e^-2.8s/(45.5s+1): +30 % K and T, -30 % dead time",
    ),
    "torricelli": (TorricelliPlant(), "nonlinear sqrt(h) tank identified as Eq 29"),
    "eq30": (SecondOrderPlant(), "the paper's second-order law model (Eq 30)"),
    "eq32": (
        SecondOrderPlant(a=0.379, b=0.00785, c=0.00653),
        "second-order reduction of Eq 31 (Eq 32)",
    ),
}


def parse_weighted_plants(text: str) -> list[tuple[str, Plant, float]]:
    """``NAME[:WEIGHT],...``: plants with their weight in a tuning objective (default 1)."""
    out = []
    for raw in text.split(","):
        name, sep, weight_text = raw.strip().rpartition(":")
        if not sep or "/" in weight_text or weight_text.endswith((".yaml", ".yml")):
            name, weight = raw.strip(), 1.0
        else:
            try:
                weight = float(weight_text)
            except ValueError:
                raise UsageError(f"--plants {raw.strip()!r}: weight must be a number") from None
            if not (weight > 0.0 and weight < float("inf")):
                raise UsageError(f"--plants {raw.strip()!r}: weight must be > 0")
        if name:
            (plant,) = parse_plants(name)
            out.append((plant[0], plant[1], weight))
    if not out:
        raise UsageError("--plants: give at least one plant")
    return out


def grid_plant(name: str) -> Plant | None:
    """``fopdt-K-T-L`` (Eq 29's form) or ``tank-K-T-L`` (a √h tank calibrated by the
    3.5 V step to K, T s, L s); None if ``name`` is neither."""
    kind, _, rest = name.partition("-")
    if kind not in ("fopdt", "tank"):
        return None
    try:
        k, t, td = (float(x) for x in rest.split("-"))
    except ValueError:
        raise UsageError(
            f"--plants {name!r}: expected {kind}-K-T-L, e.g. {kind}-0.64-35-4"
        ) from None
    if not (k > 0.0 and t > 0.0 and td >= 0.0):
        raise UsageError(f"--plants {name!r}: K and T must be > 0, L >= 0")
    if kind == "fopdt":
        return FopdtPlant(gain=k, tau_s=t, dead_time_s=td)
    return TorricelliPlant(identified_gain=k, identified_tau_s=t, identified_dead_time_s=td)


def parse_plants(text: str) -> list[tuple[str, Plant]]:
    """Comma-separated names (see NAMED_PLANTS) or profile/plant YAML paths with a plant."""
    out: list[tuple[str, Plant]] = []
    for raw in text.split(","):
        name = raw.strip()
        if not name:
            continue
        if name in NAMED_PLANTS:
            out.append((name, NAMED_PLANTS[name][0]))
            continue
        if name.endswith((".yaml", ".yml")):  # a file first: it may be named fopdt-….yaml
            model = model_file_of(name)
            if model is not None:
                out.append((name, model.plant))
                continue
            from tankctl.config import Profile

            profile = load_file(Profile, resolve(name, "config/profiles", "profile"))
            if profile.plant is None:
                raise UsageError(f"--plants {name}: the profile has no plant")
            out.append((name, profile.plant))
            continue
        grid = grid_plant(name)
        if grid is not None:
            out.append((name, grid))
            continue
        raise UsageError(
            f"--plants: unknown plant {name!r} (names: {', '.join(NAMED_PLANTS)}, "
            "fopdt-K-T-L, tank-K-T-L, a model file from tankctl identify -o, "
            "or a profile YAML with a plant)"
        )
    if not out:
        raise UsageError("--plants: give at least one plant")
    return out


def model_file_of(name: str) -> ModelFile | None:
    """The model file at ``name`` if it is one (a ``model:`` law-model block beside an
    FOPDT ``plant:``, as ``tankctl identify -o`` writes), else None (a profile)."""
    path = resolve(name, "config/models", "plant")
    doc = read_yaml(path)
    if not (isinstance(doc, dict) and "model" in doc and "plant" in doc):
        return None
    from tankctl.analysis.model_file import ModelFile

    model = load_file(ModelFile, path)
    if not isinstance(model.plant, FopdtPlant):
        raise UsageError(f"--plants {name}: a model file's plant must be an FOPDT")
    return model


@dataclass(frozen=True)
class Uncertainty:
    """Relative ranges around a model: K·(1 ± gain), T·(1 ± tau), L·(1 + dead_lo … dead_hi)."""

    gain: float = 0.3
    tau: float = 0.3
    dead_lo: float = -0.3
    dead_hi: float = 1.0

    def describe(self) -> str:
        return (
            f"K ±{self.gain * 100:g} %, T ±{self.tau * 100:g} %, dead time "
            f"{self.dead_lo * 100:+g} %…{self.dead_hi * 100:+g} %"
        )


PAPER_UNCERTAINTY = Uncertainty()
"""The paper's robustness study: ±30 % K and T, dead time −30 %…+100 %."""


def parse_uncertainty(text: str) -> Uncertainty | None:
    """``paper``, ``none`` or ``K,T,LLO:LHI`` as fractions (paper = ``0.3,0.3,-0.3:1``)."""
    flag = f"--uncertainty {text!r}"
    if text == "paper":
        return PAPER_UNCERTAINTY
    if text == "none":
        return None
    parts = text.split(",")
    if len(parts) != 3 or parts[2].count(":") != 1:
        raise UsageError(f"{flag}: expected paper, none or K,T,LLO:LHI (e.g. 0.3,0.3,-0.3:1)")
    lo_text, hi_text = parts[2].split(":")
    try:
        k, t, lo, hi = (float(x) for x in (parts[0], parts[1], lo_text, hi_text))
    except ValueError:
        raise UsageError(f"{flag}: expected numbers (fractions, 0.3 = 30 %)") from None
    if not all(math.isfinite(x) for x in (k, t, lo, hi)):
        raise UsageError(f"{flag}: expected finite numbers")
    if not (0.0 <= k < 1.0 and 0.0 <= t < 1.0 and -1.0 < lo <= 0.0 <= hi):
        raise UsageError(f"{flag}: need 0 <= K, T < 1 and -1 < LLO <= 0 <= LHI")
    return Uncertainty(k, t, lo, hi)


CORNERS: tuple[tuple[int, int, int], ...] = (
    (+1, -1, +1),  # fast, high gain, long dead time: the stability limit
    (+1, +1, -1),  # the paper's Eq 31 direction (+K, +T, −L)
    (-1, +1, -1),  # slow and weak: windup, sluggish recovery
    (-1, -1, +1),  # weak, fast, long dead time
)
"""The corners of the uncertainty box a tuning is held to, besides the model itself: the
stability-limiting one, the paper's Eq 31 direction and the two weak-pump ones (all 8
corners cost twice the time for little: the others lie between these in K/T and L/T)."""


def uncertain_plants(
    name: str, plant: FopdtPlant, spread: Uncertainty
) -> list[tuple[str, FopdtPlant]]:
    """The model and the corners of its uncertainty box (``CORNERS``)."""
    out = [(name, plant)]
    for sk, st, sl in CORNERS:
        k = plant.gain * (1.0 + sk * spread.gain)
        t = plant.tau_s * (1.0 + st * spread.tau)
        l_frac = spread.dead_hi if sl > 0 else spread.dead_lo
        d = plant.dead_time_s * (1.0 + l_frac)
        label = (
            f"{name} K{sk * spread.gain * 100:+.0f}% T{st * spread.tau * 100:+.0f}% "
            f"L{l_frac * 100:+.0f}%"
        )
        variant = FopdtPlant(gain=k, tau_s=t, dead_time_s=d)
        if variant != plant:
            out.append((label, variant))
    return out
