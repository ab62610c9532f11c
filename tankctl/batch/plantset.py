"""Named plant variants for tuning and sweeps (``--plants eq29,eq31,torricelli``)."""

from __future__ import annotations

from tankctl.config import (
    FopdtPlant,
    Plant,
    SecondOrderPlant,
    TorricelliPlant,
    load_file,
    resolve,
)
from tankctl.errors import UsageError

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
        grid = grid_plant(name)
        if grid is not None:
            out.append((name, grid))
            continue
        if name.endswith((".yaml", ".yml")):
            from tankctl.config import Profile

            profile = load_file(Profile, resolve(name, "config/profiles", "profile"))
            if profile.plant is None:
                raise UsageError(f"--plants {name}: the profile has no plant")
            out.append((name, profile.plant))
            continue
        raise UsageError(
            f"--plants: unknown plant {name!r} (names: {', '.join(NAMED_PLANTS)}, "
            "fopdt-K-T-L, tank-K-T-L, or a profile YAML with a plant)"
        )
    if not out:
        raise UsageError("--plants: give at least one plant")
    return out
