"""``tankctl check``: open a rig, read the level, optional output test and calibration,
the heartbeat relay (``--heartbeat``, ``tankctl.runtime.relaycheck``).

Every path ends with the pump at 0 V and the rig closed: normal end, a failed
read, Ctrl-C, SIGTERM. The output test needs a confirmation (``yes`` on stdin,
or ``--yes``) before the rig is even opened.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from typing import TYPE_CHECKING, Any

from tankctl.core.errors import EXIT_FAULT, EXIT_INTERRUPTED, EXIT_OK, UsageError
from tankctl.core.units import s_to_ns  # no imports of its own: --help stays fast

if TYPE_CHECKING:
    from pathlib import Path

    from tankctl.config import RigConfig
    from tankctl.hal import Rig
    from tankctl.runtime.clock import Clock
    from tankctl.runtime.rigcheck import ReadStats


def register(sub: Any) -> None:
    p = sub.add_parser(
        "check",
        help="open the rig, read the level, output test, calibration",
        description="Open the rig (0 V), read the level N times (mean, noise, NE43 status, "
        "range), leave the pump at 0 V. Optionally hold a small pump voltage for a few "
        "seconds (--output-test), or calibrate the scaling from two points (--calibrate).",
        epilog="Exit codes: 0 signal OK, 1 sensor fault or read error, 2 usage, config, "
        "missing driver or device, 130 interrupted. The pump ends at 0 V on every path.",
    )
    p.add_argument("--rig", metavar="NAME|PATH", help="rig file (default: sim, or $TANKCTL_RIG)")
    p.add_argument("--reads", type=int, default=50, metavar="N", help="reads (default 50)")
    p.add_argument(
        "--interval", type=float, default=0.02, metavar="S", help="between reads (default 0.02)"
    )
    p.add_argument(
        "--output-test",
        type=float,
        metavar="V",
        help="hold the pump at V volts (at most 2.5) for --hold seconds, showing the level",
    )
    p.add_argument(
        "--hold", type=float, default=5.0, metavar="S", help="output test length (default 5)"
    )
    p.add_argument(
        "--heartbeat",
        action="store_true",
        help="test the watchdog relay: toggle the heartbeat line (K1 must pick up), then "
        "stop (K1 must drop within its timeout); read back or confirmed by the operator",
    )
    p.add_argument("--yes", action="store_true", help="do not ask for confirmations (scripts)")
    p.add_argument(
        "--calibrate",
        action="store_true",
        help="two-point calibration (empty tank, then a known level); rewrites the rig "
        "file's scaling block",
    )
    p.add_argument(
        "--known-level", type=float, metavar="PCT", help="the known level for --calibrate, %%"
    )
    p.add_argument(
        "--empty-v", type=float, metavar="V", help="AI volts measured empty (skip measuring)"
    )
    p.add_argument(
        "--known-v", type=float, metavar="V", help="AI volts measured at the known level"
    )
    p.set_defaults(handler=main)


def _check_flags(args: argparse.Namespace, rig: RigConfig) -> None:
    from tankctl.runtime.rigcheck import MAX_TEST_V

    def finite(name: str, value: float | None) -> None:
        if value is not None and not math.isfinite(value):
            raise UsageError(f"{name}: expected a finite number, got {value}")

    for name in ("--interval", "--output-test", "--hold", "--known-level", "--empty-v"):
        finite(name, getattr(args, name[2:].replace("-", "_")))
    finite("--known-v", args.known_v)
    if not 1 <= args.reads <= 100_000:
        raise UsageError(f"--reads: expected 1..100000, got {args.reads}")
    if not 0 < args.interval <= 10:
        raise UsageError(f"--interval: expected 0 < S <= 10, got {args.interval:g}")
    if args.output_test is not None:
        limit = min(MAX_TEST_V, rig.output.u_max_v)
        if not 0 < args.output_test <= limit:
            raise UsageError(
                f"--output-test: expected 0 < V <= {limit:g}, got {args.output_test:g}"
            )
        if not 0 < args.hold <= 60:
            raise UsageError(f"--hold: expected 0 < S <= 60, got {args.hold:g}")
    points = (args.empty_v is not None, args.known_v is not None)
    if args.calibrate:
        if args.known_level is None or not 0 < args.known_level <= 100:
            raise UsageError("--calibrate needs --known-level PCT (0 < PCT <= 100)")
        if points[0] != points[1]:
            raise UsageError("--empty-v and --known-v go together")
    elif any(points) or args.known_level is not None:
        raise UsageError("--known-level, --empty-v and --known-v need --calibrate")
    if args.heartbeat:
        hb = rig.hardware.heartbeat
        if hb is None or getattr(hb, "mode", "") == "off":
            raise UsageError(
                f"--heartbeat: rig {rig.name!r} drives no heartbeat relay "
                "(hardware.heartbeat is missing or off)"
            )
        if args.yes and not getattr(hb, "readback_line", "sim"):
            raise UsageError(
                "--heartbeat --yes: without a readback_line only the operator can say whether "
                "K1 picked up and dropped; run it without --yes"
            )


def _confirm(question: str, assume_yes: bool) -> bool:
    if assume_yes:
        return True
    print(f"{question} [yes/N] ", end="", flush=True)
    answer = sys.stdin.readline()
    return answer.strip().lower() in ("y", "yes")


def _make_rig(rig: RigConfig, interval_s: float) -> tuple[Rig, Clock, str]:
    from tankctl.config import SimHardware
    from tankctl.runtime.clock import RealTimeClock, VirtualClock

    if isinstance(rig.hardware, SimHardware):
        from tankctl.hal.sim.rig import SimRig

        clock = VirtualClock()
        return SimRig(rig, interval_s, spend=clock.spend, clock=clock.now_ns), clock, ""
    from tankctl.hal.daqmx.driver import load_driver
    from tankctl.hal.daqmx.rig import DaqmxRig

    driver = load_driver()
    return DaqmxRig(rig, driver), RealTimeClock(), driver.version()


def _stats_lines(stats: ReadStats, rig: RigConfig) -> list[str]:
    s = rig.scaling
    return [
        f"  level: {stats.n} reads, {stats.status}",
        f"    AI mean {stats.ai_mean_v:.4f} V  noise {stats.ai_rms_noise_v * 1000:.2f} mV rms  "
        f"range {stats.ai_min_v:.4f} .. {stats.ai_max_v:.4f} V",
        f"    level {stats.level_mean_pct:.2f} %  (scaling gain {s.gain:g}, offset "
        f"{s.offset_v:g} V)  slowest read {stats.read_us_max:.0f} µs",
        f"    {stats.ne43_line()}",
    ] + ([f"    first read error: {stats.first_error}"] if stats.first_error else [])


def main(args: argparse.Namespace) -> int:
    from tankctl.config import load_rig

    rig_cfg, rig_path = load_rig(args.rig or os.environ.get("TANKCTL_RIG") or "sim")
    _check_flags(args, rig_cfg)
    if args.calibrate:
        from tankctl.config.files import is_package_data

        if is_package_data(rig_path):
            raise UsageError(
                f"--calibrate: {rig_path} is a file shipped inside the installed tankctl; "
                "make an editable lab folder first (tankctl init lab && cd lab), then calibrate"
            )
    if args.calibrate and args.empty_v is not None:
        return _write_calibration(args, rig_cfg, rig_path, args.empty_v, args.known_v)
    if args.output_test is not None and not _confirm(
        f"Drive the pump of rig {rig_cfg.name!r} at {args.output_test:.3f} V for {args.hold:g} s?",
        args.yes,
    ):
        raise UsageError("--output-test not confirmed: nothing was opened or driven")
    rig, clock, version = _make_rig(rig_cfg, args.interval)
    return _session(args, rig_cfg, rig_path, rig, clock, version)


def _session(
    args: argparse.Namespace,
    rig_cfg: RigConfig,
    rig_path: Path,
    rig: Rig,
    clock: Clock,
    version: str,
) -> int:
    from tankctl.runtime.rigcheck import measure, output_test

    print(f"tankctl check: rig {rig_cfg.name} ({rig_path})", flush=True)
    restore = _sigterm_as_interrupt()
    code = EXIT_OK
    try:
        rig.open()
        print(f"  {rig.description}: opened, output 0 V", flush=True)
        _print_hardware(rig, version)
        stats = measure(rig, clock, args.reads, args.interval)
        for line in _stats_lines(stats, rig_cfg):
            print(line, flush=True)
        code = EXIT_OK if stats.status == "OK" else EXIT_FAULT
        t_ns = args.reads * s_to_ns(args.interval)
        if args.heartbeat:
            code = max(code, _check_heartbeat(args, rig, clock))
        if args.output_test is not None:
            print(
                f"  output test: {args.output_test:.3f} V for {args.hold:g} s "
                "(Ctrl-C ends it at 0 V)",
                flush=True,
            )
            output_test(
                rig,
                clock,
                args.output_test,
                args.hold,
                lambda line: print(line, flush=True),
                start_ns=t_ns,
            )
            print("  output test done: output 0 V", flush=True)
        if args.calibrate:
            code = _calibrate_interactive(args, rig_cfg, rig_path, rig, clock, t_ns)
    except KeyboardInterrupt:
        code = EXIT_INTERRUPTED
        print("  interrupted", flush=True)
    finally:
        try:
            rig.safe()
            rig.close()
            print("  output 0 V, rig closed", flush=True)
        finally:
            restore()
    return code


def _check_heartbeat(args: argparse.Namespace, rig: Rig, clock: Clock) -> int:
    from tankctl.config import load_run_config
    from tankctl.hal.relay import relay_of
    from tankctl.runtime.relaycheck import check_relay

    relay = relay_of(rig)
    if relay is None:  # mode auto and the line did not open (the banner said why)
        print("  heartbeat: FAILED: the heartbeat line is not available", flush=True)
        return EXIT_FAULT
    period_s = load_run_config(None)[0].period_s  # the run's period: the edges K1 will get
    result = check_relay(
        relay,
        clock,
        period_s,
        lambda question: _confirm(question, False),
        lambda line: print(line, flush=True),
    )
    print(f"  {result.line}" if result.ok else f"  FAILED: {result.line}", flush=True)
    return EXIT_OK if result.ok else EXIT_FAULT


def _print_hardware(rig: Rig, version: str) -> None:
    from tankctl.hal.daqmx.rig import DaqmxRig

    if not isinstance(rig, DaqmxRig):
        return
    hw = rig.hw
    print(
        f"  NI-DAQmx {version} · AI {hw.ai_physical} {hw.terminal} "
        f"{hw.ai_min_v:g}..{hw.ai_max_v:g} V · AO {hw.ao_physical} "
        f"{hw.ao_min_v:g}..{hw.ao_max_v:g} V",
        flush=True,
    )
    print(f"  watchdog: {rig.watchdog_note}", flush=True)


def _sigterm_as_interrupt() -> Any:
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return lambda: None

    def on_term(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, on_term)
    return lambda: signal.signal(signal.SIGTERM, old)


def _calibrate_interactive(
    args: argparse.Namespace,
    rig_cfg: RigConfig,
    rig_path: Path,
    rig: Rig,
    clock: Clock,
    t_ns: int,
) -> int:
    from tankctl.runtime.rigcheck import measure

    points = []
    steps = (
        "empty the tank (pump off, drain valve open until it stops)",
        f"bring the tank to the known level {args.known_level:g} % and hold it there",
    )
    for i, what in enumerate(steps, 1):
        print(f"  calibration {i}/2: {what}, then press Enter: ", end="", flush=True)
        if not sys.stdin.readline():
            raise UsageError("--calibrate: no answer on stdin (give --empty-v and --known-v)")
        stats = measure(rig, clock, args.reads, args.interval, start_ns=t_ns)
        t_ns += args.reads * s_to_ns(args.interval)
        if stats.status != "OK":
            raise UsageError(f"--calibrate: point {i} is not a good signal ({stats.ne43_line()})")
        print(
            f"    AI mean {stats.ai_mean_v:.4f} V  noise {stats.ai_rms_noise_v * 1000:.2f} mV rms",
            flush=True,
        )
        points.append(stats.ai_mean_v)
    rig.safe()
    return _write_calibration(args, rig_cfg, rig_path, points[0], points[1])


def _write_calibration(
    args: argparse.Namespace,
    rig_cfg: RigConfig,
    rig_path: Path,
    empty_v: float,
    known_v: float,
) -> int:
    from tankctl.config.rigfile import write_scaling
    from tankctl.hal.scaling import two_point

    try:
        new = two_point(empty_v, known_v, args.known_level)
    except ValueError as exc:
        raise UsageError(f"--calibrate: {exc}") from None
    if not (0.5 <= new.gain <= 2.0 and abs(new.offset_v) <= 0.5):
        raise UsageError(
            f"--calibrate: gain {new.gain:.4g}, offset {new.offset_v:.4g} V is far from the "
            "nominal I/V (gain 1, offset 0): check the two points; the file was not changed"
        )
    old = rig_cfg.scaling
    print(
        f"  calibration: empty {empty_v:.4f} V, {args.known_level:g} % at {known_v:.4f} V -> "
        f"gain {old.gain:g} -> {new.gain:.6g}, offset {old.offset_v:g} -> {new.offset_v:.4f} V",
        flush=True,
    )
    if not _confirm(f"  Write it to {rig_path}?", args.yes):
        print("  not written", flush=True)
        return EXIT_OK
    written = write_scaling(rig_path, rig_cfg, new)
    print(
        f"  {rig_path}: scaling set to gain {written.gain:g}, offset {written.offset_v:g} V "
        f"(previous file kept as {rig_path.name}.bak)",
        flush=True,
    )
    return EXIT_OK
