"""``tankctl bench`` / ``scripts/bench.py``: the performance figures of issue 7.

Timing figures are judged against a **bare baseline measured in the same run**:
a Python loop that only sleeps to the same absolute deadlines with the same
wake-up strategy (``tankctl.runtime.clock.RealTimeClock``). Host steal time
(``/proc/stat``) is recorded beside every timing phase. Lateness comes from the
loop's own per-sample log (the numbers ``/tank/stats`` summarises).
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from tankctl.core.units import s_to_ns  # no imports of its own: --help stays fast

TARGETS = {
    "rt100_misses": "0",
    "rt100_p99_ratio": "≤ 1.25×",
    "rt100_p999_ratio": "≤ 1.25×",
    "rt1k_missed_ratio": "≤ 1.5× (issue 17; issue 7: ≤ 2× and < 1 %)",
    "lockstep_10hz_s": "≤ 0.1 s",
    "lockstep_100hz_s": "≤ 0.5 s",
    "law_update_us": "≤ 2 µs",
    "publish_us": "≤ 5 µs",
    "help_ms": "≤ 100 ms",
    "first_cycle_ms": "≤ 400 ms",
}


# --- host -------------------------------------------------------------------------------------


def _cpu_times() -> list[int]:
    try:
        with open("/proc/stat") as f:
            return [int(x) for x in f.readline().split()[1:]]
    except OSError:
        return []


@dataclass
class Phase:
    name: str
    wall_s: float = 0.0
    steal_pct: float | None = None
    load_1min: float | None = None


@contextmanager
def phase(name: str, phases: list[Phase]) -> Iterator[Phase]:
    """Time a phase and record host steal (share of CPU time stolen by the hypervisor)."""
    before = _cpu_times()
    t0 = time.perf_counter()
    p = Phase(name)
    try:
        yield p
    finally:
        p.wall_s = time.perf_counter() - t0
        after = _cpu_times()
        if before and after and len(before) > 7:
            delta = [b - a for a, b in zip(before, after, strict=False)]
            total = sum(delta[:8])
            p.steal_pct = 100.0 * delta[7] / total if total else 0.0
        if hasattr(os, "getloadavg"):
            p.load_1min = os.getloadavg()[0]
        phases.append(p)


def machine() -> dict[str, Any]:
    model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        model = platform.processor()
    return {
        "host": platform.node(),
        "platform": platform.platform(),
        "cpu": model,
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "load_avg": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
    }


# --- baseline -----------------------------------------------------------------------------------


def baseline_loop(period_s: float, duration_s: float) -> np.ndarray:
    """The bare loop: sleep to absolute deadlines (same strategy as the runtime), record
    lateness in µs; a deadline passed by a full period is a miss (NaN), like the runtime."""
    from tankctl.runtime.clock import RealTimeClock

    clock = RealTimeClock()
    period_ns = s_to_ns(period_s)
    n = round(duration_s / period_s)
    late = np.full(n, np.nan)
    start = clock.now_ns()
    k = 0
    while k < n:
        deadline = start + k * period_ns
        clock.sleep_until(deadline)
        lateness = clock.now_ns() - deadline
        if lateness >= period_ns:
            k = (clock.now_ns() - start) // period_ns + 1  # skipped deadlines stay NaN
            continue
        late[k] = lateness / 1000.0
        k += 1
    return late


def _run_baseline(period_s: float, duration_s: float) -> np.ndarray:
    """In a fresh interpreter, like tankctl runs in its own."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "late.npy"
        code = (
            "import numpy as np, sys; from tankctl.cli.bench import baseline_loop; "
            f"np.save({str(out)!r}, baseline_loop({period_s!r}, {duration_s!r}))"
        )
        subprocess.run([sys.executable, "-c", code], check=True)
        late: np.ndarray = np.load(out)
        return late


# --- tankctl runs --------------------------------------------------------------------------------


