"""Commissioning a rig from its identified model: ``tankctl tune --plants MODEL.yaml``
(a search around the model and its uncertainty) and ``tankctl tune --from-model``
(gains by formula, no search). The formulas are in ``tankctl.analysis.model_gains``."""

from __future__ import annotations

import argparse
import dataclasses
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
    actuators: tuple[Any, ...] | None = None
    """One pump drive (``ActuatorSim``) per plant tuned on, when the model file has a
    dead zone, a √h tank or a ramp; None: the rig's drive for every plant."""
    model: Any = None
    """The model file (``ModelFile``)."""
    spec_plant: int | None = None
    """Index of the plant the model file's chosen model is (the √h tank or the FOPDT
    itself), on which a staircase's per-step limits are judged."""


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
    mf = model_file_of(models[0])
    out: list[tuple[str, Plant, float]] = []
    for name, plant, weight in weighted:
        if (
            name == models[0]
            and isinstance(plant, FopdtPlant)
            and mf is not None
            and mf.chosen == "fopdt"
            and mf.ramp_v_per_s
        ):
            # Simulated behind the identified ramp: the dead time without it.
            plant = dataclasses.replace(plant, dead_time_s=mf.ramp_dead_time_s)
        if name == models[0] and spread is not None:
            assert isinstance(plant, FopdtPlant)
            around = uncertain_plants(name, plant, spread)
            out += [(n, p, weight * (MODEL_WEIGHT if n == name else 1.0)) for n, p in around]
        else:
            out.append((name, plant, weight))
    actuators: tuple[Any, ...] | None = None
    drive = model_drive(args, mf)  # reads the rig file: once
    names = [n for n, _, _ in out]
    spec_plant = names.index(models[0]) if models[0] in names else None
    if mf is not None and mf.reference_offset_v > 0.0:
        # The model is the line y = K·(u − u₀) (a dead zone, or the √h curvature at the
        # middle step): the FOPDT and its corners are simulated behind a dead zone at u₀,
        # their gain that of the dead-zoned output, so the reference model's offset is
        # theirs too.
        out, actuators = _behind_offset(out, models[0], mf, drive)
    elif mf is not None and mf.ramp_v_per_s:
        actuators = tuple(drive for _ in out)
    if mf is not None and mf.chosen == "sqrt-dead-zone" and mf.tank is not None:
        # The chosen model itself beside the local FOPDT and its corners, with its drive:
        # its dead zone, and the ramp it was fitted with (else the --rig's).
        tank, tank_drive = mf.tank.as_sim()
        tank_drive = dataclasses.replace(
            tank_drive, ramp_v_per_s=getattr(drive, "ramp_v_per_s", 0.0)
        )
        drives = actuators or tuple(drive for _ in out)
        actuators = (*drives, tank_drive)
        out.append((f"{models[0]} sqrt(h) tank", tank, MODEL_WEIGHT))
        spec_plant = len(out) - 1
    out_name = Path(args.output).stem if getattr(args, "output", None) else "tuned-model"
    base = formula_gains(models[0], args.gains, out_name)
    return out, Around(
        base=base,
        source=models[0],
        uncertainty="none" if spread is None else spread.describe(),
        start=f"tankctl tune --from-model {models[0]}"
        + (f" --gains {args.gains}" if args.gains else ""),
        actuators=actuators,
        model=mf,
        spec_plant=spec_plant,
    )


def model_drive(args: argparse.Namespace, mf: Any) -> Any:
    """The pump drive to simulate a model file's rig with: the ``--rig``'s (a sim rig's
    ``hardware.actuator``), its ramp the one the staircase showed where it showed one
    (the rig file is a rehearsal; the model is the rig's own)."""
    from tankctl.config import SimHardware, load_rig

    rig, _ = load_rig(getattr(args, "rig", None) or "sim")
    if not isinstance(rig.hardware, SimHardware):
        return None
    drive = rig.hardware.actuator
    ramp = getattr(mf, "ramp_v_per_s", 0.0) if mf is not None else 0.0
    return dataclasses.replace(drive, ramp_v_per_s=ramp) if ramp else drive


def ramp_of(args: argparse.Namespace, mf: Any) -> float:
    """The ramp (V/s) a model file's rig is judged with: as ``model_drive``'s."""
    return float(getattr(model_drive(args, mf), "ramp_v_per_s", 0.0))


def _behind_offset(
    plants: list[tuple[str, Plant, float]], model: str, mf: Any, rig_drive: Any
) -> tuple[list[tuple[str, Plant, float]], tuple[Any, ...]]:
    """The model's FOPDT plants (``model`` and its corners) behind a dead zone at the
    model file's offset u₀; the other plants as given, with the rig's drive."""
    from tankctl.config import ActuatorSim

    full = mf.tank.full_scale_v if mf.tank is not None else 5.0
    u0 = mf.reference_offset_v
    zoned = ActuatorSim(
        dead_zone_v=u0,
        ramp_v_per_s=getattr(rig_drive, "ramp_v_per_s", 0.0),
        full_scale_v=full,
    )
    out, drives = [], []
    for name, plant, weight in plants:
        if name.startswith(model) and isinstance(plant, FopdtPlant):
            plant = dataclasses.replace(plant, gain=plant.gain * (full - u0) / full)
            drives.append(zoned)
        else:
            drives.append(rig_drive)
        out.append((name, plant, weight))
    return out, tuple(drives)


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
    check_on_staircase(args, gains)
    print(f"wrote {out_path} (tankctl run --controller LAW --gains {out_path})")
    return 0


def check_on_staircase(args: argparse.Namespace, gains: GainSet, law: str = "ntsmc") -> Any:
    """With a staircase model file: simulate ``law`` of ``gains`` on the model's own plant
    (the √h tank, or the FOPDT behind its dead zone) over the staircase through its
    operating points and print each step against the specification (``batch.stairs``).
    The rows, or None for a model file without a per-point table."""
    from tankctl.batch.plantset import model_file_of, parse_weighted_plants
    from tankctl.batch.stairs import print_spec, staircase_profile
    from tankctl.batch.tune import Study
    from tankctl.config import SimHardware, load_rig

    mf = model_file_of(args.from_model)
    if mf is None or not mf.points or getattr(gains, law, None) is None:
        return None
    plain = argparse.Namespace(**{**vars(args), "uncertainty": "none", "output": None})
    weighted, around = around_models(parse_weighted_plants(args.from_model), plain)
    if around is None or around.spec_plant is None:
        return None
    i = around.spec_plant
    rig, _ = load_rig(getattr(args, "rig", None) or "sim")
    if not isinstance(rig.hardware, SimHardware):
        return None
    profile, limits = staircase_profile(mf, None, ramp_of(args, mf))
    name, plant, _ = weighted[i]
    drive = None if around.actuators is None else [around.actuators[i]]
    study = Study(law, gains, [(name, plant)], [1], rig, profile, getattr(args, "period", 0.1),
                  actuators=drive, spec=limits, spec_plants=(0,))  # fmt: skip
    _, metrics = study.evaluate([gains])
    return print_spec(limits, metrics, (0, 0), name, f"{law} from the formula")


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
