"""Writing a tuned gain set: the YAML ``tankctl run --gains PATH`` loads, with provenance."""

from __future__ import annotations

import dataclasses
import datetime as dt
import math
from pathlib import Path
from typing import Any

from tankctl.config import LAWS, GainSet, typedload
from tankctl.core.provenance import __version__, git_commit


def round_sig(value: float, digits: int = 4) -> float:
    """Round to significant digits: files stay readable, and the metrics recorded are
    those of the rounded values."""
    if value == 0.0 or not math.isfinite(value):
        return value
    return round(value, digits - 1 - math.floor(math.log10(abs(value))))


def merged(
    base: GainSet, law: str, values: dict[str, float], record: dict[str, Any], name: str
) -> GainSet:
    """The base gain set with ``law``'s section replaced and its provenance recorded;
    the provenance of the other laws (per-law records) is kept."""
    section = dataclasses.replace(base.for_law(law), **values)
    provenance: dict[str, Any] = {
        k: v for k, v in base.provenance.items() if k in LAWS and isinstance(v, dict)
    }
    for other in LAWS:
        if other != law and getattr(base, other) is not None and other not in provenance:
            provenance[other] = {"source": f"copied from gain set {base.name!r}"}
    provenance[law] = record
    ordered = {k: provenance[k] for k in LAWS if k in provenance}
    return dataclasses.replace(
        base,
        **{law: section},
        name=name,
        description=base.description or "gain sets found by tankctl tune",
        provenance=ordered,
    )


def header(gains: GainSet) -> str:
    """The file's comment: how each law's gains were found (from its provenance)."""
    lines = [f"Gain set {gains.name!r}: {gains.description}", ""]
    for law in LAWS:
        if getattr(gains, law) is None:
            continue
        rec = gains.provenance.get(law)
        if isinstance(rec, dict) and rec.get("tool") == "tankctl tune":
            lines.append(
                f"{law}: tankctl tune {rec.get('date_utc', '')}, CMA-ES, plants "
                f"{', '.join(rec.get('plants', []))}, seeds {rec.get('seeds')}, budget "
                f"{rec.get('budget')}, seed {rec.get('seed')}, profile {rec.get('profile')}"
            )
        elif isinstance(rec, dict):
            lines.append(f"{law}: {rec.get('source', rec.get('method', 'see provenance'))}")
        else:
            lines.append(f"{law}: no provenance recorded")
    lines += [
        "",
        "Per-law provenance (command, objective and weights, start values, metrics per plant)",
        "is under provenance.<law>. Use: tankctl run --controller LAW --gains NAME|PATH",
    ]
    return "\n".join(lines)


def render(gains: GainSet, header: str) -> str:
    import yaml

    data = typedload.to_plain(gains)
    for law in LAWS:
        if data.get(law) is not None:
            data[law] = {k: v for k, v in data[law].items() if v is not None}
        elif law in data:
            del data[law]
    comment = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines())
    return comment + yaml.safe_dump(data, sort_keys=False, allow_unicode=True, width=100)


def write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)


def now_utc() -> str:
    return dt.datetime.now(dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


__all__ = [
    "__version__",
    "git_commit",
    "header",
    "merged",
    "now_utc",
    "render",
    "round_sig",
    "write",
]