def _spawn_on_pty(cmd: list[str], env: dict[str, str]) -> int:
    """Run cmd with a pseudo-terminal as stdin/stdout (so the console is on when it exists)."""
    if sys.platform != "win32":
        import fcntl
        import pty
        import struct
        import termios

        master, slave = pty.openpty()
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 120, 0, 0))

        def own_the_terminal() -> None:
            # A new session whose controlling terminal is the pty, so the child is in its
            # foreground process group: what a user's terminal gives, and what the console needs.
            os.setsid()
            fcntl.ioctl(0, termios.TIOCSCTTY, 0)

        proc = subprocess.Popen(
            cmd,
            stdin=slave,
            stdout=slave,
            stderr=slave,
            env=env,
            close_fds=True,
            preexec_fn=own_the_terminal,  # the bench has no threads at this point
        )
        os.close(slave)

        def drain() -> None:
            try:
                while os.read(master, 65536):
                    pass
            except OSError:
                pass

        reader = threading.Thread(target=drain, daemon=True)
        reader.start()
        code = proc.wait()
        reader.join(timeout=5)
        os.close(master)
        return code
    raise OSError("tankctl bench: the console runs need a POSIX pseudo-terminal")


def _tankctl_run(args: list[str], log: Path, *, tty: bool) -> dict[str, Any]:
    from tankctl.log.read import read_run

    cmd = [sys.executable, "-m", "tankctl", "run", *args, "--log", str(log)]
    env = {**os.environ, "TERM": os.environ.get("TERM", "xterm-256color")}
    if tty and hasattr(os, "openpty"):
        code = _spawn_on_pty(cmd, env)
    else:
        code = subprocess.run(
            [*cmd, "--no-console"], env=env, stdout=subprocess.DEVNULL, check=False
        ).returncode
    data = read_run(log)
    stats = data.stats[-1] if data.stats else {}
    ks = data.samples["k"]
    return {
        "exit_code": code,
        "lateness_us": data.samples["lateness_us"],
        "publish_us": data.samples["publish_us"],
        "samples": len(data),
        "misses": int(ks[-1] + 1 - len(ks)) if len(ks) else 0,  # deadlines passed, not run
        "dropped": int(stats.get("dropped", 0)),
        "console": any(e.get("message") == "console on" for e in data.events),
    }


def _interleaved(
    key: str,
    period_s: float,
    total_s: float,
    slices: int,
    tmp: Path,
    phases: list[Phase],
    say: Callable[[str], None],
    *,
    tty: bool,
    extra: tuple[str, ...] = (),
) -> tuple[np.ndarray, dict[str, Any]]:
    """Baseline and tankctl for ``total_s`` each, in ``slices`` alternating parts."""
    part_s = total_s / slices
    base: list[np.ndarray] = []
    runs: list[dict[str, Any]] = []
    args = ["--period", f"{period_s:g}", "--duration", f"{part_s:g}", "--setpoint", "40"]
    args += extra
    for i in range(slices):
        for what in ("baseline", "tankctl") if i % 2 == 0 else ("tankctl", "baseline"):
            say(f"  slice {i + 1}/{slices}: {what} ({part_s:g} s)")
            with phase(f"{key}_{what}", phases):
                if what == "baseline":
                    base.append(_run_baseline(period_s, part_s))
                else:
                    runs.append(_tankctl_run(args, tmp / f"{key}-{i}.mcap", tty=tty))
    merged = {
        "exit_code": max((r["exit_code"] for r in runs), key=abs),
        "lateness_us": np.concatenate([np.asarray(r["lateness_us"]) for r in runs]),
        "publish_us": np.concatenate([np.asarray(r["publish_us"]) for r in runs]),
        "samples": sum(r["samples"] for r in runs),
        "misses": sum(r["misses"] for r in runs),
        "dropped": sum(r["dropped"] for r in runs),
        "console": all(r["console"] for r in runs),
    }
    return np.concatenate(base), merged


def _over(values: np.ndarray, threshold_us: float, misses: int = 0) -> float:
    """Percent of the deadlines whose cycle started later than this; a missed deadline
    (NaN in the baseline, absent from tankctl's samples: ``misses``) counts as late."""
    v = np.asarray(values, dtype=float)
    n = len(v) + misses
    return 100.0 * (int(np.sum(~(v <= threshold_us))) + misses) / n if n else float("nan")


def _pct(values: np.ndarray, q: float) -> float:
    v = values[np.isfinite(values)]
    return float(np.percentile(v, q)) if len(v) else float("nan")


