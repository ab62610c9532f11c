"""From flags and files to a validated run plan (docs/configuration.md, docs/cli.md).

``plan_run`` checks every input — files, flags, the log path — before any rig
is opened: a bad one is a single ``UsageError``/``ConfigError`` line, exit 2.
Flags override the run config; the resolved result goes into the log.
"""

from __future__ import annotations

import datetime as dt
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tankctl.config import (
    FaultSpec,
    GainSet,
    Plant,
    PredictorModel,
    Profile,
    RigConfig,
    RunConfig,
    SimHardware,
    heartbeat_period_refusal,
    load_gains,
    load_profile,
    load_rig,
    load_run_config,
    parse_speed,
    typedload,
)
from tankctl.core.bounds import MAX_SEED
from tankctl.core.errors import ConfigError, LogPathError, UsageError
from tankctl.core.names import LAWS
from tankctl.core.provenance import __version__
from tankctl.laws.user import UserLaw, is_user_law, load_law_class
from tankctl.runtime.flags import FLAG_OF, RUN_FLAGS
from tankctl.runtime.safety import setpoint_refusal


@dataclass
class RunPlan:
    run: RunConfig
    rig: RigConfig
    rig_path: Path | None
    gains: GainSet
    gains_path: Path | None
    profile: Profile | None
    profile_path: Path | None
    speed: float
    setpoints: list[tuple[float, float]]
    duration_s: float | None
    faults: tuple[FaultSpec, ...]
    plant: Plant | None
    seed: int | None
    log_path: Path | None
    """None: no log (library use and tests only)."""
    flags: dict[str, Any] = field(default_factory=dict)
    sim_ao_path: Path | None = None
    """Sim only: the file that holds the virtual analog output (``tankctl.hal.sim.register``)."""
    sim_ao_claim: Any = None
    """The ``RegisterClaim`` (flock) on ``sim_ao_path`` held for the run: one run per register."""
    predictor: PredictorModel | None = None
    """The Smith predictor's model (``--predictor smith``), None without one."""
    heartbeat_path: Path | None = None
    """Set by the supervisor: the file the loop beats for its hung-loop watchdog."""
    supervisor_pid: int | None = None
    """Set in a supervised loop process: the loop stops at 0 V if this process ends."""

    @property
    def backend(self) -> str:
        return self.rig.hardware.backend

    def resolved(self) -> dict[str, Any]:
        """The whole configuration as it was used, for the log."""
        return {
            "tankctl": __version__,
            "run": typedload.to_plain(self.run),
            "rig": {"file": str(self.rig_path or ""), **typedload.to_plain(self.rig)},
            "gains": {"file": str(self.gains_path or ""), **typedload.to_plain(self.gains)},
            "profile": None
            if self.profile is None
            else {"file": str(self.profile_path or ""), **typedload.to_plain(self.profile)},
            "effective": {
                "speed": self.run.speed,
                "setpoints": self.setpoints,
                "duration_s": self.duration_s,
                "faults": typedload.to_plain(self.faults),
                "plant": typedload.to_plain(self.plant),
                "seed": self.seed,
                "predictor": typedload.to_plain(self.predictor),
            },
            "flags": self.flags,
        }


def _override(run: RunConfig, flags: dict[str, Any]) -> RunConfig:
    changes = {k: v for k, v in flags.items() if v is not None}
    if not changes:
        return run
    try:
        return typedload.replace(run, changes, source="command line")
    except ConfigError as exc:
        key = (exc.key or "").split(".")[0]
        flag = FLAG_OF.get(key)
        raise UsageError(f"{flag}: {exc.detail}" if flag else str(exc)) from None


