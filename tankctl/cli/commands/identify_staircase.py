"""``tankctl identify --run`` (the staircase) and ``identify LOG --staircase``: the
per-point FOPDT table, the whole-staircase FOPDT and √h tank side by side, the choice."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any


def _levels(text: str | None) -> tuple[float, ...] | None:
    from tankctl.core.errors import UsageError

    if not text:
        return None
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise UsageError(f"--levels {text}: expected volts separated by commas") from None


def _run(args: argparse.Namespace) -> tuple[str, float] | int:
    """Run the staircase; (log path, the dead zone's full scale) or an exit code."""
    from tankctl.config import SimHardware, load_rig
    from tankctl.core.errors import EXIT_FAULT
    from tankctl.runtime.staircase import Staircase, check_staircase, default_outputs, run_staircase

    rig_cfg, _ = load_rig(args.rig or "sim")
    out = rig_cfg.output
    stairs = Staircase(
        outputs_v=_levels(args.levels) or default_outputs(out.u_min_v, out.u_max_v),
        min_hold_s=args.min_hold,
        max_hold_s=args.max_hold,
    )
    check_staircase(stairs, out.u_min_v, out.u_max_v)
    say = sys.stderr if args.json else sys.stdout
    steps = " → ".join(f"{u:g}" for u in stairs.outputs_v)
    print(
        f"staircase: 0 → {steps} V in MANUAL, each step held {stairs.min_hold_s:g}-"
        f"{stairs.max_hold_s:g} s (until the level settles): at most "
        f"{stairs.max_duration_s:g} s",
        file=say,
        flush=True,
    )
    log_path, result, settled = run_staircase(
        rig=args.rig, profile=args.profile, stairs=stairs, log=args.log_out, seed=args.seed
    )
    if result.trips or result.reason != "stopped by identify":
        print(f"staircase ended: {result.reason} (log {log_path})")
        return max(result.exit_code, EXIT_FAULT)
    late = [i + 1 for i, ok in enumerate(settled) if not ok]
    note = f"; steps {late} not settled within {stairs.max_hold_s:g} s" if late else ""
    print(f"staircase done: {len(settled)} steps, log {log_path}{note}", file=say)
    hw = rig_cfg.hardware
    full = hw.actuator.full_scale_v if isinstance(hw, SimHardware) else out.u_max_v
    return str(log_path), full


def staircase_main(args: argparse.Namespace) -> int:
    from tankctl.analysis.model_file import staircase_model_file, write_model
    from tankctl.analysis.staircase import fit_staircase
    from tankctl.core.errors import TankctlError
    from tankctl.log.read import exit_code, read_log
    from tankctl.runtime.steptest import output_steps

    if args.run:
        ran = _run(args)
        if isinstance(ran, int):
            return ran
        source, full_scale_v = ran
    else:
        source, full_scale_v = args.log, 5.0
    data = read_log(Path(source), "identify")
    try:
        fit = fit_staircase(data.samples, output_steps(data.samples), full_scale_v)
    except ValueError as exc:
        raise TankctlError(f"{source}: cannot fit a staircase: {exc}") from None
    written = []
    if args.output:
        mf = staircase_model_file(
            fit,
            name=Path(args.output).stem,
            description=f"identified by tankctl identify (staircase) from {Path(source).name}",
            log=source,
        )
        write_model(mf, args.output)
        written.append(f"model written: {args.output}")
    if args.plot:
        written.append(_plot(fit, source, args.plot))
    print(render_json(fit, source) if args.json else render_text(fit, written))
    return exit_code(0, data)


def _plot(fit: Any, source: str, path: str) -> str:
    from tankctl.analysis.identify import step_response
    from tankctl.analysis.plot import StaircasePoint, plot_staircase
    from tankctl.analysis.tankfit import simulate_fopdt, simulate_sqrt

    tr, k, t = fit.trace, fit.fopdt, fit.tank
    dead, ramp_s = fit.fopdt_dead_ramp
    models = [
        (f"FOPDT over the staircase: u_dz={fit.fopdt_dead_zone_v:.2f} V K={k.gain:.3f} "
         f"T={k.tau_s:.1f} s t_d={dead:.2f} s{_ramp_label(ramp_s)} "
         f"(RMS {fit.fopdt_rms_v * 1000:.1f} mV)",
         simulate_fopdt(tr, k.gain, k.tau_s, dead, fit.fopdt_dead_zone_v,
                        fit.full_scale_v, ramp_s)),
        (f"√h + dead zone: u_dz={t.dead_zone_v:.2f} V k_p/A={t.inflow_per_s:.4f} "
         f"k_v/A={t.outflow_per_s:.4f} t_d={t.dead_time_s:.1f} s{_ramp_label(t.ramp_s_per_v)} "
         f"(RMS {fit.tank_rms_v * 1000:.1f} mV)",
         simulate_sqrt(tr, t)),
    ]  # fmt: skip
    points = []
    for p in fit.points:
        seg = tr.t_s[(tr.t_s >= p.t_step_s) & (tr.t_s <= p.t_end_s)]
        if seg.size < 2:
            continue
        m = p.model
        label = f"K {m.gain:.2f}, T {m.tau_s:.0f} s, t_d {m.dead_time_s:.1f} s"
        points.append(
            StaircasePoint(seg, step_response(seg, m, p.u1_v - p.u0_v, p.y0_v, p.t_step_s), label)
        )
    title = f"{Path(source).name}: open-loop staircase and its fits, chosen {fit.chosen}"
    plot_staircase(tr.t_s, tr.level_v, tr.u_v, models, points, path, title=title)
    return f"plot written: {path}"


def _ramp_label(ramp_s_per_v: float) -> str:
    from tankctl.analysis.tankfit import ramp_v_per_s

    return f" ramp={ramp_v_per_s(ramp_s_per_v):.2f} V/s" if ramp_s_per_v > 0.0 else ""


def render_text(fit: Any, written: list[str]) -> str:
    from tankctl.analysis.staircase import PARSIMONY
    from tankctl.core.units import PCT_PER_V

    lines = [
        "operating points (least-squares FOPDT per step):",
        f"  {'u0→u1 (V)':>13} {'level→ (%)':>13} {'K (V/V)':>8} {'T (s)':>7} "
        f"{'t_d (s)':>7} {'RMS (V)':>8}",
    ]
    for p in fit.points:
        m, y0, y1 = p.model, PCT_PER_V * p.y0_v, PCT_PER_V * p.y1_v
        lines.append(
            f"  {p.u0_v:5.2f} → {p.u1_v:5.2f} {y0:5.1f} → {y1:5.1f} "
            f"{m.gain:8.4f} {m.tau_s:7.2f} {m.dead_time_s:7.2f} {p.rms_v:8.5f}"
        )
    k, t = fit.fopdt, fit.tank
    dead, ramp_s = fit.fopdt_dead_ramp
    mark = {"fopdt": "", "sqrt-dead-zone": ""}
    mark[fit.chosen] = "  ← chosen"
    lines += [
        "whole staircase (RMS of the simulated vs measured level):",
        f"  FOPDT           u_dz = {fit.fopdt_dead_zone_v:.3f} V, K = {k.gain:.4f}, "
        f"T = {k.tau_s:.2f} s, t_d = {dead:.2f} s{_ramp_label(ramp_s)}"
        f"{'':3} RMS {fit.fopdt_rms_v:.5f} V{mark['fopdt']}",
        f"  √h + dead zone  u_dz = {t.dead_zone_v:.3f} V, k_p/A = {t.inflow_per_s:.5f}, "
        f"k_v/A = {t.outflow_per_s:.5f}, t_d = {t.dead_time_s:.2f} s{_ramp_label(t.ramp_s_per_v)}"
        f"  RMS {fit.tank_rms_v:.5f} V{mark['sqrt-dead-zone']}",
        f"  chosen: {fit.chosen} (the √h tank only below {PARSIMONY:.0%} of the FOPDT's RMS)",
    ]
    if fit.ramp_v_per_s > 0.0:
        lines.append(
            f"  VFD ramp: {fit.ramp_v_per_s:.2f} V/s (fitted with the chosen model; its t_d "
            f"{fit.ramp_dead_time_s:.2f} s is without the ramp)"
        )
    else:
        lines.append("  VFD ramp: none seen (any ramp is in t_d)")
    if fit.chosen == "fopdt" and fit.fopdt_ramp is not None:
        lines.append(
            f"  plant: (the laws' linear model) t_d = {k.dead_time_s:.2f} s, the ramp's delay in it"
        )
    return "\n".join([*lines, *written])


def render_json(fit: Any, source: str) -> str:
    from tankctl.analysis.tankfit import ramp_v_per_s

    def num(x: float) -> float | None:
        return x if math.isfinite(x) else None

    doc = {
        "source": source,
        "chosen": fit.chosen,
        "points": [
            {"u0_v": p.u0_v, "u1_v": p.u1_v, "y0_v": p.y0_v, "y1_v": p.y1_v,
             "gain": p.model.gain, "tau_s": p.model.tau_s,
             "dead_time_s": p.model.dead_time_s, "rms_v": num(p.rms_v)}
            for p in fit.points
        ],
        "fopdt": {"gain": fit.fopdt.gain, "tau_s": fit.fopdt.tau_s,
                  "dead_time_s": fit.fopdt.dead_time_s, "rms_v": fit.fopdt_rms_v,
                  "dead_zone_v": fit.fopdt_dead_zone_v,
                  "ramp_dead_time_s": None if fit.fopdt_ramp is None else fit.fopdt_ramp[0],
                  "ramp_v_per_s": ramp_v_per_s(fit.fopdt_dead_ramp[1])},
        "tank": {"dead_zone_v": fit.tank.dead_zone_v, "inflow_per_s": fit.tank.inflow_per_s,
                 "outflow_per_s": fit.tank.outflow_per_s,
                 "dead_time_s": fit.tank.dead_time_s, "rms_v": fit.tank_rms_v,
                 "ramp_v_per_s": ramp_v_per_s(fit.tank.ramp_s_per_v)},
        "ramp_v_per_s": fit.ramp_v_per_s,
    }  # fmt: skip
    return json.dumps(doc, indent=2)
