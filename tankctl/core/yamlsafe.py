"""Hardened YAML: what every tankctl file and a log's config attachment are parsed with.

No tags beyond the safe ones, no aliases, bounded size, node count and depth, no duplicate or
unhashable keys; every failure is one ``ConfigError``."""

from __future__ import annotations

from typing import Any

from tankctl.core.errors import ConfigError

MAX_YAML_BYTES = 1 << 20
"""A tankctl file is a few KiB (the largest gain set with provenance ~12 KiB)."""
MAX_YAML_NODES = 100_000
"""Scalars, lists and mappings in one file: caps list lengths (a profile with 1M
setpoints) and the memory a file can ask for."""
MAX_YAML_DEPTH = 32


def parse_yaml(text: str, name: str) -> Any:
    """YAML text → plain data, hardened: no tags beyond the safe ones, no aliases (an
    alias bomb expands 432 bytes into gigabytes), at most MAX_YAML_NODES nodes nested at
    most MAX_YAML_DEPTH deep, no duplicate or unhashable keys. Every failure is one
    ``ConfigError`` naming ``name``."""
    import yaml

    # libyaml's parser where PyYAML has it (~10x faster: gain sets carry provenance).
    base: type[yaml.SafeLoader] = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

    class StrictLoader(base):  # type: ignore[valid-type,misc]
        pass

    def no_duplicates(loader: yaml.SafeLoader, node: yaml.MappingNode) -> dict[Any, Any]:
        seen = set()
        for key_node, _ in node.value:
            key = loader.construct_object(key_node)
            line = key_node.start_mark.line + 1
            try:
                duplicate = key in seen
            except TypeError:
                raise ConfigError(
                    f"line {line}: a key must be a plain value, not a list or mapping", file=name
                ) from None
            if duplicate:
                raise ConfigError(f"duplicate key {key!r} (line {line})", file=name)
            seen.add(key)
        return loader.construct_mapping(node)

    StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, no_duplicates)
    if len(text) > MAX_YAML_BYTES:
        raise ConfigError(f"more than {MAX_YAML_BYTES} characters of YAML", file=name)
    try:
        _check_yaml_events(yaml.parse(text, Loader=base), name)
        return yaml.load(text, Loader=StrictLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        line = f"line {mark.line + 1}: " if mark is not None else ""
        raise ConfigError(f"{line}invalid YAML ({exc.problem})", file=name) from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"invalid YAML ({exc})", file=name) from None
    except (RecursionError, MemoryError, OverflowError, ValueError) as exc:
        raise ConfigError(f"invalid YAML ({type(exc).__name__})", file=name) from None


def _check_yaml_events(events: Any, name: str) -> None:
    """One pass over the parser's events (libyaml, no objects built) before loading."""
    import yaml

    nodes = depth = 0
    for event in events:
        if isinstance(event, yaml.AliasEvent):
            line = event.start_mark.line + 1 if event.start_mark else "?"
            raise ConfigError(
                f"line {line}: YAML aliases (*{event.anchor}) are not allowed in tankctl files",
                file=name,
            )
        if isinstance(event, yaml.NodeEvent):
            nodes += 1
            if nodes > MAX_YAML_NODES:
                raise ConfigError(f"more than {MAX_YAML_NODES} values in one file", file=name)
        if isinstance(event, yaml.CollectionStartEvent):
            depth += 1
            if depth > MAX_YAML_DEPTH:
                raise ConfigError(f"nested more than {MAX_YAML_DEPTH} levels deep", file=name)
        elif isinstance(event, yaml.CollectionEndEvent):
            depth -= 1