def plan_run(
    *,
    config: str | None = None,
    controller: str | None = None,
    setpoint_pct: float | None = None,
    rig: str | None = None,
    gains: str | None = None,
    profile: str | None = None,
    duration_s: float | None = None,
    period_s: float | None = None,
    speed: str | None = None,
    log: str | None = None,
    log_dir: str | None = None,
    realtime: bool | None = None,
    seed: int | None = None,
    faults: Sequence[FaultSpec] = (),
    log_enabled: bool = True,
    sim_ao: str | None = None,
    predictor: str | None = None,
    predictor_model: str | None = None,
    claim_sim_ao: bool = True,
) -> RunPlan:
    # Flags first, before any file is read: an empty value is a mistake (a shell variable
    # that was not set), not "use the default" (--rig '' would pick $TANKCTL_RIG: the rig).
    for name, text in (
        ("--config", config),
        ("--rig", rig),
        ("--gains", gains),
        ("--profile", profile),
        ("--log", log),
        ("--sim-ao", sim_ao),
        ("--predictor-model", predictor_model),
        ("--speed", speed),
    ):
        if text is not None:
            check_flag_text(name, text, path=name != "--speed")
    if seed is not None and not 0 <= seed <= MAX_SEED:
        raise UsageError(f"--seed: expected an integer 0..2^63-1, got {seed}")
    if log == "-":
        raise UsageError("--log -: the log is an MCAP file, it cannot go to standard output")
    run, _ = load_run_config(config)
    given = {
        "controller": controller,
        "setpoint_pct": setpoint_pct,
        "rig": rig if rig is not None else os.environ.get("TANKCTL_RIG") or None,
        "gains": gains,
        "profile": profile,
        "duration_s": duration_s,
        "period_s": period_s,
        "speed": speed,
        "log": log,
        "log_dir": log_dir,
        "realtime": realtime or None,
        "predictor": predictor,
        "predictor_model": predictor_model,
    }
    # The run config's fields a flag overrides: the table's, so a flag added there is
    # either passed here or fails the check below.
    flags = {f.key: given[f.key] for f in RUN_FLAGS if f.config}
    for name, value in (
        ("--setpoint", setpoint_pct),
        ("--duration", duration_s),
        ("--period", period_s),
    ):
        if value is not None and not math.isfinite(value):
            raise UsageError(f"{name}: expected a finite number, got {value}")
    if controller is not None and is_user_law(controller) and ":" not in controller:
        from tankctl.laws.user import user_law_names

        if controller not in user_law_names():
            raise UsageError(
                f"--controller: unknown controller {controller!r} (choose from "
                f"{', '.join([*LAWS, *user_law_names()])}, or MODULE:CLASS)"
            )
    if speed is not None:
        try:
            parse_speed(speed)
        except ValueError as exc:
            raise UsageError(f"--speed: {exc}") from None
    run = _override(run, flags)

    rig_cfg, rig_path = load_rig(run.rig)
    gain_set, gains_path = load_gains(run.gains)
    if is_user_law(run.controller):
        # Imported and built once now: a missing module or class, or one that fails or
        # exits while imported or built, is one line before any child or rig starts (the
        # loop process builds its own, as it would any law).
        try:
            UserLaw(run.controller, load_law_class(run.controller), rig_cfg.output)
        except ConfigError as exc:
            raise UsageError(f"--controller: {exc}") from None
    else:
        try:
            gain_set.for_law(run.controller)
        except ConfigError as exc:
            raise ConfigError(str(exc), file=str(gains_path)) from None

    model = resolve_predictor(run, rig_cfg)

    prof: Profile | None = None
    prof_path: Path | None = None
    if run.profile:
        prof, prof_path = load_profile(run.profile)
        run = prof.setpoint_path(run)

    speed_factor = parse_speed(run.speed)
    sim = isinstance(rig_cfg.hardware, SimHardware)
    if not sim and speed_factor != 1.0:
        raise UsageError(f"--speed {run.speed}: only the virtual tank runs faster than real time")
    all_faults = tuple(prof.faults if prof else ()) + tuple(faults)
    if all_faults and not sim:
        raise UsageError("--fault: faults can only be injected into the virtual tank")
    sim_ao_path = sim_ao_claim = None
    if sim_ao is not None:
        if not sim:
            raise UsageError("--sim-ao: only the virtual tank has a file for its output")
        sim_ao_path, sim_ao_claim = _check_register_path(Path(sim_ao), claim_sim_ao)

    relay_refusal = heartbeat_period_refusal(rig_cfg.hardware.heartbeat, run.period_s)
    if relay_refusal is not None:
        raise ConfigError(relay_refusal, file=str(rig_path))

    setpoints = setpoint_schedule(run.setpoint_pct, prof)
    for _, pct in setpoints:
        refusal = setpoint_refusal(pct, rig_cfg.alarms, f" of rig {rig_cfg.name!r}")
        if refusal is not None:
            raise UsageError(f"--setpoint {pct:g}: {refusal}")

    duration = run.duration_s if run.duration_s is not None else (prof.duration_s if prof else None)
    if duration is None and speed_factor == math.inf:
        raise UsageError("--speed max needs --duration (or a profile with a duration)")

    log_path: Path | None = None
    if log_enabled:
        if run.log:
            log_path = Path(run.log)
        else:
            stamp = dt.datetime.now(dt.UTC).strftime("%Y%m%dT%H%M%SZ")
            # A user law's MODULE:CLASS names the file by its class (no ':' in file names).
            law = run.controller.rpartition(":")[2].rpartition(".")[2]
            log_path = _unique(Path(run.log_dir) / f"{stamp}-{law}.mcap")
        _check_log_path(log_path)

    recorded_flags = {k: v for k, v in flags.items() if v is not None}
    if faults:
        recorded_flags["faults"] = typedload.to_plain(tuple(faults))
    if seed is not None:
        recorded_flags["seed"] = seed
    return RunPlan(
        run=run,
        rig=rig_cfg,
        rig_path=rig_path,
        gains=gain_set,
        gains_path=gains_path,
        profile=prof,
        profile_path=prof_path,
        speed=speed_factor,
        setpoints=setpoints,
        duration_s=duration,
        faults=all_faults,
        plant=prof.plant if prof else None,
        seed=seed,
        log_path=log_path,
        flags=recorded_flags,
        sim_ao_path=sim_ao_path,
        sim_ao_claim=sim_ao_claim,
        predictor=model,
    )


