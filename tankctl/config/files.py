"""Where named config files live, and loading them strictly (one line per mistake)."""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tankctl.config import typedload
from tankctl.config.gains import GainSet
from tankctl.config.profile import Profile
from tankctl.config.rig import RigConfig
from tankctl.config.run import RunConfig
from tankctl.core.errors import ConfigError
from tankctl.core.yamlsafe import MAX_YAML_BYTES, parse_yaml

__all__ = [
    "SearchRoot",
    "available",
    "is_package_data",
    "labelled_roots",
    "load_file",
    "load_gains",
    "load_named",
    "load_profile",
    "load_rig",
    "load_run_config",
    "read_yaml",
    "resolve",
    "search_roots",
    "shipped_dir",
    "user_config_dir",
]


@dataclass(frozen=True)
class SearchRoot:
    """One folder named files are looked up in, and what it is (for ``tankctl paths``)."""

    label: str
    path: Path


def user_config_dir() -> Path:
    """The user's own tankctl folder: $TANKCTL_HOME, else the platform's config folder
    (%APPDATA%\\tankctl, ~/Library/Application Support/tankctl, $XDG_CONFIG_HOME/tankctl
    or ~/.config/tankctl). No dependency: these three rules are all platformdirs would do."""
    if home := os.environ.get("TANKCTL_HOME"):
        return Path(home)
    if sys.platform == "win32":
        base = Path(os.environ.get("APPDATA") or Path.home() / "AppData" / "Roaming")
    elif sys.platform == "darwin":
        base = Path.home() / "Library" / "Application Support"
    else:
        base = Path(os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config")
    return base / "tankctl"


def shipped_dir() -> Path:
    """The files that come with tankctl: ``tankctl/data/`` in an installed wheel (package
    data), else the source checkout this package sits in (its ``hardware/``, ``config/``)."""
    from importlib.resources import files

    data = files("tankctl") / "data"
    if data.is_dir():
        return Path(str(data))  # installed as plain files (wheels unpack; zip imports don't)
    return Path(__file__).resolve().parents[2]  # tankctl/config/ is 2 deep in the checkout


def is_package_data(path: Path) -> bool:
    """True for a file inside an installed tankctl's shipped defaults (not a clone's):
    rewriting it would change the installation, and the next install would undo it."""
    shipped = shipped_dir()
    if shipped.name != "data":
        return False  # a source checkout: its hardware/ and config/ are the editable files
    return path.resolve().is_relative_to(shipped.resolve())


def labelled_roots() -> list[SearchRoot]:
    """The search order after an explicit path: the lab folder (the working directory),
    the user config folder, then the shipped defaults."""
    home = "$TANKCTL_HOME" if os.environ.get("TANKCTL_HOME") else "user config folder"
    roots = [
        SearchRoot("lab folder (current directory)", Path.cwd()),
        SearchRoot(home, user_config_dir()),
        SearchRoot("shipped defaults", shipped_dir()),
    ]
    unique: dict[Path, SearchRoot] = {}
    for root in roots:
        unique.setdefault(root.path.resolve(), root)
    return list(unique.values())


def search_roots() -> list[Path]:
    return [root.path for root in labelled_roots()]


def _shown(path: Path) -> str:
    """A folder as the user would type it: relative to the working directory if inside it."""
    try:
        rel = path.relative_to(Path.cwd())
    except ValueError:
        return str(path)
    return f"./{rel}" if str(rel) != "." else "."


def resolve(name: str, folder: str, what: str) -> Path:
    """A NAME under ``folder`` (``config/gains``, ``hardware`` ...) or a path to a YAML file."""
    if name.endswith((".yaml", ".yml")) or os.sep in name or "/" in name:
        path = Path(name)
        if not path.is_file():
            raise ConfigError(
                f"{what} file not found (by name instead: {_what_exists(folder, what)})",
                file=name,
            )
        return path
    for root in search_roots():
        path = root / folder / f"{name}.yaml"
        if path.is_file():
            return path
    raise ConfigError(f"no {what} named {name!r} ({_what_exists(folder, what)})")


def _what_exists(folder: str, what: str) -> str:
    """The folders searched, in order, and the names found there (every 'not found')."""
    tried = ", ".join(_shown(root / folder) for root in search_roots())
    names = available(folder)
    there = f"{what}s there: {', '.join(names)}" if names else f"no {what} files there"
    return f"looked in {tried}; {there}; see tankctl paths"


def available(folder: str) -> list[str]:
    names: set[str] = set()
    for root in search_roots():
        names.update(p.stem for p in (root / folder).glob("*.yaml"))
    return sorted(names)


def read_yaml(path: Path) -> Any:
    try:
        size = path.stat().st_size
        if size > MAX_YAML_BYTES:
            raise ConfigError(
                f"file is {size} bytes; a tankctl file is at most {MAX_YAML_BYTES} bytes",
                file=str(path),
            )
        with open(path, "rb") as f:
            raw = f.read(MAX_YAML_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f"cannot read: {exc.strerror or exc}", file=str(path)) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError("not a UTF-8 text file", file=str(path)) from None
    data = parse_yaml(text, str(path))
    if data is None:
        # An empty file is a mistake (a truncated copy), not "all defaults": say so.
        raise ConfigError("the file is empty (no settings)", file=str(path))
    return data


def load_file(cls: type[typedload.T], path: Path) -> typedload.T:
    return typedload.load(cls, read_yaml(path), file=str(path))


def load_rig(name: str) -> tuple[RigConfig, Path]:
    path = resolve(name, "hardware", "rig")
    return load_file(RigConfig, path), path


def load_named(
    cls: type[typedload.T], name: str, folder: str, what: str
) -> tuple[typedload.T, Path]:
    """A file with a ``name:`` field (gain set, profile, model): named after its file
    when the field is empty."""
    path = resolve(name, folder, what)
    loaded = load_file(cls, path)
    if not getattr(loaded, "name", ""):
        loaded = typedload.replace(loaded, {"name": path.stem}, source=str(path))
    return loaded, path


def load_gains(name: str) -> tuple[GainSet, Path]:
    return load_named(GainSet, name, "config/gains", "gain set")


def load_profile(name: str) -> tuple[Profile, Path]:
    return load_named(Profile, name, "config/profiles", "profile")


def load_run_config(path: str | None) -> tuple[RunConfig, Path | None]:
    if path is None:
        for root in search_roots():
            candidate = root / "config" / "run.yaml"
            if candidate.is_file():
                return load_file(RunConfig, candidate), candidate
        return RunConfig(), None
    p = resolve(path, "config", "run config")
    return load_file(RunConfig, p), p