# --- micro figures --------------------------------------------------------------------------------


def law_update_us() -> dict[str, float]:
    import timeit

    from tankctl.config import LAWS, OutputLimits, load_gains
    from tankctl.laws import LawInput, make_law

    gains = load_gains("tuned")[0]
    x = LawInput(2.0, 0.0, 0.0, 1.99, 0.001, 0.01)
    out = {}
    for name in LAWS:
        if getattr(gains, name, None) is None:
            continue
        law = make_law(name, gains, OutputLimits())
        timer = timeit.Timer(partial(law.update, x), timer=time.process_time)
        out[name] = min(timer.repeat(5, 50_000)) / 50_000 * 1e6
    return out


def lockstep_s(period_s: float, repeats: int = 3) -> float:
    """In-process wall time of the paper protocol (1000 s) in lock-step with logging on."""
    from tankctl.runtime.assembly import build_runtime
    from tankctl.runtime.clock import VirtualClock
    from tankctl.runtime.lockstep import sim_plan

    best = float("inf")
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeats):
            plan = sim_plan(profile="paper", period_s=period_s)
            plan.log_path = Path(tmp) / f"ls{i}.mcap"
            runtime, _ = build_runtime(plan, clock=VirtualClock())
            t0 = time.perf_counter()
            runtime.run()
            best = min(best, time.perf_counter() - t0)
    return best


def _min_wall(cmd: list[str], n: int) -> float:
    best = float("inf")
    for _ in range(n):
        t0 = time.perf_counter()
        subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
        best = min(best, time.perf_counter() - t0)
    return best