def setpoint_schedule(
    setpoint_pct: float | None, profile: Profile | None
) -> list[tuple[float, float]]:
    """(t_s, pct) changes: a --setpoint replaces the profile's schedule (flags override)."""
    if setpoint_pct is not None:
        return [(0.0, setpoint_pct)]
    if profile is not None and profile.setpoints:
        return [(s.t_s, s.pct) for s in profile.setpoints]
    raise UsageError("no setpoint: give --setpoint PCT or a --profile with setpoints")


def resolve_predictor(run: RunConfig, rig: RigConfig) -> PredictorModel | None:
    """The Smith predictor's model: --predictor-model FILE, else the rig file's."""
    if run.predictor != "smith":
        if run.predictor_model:
            raise UsageError("--predictor-model: only with --predictor smith")
        return None
    # Imported only here: the predictor pulls in numpy, which a plain run's supervisor
    # process never needs.
    from tankctl.runtime.predictor import model_for_rig, model_from_file

    if run.predictor_model:
        return model_from_file(run.predictor_model)
    model = model_for_rig(rig)
    if model is None:
        raise UsageError(
            f"--predictor smith: rig {rig.name!r} has no 'predictor:' model; "
            "give --predictor-model FILE"
        )
    return model


def _unique(path: Path) -> Path:
    n = 1
    candidate = path
    while candidate.exists():
        candidate = path.with_name(f"{path.stem}-{n}{path.suffix}")
        n += 1
    return candidate


def _check_register_path(path: Path, claim: bool = True) -> tuple[Path, Any]:
    """The register path checked, and its claim (``RegisterClaim``: held for the run; None
    with ``claim=False``, a loop whose supervisor holds it)."""
    from tankctl.hal.sim.register import (
        MAGIC,
        RegisterClaim,
        RegisterError,
        RegisterInUseError,
        read_register,
    )
    from tankctl.runtime.parentwatch import pid_alive

    held = None
    if claim:
        if not path.exists() and (not path.parent.is_dir() or not os.access(path.parent, os.W_OK)):
            raise UsageError(f"--sim-ao {path}: directory {path.parent} is not writable")
        # The lock first, then the checks: two runs started at once cannot both pass.
        try:
            held = RegisterClaim(path)
        except RegisterInUseError:
            raise UsageError(f"--sim-ao {path}: in use by another run") from None
        except RegisterError as exc:
            raise UsageError(f"--sim-ao {exc}") from None
    if path.exists() and path.stat().st_size > 0:
        try:
            with open(path, "rb") as f:
                ok = f.read(len(MAGIC)) == MAGIC
        except OSError as exc:
            raise UsageError(f"--sim-ao {path}: {exc.strerror}") from None
        if not ok:
            raise UsageError(f"--sim-ao {path}: exists and is not an output register")
        try:
            holder = read_register(path).pid
        except RegisterError as exc:
            raise UsageError(f"--sim-ao {path}: {exc}") from None
        # The register holds the pid of its last writer (or creator): a live one other
        # than us (or our supervisor, that created it) is another run's pump output (the
        # check that is left where there is no flock).
        if holder not in (0, os.getpid(), os.getppid()) and pid_alive(holder):
            raise UsageError(f"--sim-ao {path}: in use by another run (pid {holder})")
    elif not claim and (not path.parent.is_dir() or not os.access(path.parent, os.W_OK)):
        raise UsageError(f"--sim-ao {path}: directory {path.parent} is not writable")
    return path, held


MAX_NAME_BYTES = 255
MAX_PATH_BYTES = 4096


def check_flag_text(flag: str, text: str, *, path: bool = True) -> None:
    """One line (exit 2) for a flag value no file system or parser takes: empty, a NUL,
    a path component over 255 bytes (ENAMETOOLONG would be a traceback later)."""
    if not text.strip():
        raise UsageError(f"{flag}: empty value (leave the flag out for the default)")
    if "\0" in text:
        raise UsageError(f"{flag}: the value contains a NUL character")
    if not path:
        return
    encoded = os.fsencode(text) if text.isascii() else text.encode("utf-8", "surrogateescape")
    if len(encoded) > MAX_PATH_BYTES:
        raise UsageError(f"{flag}: path longer than {MAX_PATH_BYTES} bytes")
    for part in encoded.replace(b"\\", b"/").split(b"/"):
        if len(part) > MAX_NAME_BYTES:
            raise UsageError(
                f"{flag}: a path component is {len(part)} bytes; at most {MAX_NAME_BYTES}"
            )


def _check_log_path(path: Path) -> None:
    """Refuse an unusable log path before any rig is opened."""
    if path.is_dir():
        raise LogPathError(f"--log {path}: is a directory (give a file name, e.g. {path}/run.mcap)")
    if path.exists():
        raise LogPathError(f"--log {path}: file already exists (refusing to overwrite)")
    parent = path.parent
    probe = parent
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK):
        raise LogPathError(f"--log {path}: directory {probe} is not writable")
