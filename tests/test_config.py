"""Configuration loading: strict types, key paths in messages, shipped files load."""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tankctl.config import (
    GainSet,
    Profile,
    RigConfig,
    RunConfig,
    available,
    load_file,
    load_gains,
    load_profile,
    load_rig,
    read_yaml,
    resolve,
    typedload,
)
from tankctl.core.errors import ConfigError

ROOT = Path(__file__).resolve().parent.parent


def write(tmp_path: Path, text: str, name: str = "x.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("name", available("config/gains"))
def test_shipped_gain_sets_load(name: str) -> None:
    gains, _ = load_gains(name)
    assert gains.name == name
    assert gains.ntsmc is not None


@pytest.mark.parametrize("name", available("config/profiles"))
def test_shipped_profiles_load(name: str) -> None:
    profile, _ = load_profile(name)
    assert profile.duration_s


@pytest.mark.parametrize("name", available("hardware"))
def test_shipped_rigs_load(name: str) -> None:
    rig, _ = load_rig(name)
    assert rig.name


def test_run_config_loads() -> None:
    path = ROOT / "config" / "run.yaml"
    cfg = load_file(RunConfig, path)
    raw = read_yaml(path)
    assert raw, "config/run.yaml is empty"
    for key, value in raw.items():  # every key written there is the value loaded
        assert getattr(cfg, key) == value, key
    assert load_gains(cfg.gains)[0].for_law(cfg.controller) is not None
    assert load_rig(cfg.rig)[0].name


def test_unknown_key_names_its_path_and_file(tmp_path: Path) -> None:
    p = write(tmp_path, "ntsmc: {h1: 1.0, h9: 2.0}\n")
    with pytest.raises(ConfigError) as err:
        load_file(GainSet, p)
    assert str(p) in str(err.value)
    assert "ntsmc.h9: unknown key" in str(err.value)


def test_wrong_type_names_its_path(tmp_path: Path) -> None:
    p = write(tmp_path, "hardware: {plant: {model: fopdt, tau_s: fast}}\n")
    with pytest.raises(ConfigError, match=r"hardware\.plant\.tau_s: expected a finite number"):
        load_file(RigConfig, p)


@pytest.mark.parametrize("value", [".nan", ".inf", "-.inf"])
def test_non_finite_gain_is_refused(tmp_path: Path, value: str) -> None:
    p = write(tmp_path, f"smc: {{gamma: {value}, rho: 1.0}}\n")
    with pytest.raises(ConfigError, match=r"smc\.gamma: expected a finite number"):
        load_file(GainSet, p)


def test_bounds_are_checked(tmp_path: Path) -> None:
    p = write(tmp_path, "period_s: -0.1\n")
    with pytest.raises(ConfigError, match=r"period_s: expected a finite number >= 0.001"):
        load_file(RunConfig, p)


def test_tagged_union_rejects_keys_of_another_model(tmp_path: Path) -> None:
    p = write(tmp_path, "hardware: {plant: {model: second_order, tau_s: 3}}\n")
    with pytest.raises(ConfigError, match=r"hardware\.plant\.tau_s: unknown key"):
        load_file(RigConfig, p)
    p = write(tmp_path, "hardware: {plant: {model: quantum}}\n", "y.yaml")
    with pytest.raises(ConfigError, match=r"hardware\.plant\.model: expected one of fopdt"):
        load_file(RigConfig, p)


def test_cross_field_checks(tmp_path: Path) -> None:
    p = write(tmp_path, "alarms: {hh_pct: 50, h_pct: 60}\n")
    with pytest.raises(ConfigError, match="ll_pct <= l_pct < h_pct <= hh_pct"):
        load_file(RigConfig, p)
    p = write(tmp_path, "tsmc: {p: 1, q: 3}\n", "t.yaml")
    with pytest.raises(ConfigError, match="q < p"):
        load_file(GainSet, p)


def test_malformed_yaml_gives_the_line(tmp_path: Path) -> None:
    p = write(tmp_path, "a: 1\nb: [1, 2\n")
    with pytest.raises(ConfigError, match=r"line \d+: invalid YAML"):
        read_yaml(p)


def test_duplicate_keys_are_refused(tmp_path: Path) -> None:
    p = write(tmp_path, "smc: {gamma: 1}\nsmc: {gamma: 2}\n")
    with pytest.raises(ConfigError, match="duplicate key 'smc'"):
        read_yaml(p)


def test_bool_is_not_a_number(tmp_path: Path) -> None:
    p = write(tmp_path, "period_s: true\n")
    with pytest.raises(ConfigError, match="period_s: expected a finite number"):
        load_file(RunConfig, p)


def test_missing_named_file_says_where_it_looked() -> None:
    with pytest.raises(ConfigError, match="no rig named 'nope'"):
        resolve("nope", "hardware", "rig")
    with pytest.raises(ConfigError, match="file not found"):
        resolve("nope/x.yaml", "hardware", "rig")


def test_round_trip_through_plain_data() -> None:
    rig, _ = load_rig("sim")
    again = typedload.load(RigConfig, typedload.to_plain(rig))
    assert again == rig
    prof, _ = load_profile("paper-robust")
    assert typedload.load(Profile, typedload.to_plain(prof)) == prof


yaml_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-10, 10)
    | st.floats(allow_nan=True)
    | st.text(max_size=5),
    lambda inner: (
        st.lists(inner, max_size=3)
        | st.dictionaries(
            st.sampled_from(
                ["name", "hardware", "plant", "model", "gain", "ntsmc", "h1", "x", "alarms"]
            )
            | st.text(max_size=4),
            inner,
            max_size=4,
        )
    ),
    max_leaves=12,
)


