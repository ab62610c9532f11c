"""Commissioning a rig from its identified model: ``tankctl tune --plants MODEL.yaml``
(a search around the model and its uncertainty) and ``tankctl tune --from-model``
(gains by formula, no search). The formulas are in ``tankctl.analysis.model_gains``."""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tankctl.config import FopdtPlant, GainSet, Plant
from tankctl.core.errors import UsageError

MODEL_POPSIZE = 20
"""CMA-ES population around a model: the batch's cost per generation is mostly its fixed
per-cycle overhead, so 30 generations of 20 finish the default budget of 600 in about
half the time of 60 generations of 10."""


MODEL_WEIGHT = 4.0
"""Weight of the identified model itself against each corner of its uncertainty: the
rig is most likely where its step test put it, so it counts as much as its four
corners together (the corners still bound what the search may trade away)."""
MODEL_SIGMA = 0.05
"""CMA-ES step around a model (normalised log space; tune's default: ``tune.SIGMA0``): the
formula path's gains are already close, a wide first step throws the search into the
corners' slow, safe region and it never comes back within the budget."""


@dataclass(frozen=True)
class Around:
    """A tuning around one model file."""

    base: GainSet
    """The formula path's gain set for the model: the start point and the other laws."""
    source: str
    uncertainty: str
    start: str
    popsize: int = MODEL_POPSIZE
    sigma: float = MODEL_SIGMA


def _fopdt(plant: FopdtPlant) -> Any:
    from tankctl.analysis.identify import Fopdt

    return Fopdt(plant.gain, plant.tau_s, plant.dead_time_s)


def default_gains_name() -> str:
    from tankctl.config import load_run_config

    return load_run_config(None)[0].gains


def formula_gains(model_path: str, gains: str | None, name: str) -> GainSet:
    """The formula path's gain set for a model file, from ``gains`` (default: the run
    config's default set)."""
    from tankctl.analysis.model_gains import from_model
    from tankctl.batch.plantset import model_file_of
    from tankctl.config import load_gains

    model = model_file_of(model_path)
    if model is None:
        raise UsageError(f"{model_path}: not a model file (no plant: and model: blocks)")
    assert isinstance(model.plant, FopdtPlant)  # model_file_of checks it
    base, _ = load_gains(gains or default_gains_name())
    try:
        return from_model(
            base,
            _fopdt(model.plant),
            name=name,
            source=model_path,
            law_model=model.model,
            reference_offset_v=model.reference_offset_v,
        )
    except ValueError as exc:
        raise UsageError(f"{model_path}: {exc}") from None


def around_models(
    weighted: list[tuple[str, Plant, float]], args: argparse.Namespace
) -> tuple[list[tuple[str, Plant, float]], Around | None]:
    """Plants to tune on: a model file's plant and the corners of its uncertainty
    (``--uncertainty``, default the paper's), the others as given."""
    from tankctl.batch.plantset import (
        PAPER_UNCERTAINTY,
        model_file_of,
        parse_uncertainty,
        uncertain_plants,
    )

    models = [n for n, _, _ in weighted if n.endswith((".yaml", ".yml")) and model_file_of(n)]
    if not models:
        if args.uncertainty:
            raise UsageError("--uncertainty: only with a model file in --plants")
        return weighted, None
    if len(models) > 1:
        raise UsageError(f"--plants: one model file at a time (got {', '.join(models)})")
    spread = parse_uncertainty(args.uncertainty) if args.uncertainty else PAPER_UNCERTAINTY
    out: list[tuple[str, Plant, float]] = []
    for name, plant, weight in weighted:
        if name == models[0] and spread is not None:
            assert isinstance(plant, FopdtPlant)
            around = uncertain_plants(name, plant, spread)
            out += [(n, p, weight * (MODEL_WEIGHT if n == name else 1.0)) for n, p in around]
        else:
            out.append((name, plant, weight))
    out_name = Path(args.output).stem if getattr(args, "output", None) else "tuned-model"
    base = formula_gains(models[0], args.gains, out_name)
    return out, Around(
        base=base,
        source=models[0],
        uncertainty="none" if spread is None else spread.describe(),
        start=f"tankctl tune --from-model {models[0]}"
        + (f" --gains {args.gains}" if args.gains else ""),
    )


def main_from_model(args: argparse.Namespace) -> int:
    """``tankctl tune --from-model MODEL.yaml [-o PATH]``."""
    from tankctl.batch import gainfile
    from tankctl.config import LAWS, read_yaml, typedload

    out_path = Path(args.output) if args.output else None
    if out_path is not None and out_path.exists() and not args.force:
        raise UsageError(f"-o {out_path}: file exists (add --force to replace it)")
    if args.uncertainty:
        raise UsageError("--uncertainty: the formula path does no search (tune --plants MODEL)")
    name = out_path.stem if out_path else Path(args.from_model).stem + "-formula"
    gains = formula_gains(args.from_model, args.gains, name)
    if args.description:
        import dataclasses

        gains = dataclasses.replace(gains, description=args.description)
    for law in LAWS:
        rec = gains.provenance.get(law)
        if isinstance(rec, dict):
            rec["date_utc"] = gainfile.now_utc()
            rec["tankctl"] = gainfile.__version__
            rec["git_commit"] = gainfile.git_commit()
    text = gainfile.render(gains, gainfile.header(gains))
    if out_path is None:
        print(text)
        return 0
    gainfile.write(out_path, text)
    typedload.load(GainSet, read_yaml(out_path), file=str(out_path))  # it must load back
    _print_gains(gains)
    print(f"wrote {out_path} (tankctl run --controller LAW --gains {out_path})")
    return 0


def _print_gains(gains: GainSet) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"gains from the model ({gains.description})")
    table.add_column("law")
    table.add_column("parameters")
    table.add_column("how")
    m = gains.model
    table.add_row("model", f"A {m.a:.4g}, B {m.b:.4g}, C {m.c:.4g}", "e^-Ls ≈ 1/(1+Ls)")
    from tankctl.config import LAWS

    for law in LAWS:
        section = getattr(gains, law)
        if section is None:
            continue
        values = ", ".join(
            f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
            for k, v in vars(section).items()
            if v is not None
        )
        rec = gains.provenance.get(law, {})
        table.add_row(law, values, str(rec.get("method", "")) if isinstance(rec, dict) else "")
    Console().print(table)
