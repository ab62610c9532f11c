"""Where named config files live, and loading them strictly (one line per mistake)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from tankctl.config import typedload
from tankctl.config.gains import GainSet
from tankctl.config.profile import Profile
from tankctl.config.rig import RigConfig
from tankctl.config.run import RunConfig
from tankctl.core.errors import ConfigError

__all__ = [
    "available",
    "load_file",
    "load_gains",
    "load_profile",
    "load_rig",
    "load_run_config",
    "read_yaml",
    "resolve",
    "search_roots",
]


def search_roots() -> list[Path]:
    """Where named files are looked up: $TANKCTL_HOME, the working directory, the checkout."""
    roots = []
    if home := os.environ.get("TANKCTL_HOME"):
        roots.append(Path(home))
    roots.append(Path.cwd())
    roots.append(Path(__file__).resolve().parents[2])  # the checkout (tankctl/config/ is 2 deep)
    return roots


def resolve(name: str, folder: str, what: str) -> Path:
    """A NAME under ``folder`` (``config/gains``, ``hardware`` ...) or a path to a YAML file."""
    if name.endswith((".yaml", ".yml")) or os.sep in name or "/" in name:
        path = Path(name)
        if not path.is_file():
            raise ConfigError(f"{what} file not found", file=name)
        return path
    tried = []
    for root in search_roots():
        path = root / folder / f"{name}.yaml"
        if path.is_file():
            return path
        tried.append(str(path.parent))
    raise ConfigError(f"no {what} named {name!r} (looked in {', '.join(dict.fromkeys(tried))})")


def available(folder: str) -> list[str]:
    names: set[str] = set()
    for root in search_roots():
        names.update(p.stem for p in (root / folder).glob("*.yaml"))
    return sorted(names)


def read_yaml(path: Path) -> Any:
    import yaml

    # libyaml's parser where PyYAML has it (~10x faster: gain sets carry provenance).
    base: type[yaml.SafeLoader] = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

    class StrictLoader(base):  # type: ignore[valid-type,misc]
        pass

    def no_duplicates(loader: yaml.SafeLoader, node: yaml.MappingNode) -> dict[Any, Any]:
        seen = set()
        for key_node, _ in node.value:
            key = loader.construct_object(key_node)
            if key in seen:
                raise ConfigError(
                    f"duplicate key {key!r} (line {key_node.start_mark.line + 1})", file=str(path)
                )
            seen.add(key)
        return loader.construct_mapping(node)

    StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, no_duplicates)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"cannot read: {exc.strerror}", file=str(path)) from None
    except UnicodeDecodeError:
        raise ConfigError("not a UTF-8 text file", file=str(path)) from None
    try:
        return yaml.load(text, Loader=StrictLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        line = f"line {mark.line + 1}: " if mark is not None else ""
        raise ConfigError(f"{line}invalid YAML ({exc.problem})", file=str(path)) from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"invalid YAML ({exc})", file=str(path)) from None


def load_file(cls: type[typedload.T], path: Path) -> typedload.T:
    return typedload.load(cls, read_yaml(path), file=str(path))


def load_rig(name: str) -> tuple[RigConfig, Path]:
    path = resolve(name, "hardware", "rig")
    return load_file(RigConfig, path), path


def load_gains(name: str) -> tuple[GainSet, Path]:
    path = resolve(name, "config/gains", "gain set")
    gains = load_file(GainSet, path)
    if not gains.name:
        gains = typedload.replace(gains, {"name": path.stem}, source=str(path))
    return gains, path


def load_profile(name: str) -> tuple[Profile, Path]:
    path = resolve(name, "config/profiles", "profile")
    profile = load_file(Profile, path)
    if not profile.name:
        profile = typedload.replace(profile, {"name": path.stem}, source=str(path))
    return profile, path


def load_run_config(path: str | None) -> tuple[RunConfig, Path | None]:
    if path is None:
        for root in search_roots():
            candidate = root / "config" / "run.yaml"
            if candidate.is_file():
                return load_file(RunConfig, candidate), candidate
        return RunConfig(), None
    p = resolve(path, "config", "run config")
    return load_file(RunConfig, p), p
