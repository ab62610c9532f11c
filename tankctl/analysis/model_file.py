"""Model files: an identified plant and the law model it implies, in one YAML file.

    name: rig-20261213
    description: identified by tankctl identify from runs/....mcap
    provenance: {...}               # the step, both fits, their errors
    plant: {model: fopdt, gain: 0.64, tau_s: 35.0, dead_time_s: 4.0}
    model: {a: 0.2786, b: 0.00714, c: 0.00457}
    chosen: sqrt-dead-zone          # from a staircase; absent (fopdt) in single-step files
    tank: {dead_zone_v: 0.8, inflow_per_s: 0.031, outflow_per_s: 0.072, dead_time_s: 7.2,
           full_scale_v: 5.0, rms_v: 0.0049}
    fopdt_rms_v: 0.48              # the whole-staircase FOPDT's error, beside the tank's
    fopdt_dead_zone_v: 0.0         # the FOPDT's dead zone (plant: K is the slope above it)
    ramp_v_per_s: 0.47             # the pump drive's ramp the staircase showed (0: none seen)
    ramp_dead_time_s: 6.1          # the chosen model's dead time with that ramp apart
    points: [{u0_v: 0, u1_v: 2, y0_v: 0, y1_v: 0.37, gain: 0.19, tau_s: 14, dead_time_s: 8.3,
              rms_v: 0.0057}, ...]  # one FOPDT per step of the staircase

``plant`` has exactly the keys of a profile's or rig file's ``plant:`` block
(the virtual tank loads it) and ``model`` those of a gain set's ``model:``
block (the laws load it), so either can be copied over verbatim, or the file
loaded with ``load_model`` (named files live in ``config/models/``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from tankctl.analysis.identify import Fit, Fopdt, taylor_reduction
from tankctl.config import (
    ActuatorSim,
    FopdtPlant,
    LawModel,
    TorricelliPlant,
    load_named,
    typedload,
)
from tankctl.core.units import F28, F63

_POS = {"gt": 0.0}
_NONNEG = {"ge": 0.0}


@dataclass(frozen=True)
class TankModel:
    """The √h tank with a pump dead zone fitted over a staircase
    (``tankctl.analysis.tankfit.SqrtTank``): dh/dt = a·f(u(t − L)) − b·√h."""

    dead_zone_v: float = field(default=0.0, metadata={"ge": 0.0, "lt": 100.0})
    inflow_per_s: float = field(default=1.0, metadata=_POS)
    outflow_per_s: float = field(default=1.0, metadata=_POS)
    dead_time_s: float = field(default=0.0, metadata={"ge": 0.0, "le": 300.0})
    full_scale_v: float = field(default=5.0, metadata={"gt": 0.0, "le": 100.0})
    rms_v: float = field(default=0.0, metadata=_NONNEG)
    ramp_v_per_s: float = field(default=0.0, metadata=_NONNEG)
    """The drive's ramp fitted with the tank (0: none seen; ``dead_time_s`` is then
    without it)."""

    def check(self) -> None:
        if self.dead_zone_v >= self.full_scale_v:
            raise ValueError("dead_zone_v must be below full_scale_v")

    def as_sim(self, step_v: float = 3.5) -> tuple[TorricelliPlant, ActuatorSim]:
        """The virtual tank's √h plant and pump drive (dead zone and ramp) that are
        this tank: ``torricelli_constants`` inverted, with k_pump = 1, so
        area = 1/a and k_valve = b/a, and the identified K, T, t_d of a ``step_v``
        step from empty (tankctl/hal/sim/plants.py) computed from them."""
        a, b = self.inflow_per_s, self.outflow_per_s
        h_inf = (a * step_v / b) ** 2
        c = 2.0 * h_inf / (a * step_v)  # 2·area·h∞/q
        g28, g63 = _fill_shape(F28), _fill_shape(F63)
        tau = 1.5 * c * (g63 - g28)
        plant = TorricelliPlant(
            identified_gain=h_inf / step_v,
            identified_tau_s=tau,
            identified_dead_time_s=self.dead_time_s + c * g63 - tau,
            step_v=step_v,
        )
        return plant, ActuatorSim(
            dead_zone_v=self.dead_zone_v,
            ramp_v_per_s=self.ramp_v_per_s,
            full_scale_v=self.full_scale_v,
        )


def _fill_shape(fraction: float) -> float:
    """As ``tankctl.hal.sim.plants._empty_fill_shape``: a √h tank's time from empty to
    ``fraction`` of h∞, in units of 2·area·h∞/q."""
    x = math.sqrt(fraction)
    return -x - math.log(1.0 - x)


@dataclass(frozen=True)
class OperatingPoint:
    """One step of a staircase and the FOPDT fitted to it (local K, T, t_d)."""

    u0_v: float
    u1_v: float
    y0_v: float
    y1_v: float
    gain: float
    tau_s: float = field(metadata=_POS)
    dead_time_s: float = field(metadata=_NONNEG)
    rms_v: float = field(default=0.0, metadata=_NONNEG)

    def check(self) -> None:
        if self.u0_v == self.u1_v:
            raise ValueError("u0_v and u1_v are equal: not a step")


@dataclass(frozen=True)
class ModelFile:
    name: str = ""
    description: str = ""
    provenance: dict[str, Any] = field(default_factory=dict)
    plant: FopdtPlant = field(default_factory=FopdtPlant)
    model: LawModel = field(default_factory=LawModel)
    chosen: Literal["fopdt", "sqrt-dead-zone"] = "fopdt"
    """Which model fitted the staircase best (``plant`` is always the FOPDT)."""
    tank: TankModel | None = None
    fopdt_rms_v: float | None = field(default=None, metadata=_NONNEG)
    fopdt_dead_zone_v: float = field(default=0.0, metadata={"ge": 0.0, "lt": 100.0})
    """The whole-staircase FOPDT's pump dead zone: with it chosen, ``plant``'s K is the
    slope of the level in the output above it, y∞ = K·(u − u_dz)."""
    ramp_v_per_s: float = field(default=0.0, metadata=_NONNEG)
    """The pump drive's ramp the chosen model was fitted with (0: none seen). ``plant``'s
    dead time holds its delay (the laws' linear model); simulated with the ramp, the
    model's dead time is ``ramp_dead_time_s``."""
    ramp_dead_time_s: float = field(default=0.0, metadata={"ge": 0.0, "le": 300.0})
    points: tuple[OperatingPoint, ...] = ()

    @property
    def reference_offset_v(self) -> float:
        """u₀ of the affine reference model y = K·(u − u₀) at ``plant``'s operating
        point: the line through the middle step's two steady points (its local K), so
        the feedforward carries the dead zone and the √h curvature there; 0 for an
        FOPDT chosen over the whole staircase, its dead zone (0: a line through the
        origin)."""
        if self.chosen == "fopdt":
            return _rounded(self.fopdt_dead_zone_v)
        if not self.points:
            return 0.0
        p = self.points[len(self.points) // 2]
        if p.gain <= 0.0:
            return 0.0
        return _rounded(min(max(p.u1_v - p.y1_v / p.gain, -5.0), 5.0))

    def check(self) -> None:
        if self.chosen == "sqrt-dead-zone" and self.tank is None:
            raise ValueError("chosen: sqrt-dead-zone needs a tank: block")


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


def staircase_model_file(fit: Any, *, name: str, description: str, log: str) -> ModelFile:
    """The model file of a staircase (``tankctl.analysis.staircase.StaircaseFit``):
    the √h tank, the choice, the drive's ramp and the per-point table. ``plant`` and
    ``model`` are the whole-staircase FOPDT when it is chosen; with the √h tank chosen
    (no one FOPDT fits) they are the middle operating point's FOPDT, the law's local
    model there."""
    from tankctl.analysis.tankfit import ramp_v_per_s

    if fit.chosen == "fopdt":  # the slope in the output above the dead zone
        fs, dz = fit.full_scale_v, fit.fopdt_dead_zone_v
        k = Fopdt(fit.fopdt.gain * fs / (fs - dz), fit.fopdt.tau_s, fit.fopdt.dead_time_s)
    else:
        k = fit.points[len(fit.points) // 2].model
    law = taylor_reduction(k)
    t = fit.tank
    r = _rounded
    return ModelFile(
        name=name,
        description=description,
        provenance={
            "method": "staircase: least squares over every step",
            "plant": "the whole staircase"
            if fit.chosen == "fopdt"
            else f"operating point {len(fit.points) // 2 + 1} of {len(fit.points)}",
            "reduction": "e^-Ls ~ 1/(1+Ls): A = (T+L)/(T·L), B = 1/(T·L), C = K/(T·L)",
            "log": log,
        },
        plant=FopdtPlant(gain=r(k.gain), tau_s=r(k.tau_s), dead_time_s=r(k.dead_time_s)),
        model=LawModel(a=r(law.a), b=r(law.b), c=r(law.c)),
        chosen=fit.chosen,
        tank=TankModel(
            dead_zone_v=r(t.dead_zone_v),
            inflow_per_s=r(t.inflow_per_s),
            outflow_per_s=r(t.outflow_per_s),
            dead_time_s=r(t.dead_time_s),
            full_scale_v=r(t.full_scale_v),
            rms_v=r(fit.tank_rms_v),
            ramp_v_per_s=r(ramp_v_per_s(t.ramp_s_per_v)),
        ),
        fopdt_rms_v=r(fit.fopdt_rms_v),
        fopdt_dead_zone_v=r(fit.fopdt_dead_zone_v),
        ramp_v_per_s=r(fit.ramp_v_per_s),
        ramp_dead_time_s=r(fit.ramp_dead_time_s) if fit.ramp_v_per_s > 0.0 else 0.0,
        points=tuple(
            OperatingPoint(
                u0_v=r(p.u0_v),
                u1_v=r(p.u1_v),
                y0_v=r(p.y0_v),
                y1_v=r(p.y1_v),
                gain=r(p.model.gain),
                tau_s=r(p.model.tau_s),
                dead_time_s=r(p.model.dead_time_s),
                rms_v=r(p.rms_v),
            )
            for p in fit.points
        ),
    )


def dump(model: ModelFile) -> str:
    import yaml

    doc = typedload.to_plain(model)
    doc["plant"].pop("initial_level_pct", None)  # a property of a run, not of the plant
    if model.tank is None and not model.points:  # a single step: the old form exactly
        for key in (
            "chosen",
            "tank",
            "fopdt_rms_v",
            "fopdt_dead_zone_v",
            "ramp_v_per_s",
            "ramp_dead_time_s",
            "points",
        ):
            doc.pop(key, None)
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
