"""Model files: an identified plant and the law model it implies, in one YAML file.

    name: rig-20261213
    description: identified by tankctl identify from runs/....mcap
    provenance: {...}               # the step, both fits, their errors
    plant: {model: fopdt, gain: 0.64, tau_s: 35.0, dead_time_s: 4.0}
    model: {a: 0.2786, b: 0.00714, c: 0.00457}

``plant`` has exactly the keys of a profile's or rig file's ``plant:`` block
(the virtual tank loads it) and ``model`` those of a gain set's ``model:``
block (the laws load it), so either can be copied over verbatim, or the file
loaded with ``load_model`` (named files live in ``config/models/``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tankctl.analysis.identify import Fit, taylor_reduction
from tankctl.config import FopdtPlant, LawModel, load_named, typedload


@dataclass(frozen=True)
class ModelFile:
    name: str = ""
    description: str = ""
    provenance: dict[str, Any] = field(default_factory=dict)
    plant: FopdtPlant = field(default_factory=FopdtPlant)
    model: LawModel = field(default_factory=LawModel)


def load_model(name: str) -> tuple[ModelFile, Path]:
    return load_named(ModelFile, name, "config/models", "model")


def _rounded(x: float) -> float:
    return float(f"{x:.6g}")


def model_file(
    fits: list[Fit], chosen: Fit, *, name: str, description: str, step: dict[str, Any]
) -> ModelFile:
    law = taylor_reduction(chosen.model)
    fopdt = chosen.model
    return ModelFile(
        name=name,
        description=description,
        provenance={
            "method": chosen.method,
            "reduction": "e^-Ls ~ 1/(1+Ls): A = (T+L)/(T·L), B = 1/(T·L), C = K/(T·L)",
            "step": step,
            "fits": {
                f.method: {
                    "gain": _rounded(f.model.gain),
                    "tau_s": _rounded(f.model.tau_s),
                    "dead_time_s": _rounded(f.model.dead_time_s),
                    "rms_v": _rounded(f.rms_v),
                    "rms_pct_of_change": _rounded(f.rms_pct_of_change),
                }
                for f in fits
            },
        },
        plant=FopdtPlant(
            gain=_rounded(fopdt.gain),
            tau_s=_rounded(fopdt.tau_s),
            dead_time_s=_rounded(fopdt.dead_time_s),
        ),
        model=LawModel(a=_rounded(law.a), b=_rounded(law.b), c=_rounded(law.c)),
    )


def dump(model: ModelFile) -> str:
    import yaml

    doc = typedload.to_plain(model)
    doc["plant"].pop("initial_level_pct", None)  # a property of a run, not of the plant
    header = (
        "# Model file written by tankctl identify. `plant` loads as the virtual tank's\n"
        "# plant (a profile's or rig file's plant: block), `model` as a gain set's model:\n"
        "# block (the laws' A, B, C by the paper's reduction e^-Ls ~ 1/(1+Ls)).\n"
    )
    return header + yaml.safe_dump(doc, sort_keys=False, allow_unicode=True)


def write_model(model: ModelFile, path: str | Path) -> Path:
    out = Path(path)
    out.write_text(dump(model), encoding="utf-8")
    return out