def startup_ms(n: int = 10) -> dict[str, float]:
    from tankctl.log.read import read_run

    py = _min_wall([sys.executable, "-c", "pass"], n)
    helps = _min_wall([sys.executable, "-m", "tankctl", "--help"], n)
    first = float("inf")
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(max(3, n // 2)):
            log = Path(tmp) / f"s{i}.mcap"
            t0 = time.time_ns()
            subprocess.run(
                [sys.executable, "-m", "tankctl", "run", "--setpoint", "40", "--duration", "0",
                 "--no-console", "--log", str(log)],
                stdout=subprocess.DEVNULL, check=True,
            )  # fmt: skip
            first = min(first, (int(read_run(log).log_times_ns[0]) - t0) / 1e6)
    return {"python_ms": py * 1e3, "help_ms": (helps - py) * 1e3, "first_cycle_ms": first}


# --- the whole bench ------------------------------------------------------------------------------


@dataclass
class BenchConfig:
    rt100_s: float = 600.0
    rt1k_s: float = 60.0
    slices: int = 5
    """Each real-time figure alternates baseline and tankctl in this many slices (ABBA
    order), so both see the same host: this VM's jitter comes and goes in minutes."""
    out: Path | None = None
    progress: Callable[[str], None] = field(default=lambda msg: print(msg, file=sys.stderr))


def run_bench(cfg: BenchConfig) -> dict[str, Any]:
    phases: list[Phase] = []
    res: dict[str, Any] = {
        "machine": machine(),
        "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    say = cfg.progress
    with tempfile.TemporaryDirectory() as tmp:
        say("law update (scalar)…")
        res["law_update_us"] = law_update_us()
        say("heartbeat edge…")
        from tankctl.cli.benchrelay import heartbeat_edge_us

        res["heartbeat_edge_us"] = heartbeat_edge_us()
        say("startup…")
        with phase("startup", phases):
            res.update(startup_ms())
        for period, key in ((0.1, "lockstep_10hz_s"), (0.01, "lockstep_100hz_s")):
            say(f"lock-step paper protocol at {1 / period:g} Hz…")
            with phase(key, phases):
                res[key] = lockstep_s(period)
        say(f"100 Hz: baseline and tankctl with logging and console ({cfg.rt100_s:g} s each)…")
        base100, run100 = _interleaved(
            "rt100", 0.01, cfg.rt100_s, cfg.slices, Path(tmp), phases, say, tty=True
        )
        arm_s = cfg.rt100_s / 2
        say(f"100 Hz: baseline and tankctl with logging, status lines ({arm_s:g} s each)…")
        base100s, run100s = _interleaved(
            "rt100s", 0.01, arm_s, cfg.slices, Path(tmp), phases, say, tty=False
        )
        fox = _has_foxglove()
        if fox:
            say(f"100 Hz: baseline and tankctl with logging, --foxglove ({arm_s:g} s each)…")
            base100f, run100f = _interleaved(
                "rt100f", 0.01, arm_s, cfg.slices, Path(tmp), phases, say, tty=False,
                extra=("--foxglove", "0"),
            )  # fmt: skip
        say(f"1 kHz: baseline and tankctl with logging ({cfg.rt1k_s:g} s each)…")
        base1k, run1k = _interleaved(
            "rt1k", 0.001, cfg.rt1k_s, cfg.slices, Path(tmp), phases, say, tty=False
        )
        say(f"1 kHz: baseline and tankctl with logging and console ({cfg.rt1k_s:g} s each)…")
        base1kc, run1kc = _interleaved(
            "rt1kc", 0.001, cfg.rt1k_s, cfg.slices, Path(tmp), phases, say, tty=True
        )
    late, blate = run100["lateness_us"], base100
    res["rt100"] = {
        "duration_s": cfg.rt100_s,
        "console": run100["console"],
        "exit_code": run100["exit_code"],
        "misses": run100["misses"],
        "dropped": run100["dropped"],
        "samples": run100["samples"],
        "p50_us": _pct(late, 50), "p99_us": _pct(late, 99), "p999_us": _pct(late, 99.9),
        "max_us": _pct(late, 100),
        "baseline_misses": int(np.isnan(blate).sum()),
        "baseline_p50_us": _pct(blate, 50), "baseline_p99_us": _pct(blate, 99),
        "baseline_p999_us": _pct(blate, 99.9), "baseline_max_us": _pct(blate, 100),
        "publish_p50_us": _pct(run100["publish_us"], 50),
        "publish_p99_us": _pct(run100["publish_us"], 99),
        "slices": cfg.slices,
        # The tail, by threshold: p99 sits on the knee of a two-part distribution here
        # (most cycles a few µs, ~1 % at 0.1-3 ms), so these are steadier than p99.
        "late_100us_pct": _over(late, 100.0, run100["misses"]),
        "baseline_late_100us_pct": _over(blate, 100.0),
        "late_1ms_pct": _over(late, 1000.0, run100["misses"]),
        "baseline_late_1ms_pct": _over(blate, 1000.0),
    }  # fmt: skip
    r = res["rt100"]
    r["p99_ratio"] = r["p99_us"] / r["baseline_p99_us"]
    r["p999_ratio"] = r["p999_us"] / r["baseline_p999_us"]
    n1k = run1k["samples"] + run1k["misses"]  # deadlines, over all slices
    res["rt1k"] = {
        "duration_s": cfg.rt1k_s,
        "misses": run1k["misses"],
        "dropped": run1k["dropped"],
        "missed_pct": 100.0 * run1k["misses"] / n1k,
        "baseline_missed_pct": 100.0 * float(np.isnan(base1k).mean()),
        "p99_us": _pct(run1k["lateness_us"], 99),
        "baseline_p99_us": _pct(base1k, 99),
    }
    base_pct = res["rt1k"]["baseline_missed_pct"]
    res["rt1k"]["missed_ratio"] = res["rt1k"]["missed_pct"] / base_pct if base_pct > 0 else None
    res["rt1k_console"] = _rt1k(cfg.rt1k_s, base1kc, run1kc)
    res["rt100_arms"] = {"status lines": _rt100_arm(arm_s, base100s, run100s)}
    if fox:
        res["rt100_arms"]["status lines + --foxglove (no viewer)"] = _rt100_arm(
            arm_s, base100f, run100f
        )
    res["phases"] = [p.__dict__ for p in phases]
    if cfg.out is not None:
        cfg.out.parent.mkdir(parents=True, exist_ok=True)
        cfg.out.write_text(json.dumps(res, indent=2, default=float))
    return res


def _has_foxglove() -> bool:
    try:
        import foxglove  # noqa: F401
    except ImportError:
        return False
    return True


def _rt100_arm(duration_s: float, base: np.ndarray, run: dict[str, Any]) -> dict[str, Any]:
    """The 100 Hz figures of one more interleaved pair (another view beside the log)."""
    late = run["lateness_us"]
    return {
        "duration_s": duration_s,
        "misses": run["misses"],
        "dropped": run["dropped"],
        "exit_code": run["exit_code"],
        "p99_us": _pct(late, 99),
        "baseline_p99_us": _pct(base, 99),
        "late_1ms_pct": _over(late, 1000.0, run["misses"]),
        "baseline_late_1ms_pct": _over(base, 1000.0),
        "baseline_misses": int(np.isnan(base).sum()),
    }


def _rt1k(duration_s: float, base: np.ndarray, run: dict[str, Any]) -> dict[str, Any]:
    """The 1 kHz figures of one interleaved pair (tankctl's misses are absent samples)."""
    n = run["samples"] + run["misses"]
    missed = 100.0 * run["misses"] / n if n else float("nan")
    base_missed = 100.0 * float(np.isnan(base).mean())
    return {
        "duration_s": duration_s,
        "console": run["console"],
        "misses": run["misses"],
        "dropped": run["dropped"],
        "missed_pct": missed,
        "baseline_missed_pct": base_missed,
        "missed_ratio": missed / base_missed if base_missed > 0 else None,
        "p99_us": _pct(run["lateness_us"], 99),
        "baseline_p99_us": _pct(base, 99),
    }


def _ratio(a: float, b: float) -> str:
    return f"{a / b:.2f}×" if b > 0 else "baseline 0"


def table_rows(res: dict[str, Any]) -> list[tuple[str, str, str, str]]:
    """(figure, measured, baseline, target) for printing and docs/performance.md."""
    r, k = res["rt100"], res["rt1k"]
    laws = res["law_update_us"]
    steal: dict[str, float] = {}  # the worst slice of each kind
    for p in res["phases"]:
        if p["steal_pct"] is not None:
            steal[p["name"]] = max(p["steal_pct"], steal.get(p["name"], 0.0))

    def st(name: str) -> str:
        v = steal.get(name)
        return f" (steal {v:.1f} %)" if v is not None else ""

    console = "console" if r["console"] else "status lines (no console)"
    ratio = f"{k['missed_ratio']:.2f}×" if k["missed_ratio"] is not None else "baseline 0"
    return [
        (
            f"100 Hz, logging + {console}, {r['duration_s']:g} s: missed deadlines",
            f"{r['misses']} (dropped {r['dropped']}){st('rt100_tankctl')}",
            f"{r['baseline_misses']}{st('rt100_baseline')}",
            TARGETS["rt100_misses"],
        ),
        (
            "100 Hz lateness p99 / p99.9 (µs), tankctl ÷ baseline",
            f"{r['p99_us']:.0f} / {r['p999_us']:.0f}"
            f" → {r['p99_ratio']:.2f}× / {r['p999_ratio']:.2f}×",
            f"{r['baseline_p99_us']:.0f} / {r['baseline_p999_us']:.0f}",
            f"{TARGETS['rt100_p99_ratio']} / {TARGETS['rt100_p999_ratio']}",
        ),
        (
            "100 Hz: cycles later than 100 µs / 1 ms (a miss counts as late)",
            f"{r['late_100us_pct']:.2f} % / {r['late_1ms_pct']:.3f} %",
            f"{r['baseline_late_100us_pct']:.2f} % / {r['baseline_late_1ms_pct']:.3f} %",
            "— (the tail behind p99)",
        ),
        (
            "100 Hz: share of cycles later than 1 ms, tankctl ÷ baseline",
            _ratio(r["late_1ms_pct"], r["baseline_late_1ms_pct"]),
            "—",
            "≤ 1.5× (issue 17)",
        ),
        (
            f"1 kHz with logging, {k['duration_s']:g} s: missed fraction",
            f"{k['missed_pct']:.3f} % → {ratio}{st('rt1k_tankctl')}",
            f"{k['baseline_missed_pct']:.3f} %{st('rt1k_baseline')}",
            TARGETS["rt1k_missed_ratio"],
        ),
        *_arm_rows(res),
        *_console_1k_rows(res, st),
        (
            "lock-step paper protocol (1000 s), logging on: 10 Hz / 100 Hz",
            f"{res['lockstep_10hz_s']:.3f} s / {res['lockstep_100hz_s']:.3f} s",
            "—",
            f"{TARGETS['lockstep_10hz_s']} / {TARGETS['lockstep_100hz_s']}",
        ),
        (
            "law update, scalar Python (µs)",
            ", ".join(f"{n} {v:.2f}" for n, v in laws.items()),
            "—",
            TARGETS["law_update_us"],
        ),
        *_heartbeat_rows(res),
        (
            "logging cost on the loop thread per sample (µs, p50 / p99 at 100 Hz)",
            f"{r['publish_p50_us']:.2f} / {r['publish_p99_us']:.2f}",
            "—",
            TARGETS["publish_us"],
        ),
        (
            "`tankctl --help` − `python -c pass`; `run --duration 0` to first cycle",
            f"{res['help_ms']:.0f} ms; {res['first_cycle_ms']:.0f} ms",
            f"python -c pass {res['python_ms']:.0f} ms",
            f"{TARGETS['help_ms']}; {TARGETS['first_cycle_ms']}",
        ),
    ]


def _arm_rows(res: dict[str, Any]) -> list[tuple[str, str, str, str]]:
    rows = []
    for view, a in res.get("rt100_arms", {}).items():  # absent in results from before
        rows.append(
            (
                f"100 Hz, logging + {view}, {a['duration_s']:g} s: p99 (µs); later than "
                "1 ms; missed",
                f"{a['p99_us']:.0f} ({_ratio(a['p99_us'], a['baseline_p99_us'])}); "
                f"{a['late_1ms_pct']:.3f} %; {a['misses']} (dropped {a['dropped']})",
                f"{a['baseline_p99_us']:.0f}; {a['baseline_late_1ms_pct']:.3f} %; "
                f"{a['baseline_misses']}",
                "—",
            )
        )
    return rows


def _heartbeat_rows(res: dict[str, Any]) -> list[tuple[str, str, str, str]]:
    from tankctl.cli.benchrelay import heartbeat_row

    figures = res.get("heartbeat_edge_us")  # absent in results from before the relay
    return [heartbeat_row(figures)] if figures is not None else []


def _console_1k_rows(
    res: dict[str, Any], st: Callable[[str], str]
) -> list[tuple[str, str, str, str]]:
    c = res.get("rt1k_console")
    if c is None:  # results from before the console-on 1 kHz figure
        return []
    view = "console" if c["console"] else "status lines (no console)"
    ratio = f"{c['missed_ratio']:.2f}×" if c["missed_ratio"] is not None else "baseline 0"
    return [
        (
            f"1 kHz with logging + {view}, {c['duration_s']:g} s: missed fraction",
            f"{c['missed_pct']:.3f} % → {ratio} (dropped {c['dropped']}){st('rt1kc_tankctl')}",
            f"{c['baseline_missed_pct']:.3f} %{st('rt1kc_baseline')}",
            "≤ 1.5× (issue 17)",
        )
    ]


def markdown(res: dict[str, Any]) -> str:
    m = res["machine"]
    lines = [
        f"Measured {res['started_utc']} on {m['cpu']} × {m['cpus']}, {m['platform']}, "
        f"Python {m['python']}, load average at start {m['load_avg']}. Baseline and tankctl "
        f"alternate in {res['rt100']['slices']} slices of each real-time figure.",
        "",
        "| figure | tankctl | bare baseline (same run) | target |",
        "|---|---|---|---|",
    ]
    lines += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in table_rows(res)]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """``scripts/bench.py``: the same command line as ``tankctl bench``."""
    from tankctl.cli.main import main as cli

    return cli(["bench", *(sys.argv[1:] if argv is None else argv)])


def run_cli(rt100: float, rt1k: float, quick: bool, out: Path | None, slices: int = 5) -> int:
    if quick:
        rt100, rt1k = 60.0, 20.0
    out = out or Path("runs") / time.strftime("bench-%Y%m%dT%H%M%SZ.json", time.gmtime())
    res = run_bench(BenchConfig(rt100_s=rt100, rt1k_s=rt1k, slices=slices, out=out))
    print(markdown(res))
    print(f"\nresults: {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