@settings(max_examples=300, deadline=None)
@given(data=yaml_values)
def test_loader_never_raises_anything_but_config_error(data: object) -> None:
    for cls in (RigConfig, GainSet, Profile, RunConfig):
        try:
            typedload.load(cls, data, file="fuzz.yaml")
        except ConfigError as exc:
            assert str(exc).startswith("fuzz.yaml")
            assert "\n" not in str(exc)


@settings(max_examples=200, deadline=None)
@given(text=st.text(max_size=80))
def test_yaml_reader_never_raises_anything_but_config_error(
    text: str, tmp_path_factory: pytest.TempPathFactory
) -> None:
    p = tmp_path_factory.mktemp("fuzz") / "f.yaml"
    p.write_text(text)
    try:
        data = read_yaml(p)
    except ConfigError:
        return
    with contextlib.suppress(ConfigError):
        typedload.load(RigConfig, data, file=str(p))


def test_a_config_file_takes_exactly_the_fault_kinds_and_laws_the_flags_take(
    tmp_path: Path,
) -> None:
    """One list each (core/names.py): a profile or run config naming anything else is refused
    with its key path, and every listed name loads."""
    from tankctl.config import FaultSpec, RunConfig
    from tankctl.core.names import FAULT_HELP, FAULT_KINDS, LAWS

    assert tuple(FAULT_HELP) == FAULT_KINDS
    for kind in FAULT_KINDS:
        assert typedload.load(FaultSpec, {"kind": kind}).kind == kind
    for law in LAWS:
        assert typedload.load(RunConfig, {"controller": law}).controller == law
    with pytest.raises(ConfigError, match=r"kind: expected one of open_wire, .*got 'leak'"):
        typedload.load(FaultSpec, {"kind": "leak"}, file="p.yaml")
    with pytest.raises(ConfigError, match=r"controller: expected one of ntsmc, .*got 'lqr'"):
        typedload.load(RunConfig, {"controller": "lqr"}, file="run.yaml")


# --- mutation fuzz: the shipped files, changed at random, through the whole plan ---------------

SHIPPED = {
    "rig": ROOT / "hardware" / "sim.yaml",
    "gains": ROOT / "config" / "gains" / "tuned.yaml",
    "config": ROOT / "config" / "run.yaml",
    "profile": ROOT / "config" / "profiles" / "paper.yaml",
}

odd_values = (
    st.none()
    | st.booleans()
    | st.integers(-(10**6), 10**6)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.sampled_from(["", "fast", "max", "fopdt", "torricelli", "ntsmc", "1e9", "-0"])
    | st.lists(st.integers(), max_size=2)
    | st.dictionaries(st.sampled_from(["model", "t_s", "pct", "x"]), st.integers(), max_size=2)
)


def _paths(data: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix]
    if isinstance(data, dict):
        for k, v in data.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            out += _paths(v, (*prefix, i))
    return out


def _mutate(data: Any, path: tuple[Any, ...], action: str, value: Any) -> Any:
    if not path:
        return value if action == "set" else data
    head, rest = path[0], path[1:]
    copy = dict(data) if isinstance(data, dict) else list(data)
    if not rest and action == "delete":
        del copy[head]
    elif not rest and action == "add" and isinstance(copy, dict):
        copy[head] = _mutate(copy[head], (), "set", value)
        copy[f"{head}_extra"] = value
    else:
        copy[head] = _mutate(copy[head], rest, action, value)
    return copy


@st.composite
def mutated_files(draw: st.DrawFn) -> dict[str, str]:
    import yaml

    out = {}
    for name in draw(st.lists(st.sampled_from(sorted(SHIPPED)), min_size=1, max_size=2)):
        data = yaml.safe_load(SHIPPED[name].read_text())
        for _ in range(draw(st.integers(1, 3))):
            path = draw(st.sampled_from(_paths(data)[1:]))
            action = draw(st.sampled_from(["set", "set", "delete", "add"]))
            data = _mutate(data, path, action, draw(odd_values))
        out[name] = yaml.safe_dump(data, allow_unicode=True)
    return out


@settings(max_examples=int(os.environ.get("TANKCTL_FUZZ_EXAMPLES", "150")), deadline=None)
@given(files=mutated_files(), setpoint=st.sampled_from([None, 40.0, 79.0]))
def test_mutated_config_files_plan_or_fail_with_one_line(
    files: dict[str, str], setpoint: float | None, tmp_path_factory: pytest.TempPathFactory
) -> None:
    """Never a traceback: a plan, or one line naming the file; a valid plan runs."""
    from tankctl.core.errors import TankctlError
    from tankctl.runtime.assembly import build_runtime
    from tankctl.runtime.clock import VirtualClock
    from tankctl.runtime.plan import plan_run

    folder = tmp_path_factory.mktemp("mut")
    paths = {}
    for name, text in files.items():
        paths[name] = folder / f"{name}.yaml"
        paths[name].write_text(text)
    try:
        plan = plan_run(
            config=str(paths["config"]) if "config" in paths else None,
            rig=str(paths["rig"]) if "rig" in paths else None,
            gains=str(paths["gains"]) if "gains" in paths else None,
            profile=str(paths["profile"]) if "profile" in paths else "paper",
            setpoint_pct=setpoint,
            speed="max",
            duration_s=1.0,
            log_enabled=False,
        )
    except TankctlError as exc:
        message = str(exc)
        assert "\n" not in message and exc.exit_code == 2
        return
    runtime, _ = build_runtime(plan, clock=VirtualClock())
    result = runtime.run()  # 11 cycles with whatever the files now say
    assert result.exit_code in (0, 1), result.reason
    assert not result.reason.startswith("fault:"), result.reason
