"""Strict loading of plain data (parsed YAML) into frozen dataclasses.

Unknown keys, wrong types and non-finite numbers are refused with the key's
path, e.g. ``ntsmc.h1: expected a finite number, got nan``. Numeric bounds come
from field metadata (``gt``, ``ge``, ``lt``, ``le``; ``one_of`` for strings); a dataclass may add a
``check()`` method for rules across fields (raise ``ValueError``).

A union of dataclasses is told apart by a ``Literal`` tag field they share
(``model: fopdt``), so each variant keeps only its own keys; without the tag the
union's first variant is taken.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from typing import Any, Literal, TypeVar, Union, get_args, get_origin, get_type_hints

from tankctl.core.errors import ConfigError

T = TypeVar("T")

INT_LIMIT = 10**18
"""Integer fields (seeds, counts) are below this in magnitude (fits int64)."""
MAX_ITEMS = 10_000
"""A list (setpoints, faults, disturbances) has at most this many items."""

_hints_cache: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    if cls not in _hints_cache:
        _hints_cache[cls] = get_type_hints(cls)
    return _hints_cache[cls]


class _Fail(Exception):
    def __init__(self, path: str, message: str):
        super().__init__(message)
        self.path = path
        self.message = message


def _join(path: str, key: object) -> str:
    if isinstance(key, str) and key.isidentifier():
        return f"{path}.{key}" if path else key
    return f"{path}[{key!r}]"  # list indexes and odd keys (spaces, newlines) stay readable


def _show(value: object) -> str:
    try:
        text = repr(value)
    except ValueError:  # an integer too long to print (Python refuses > 4300 digits)
        return "a very long integer"
    return text if len(text) <= 60 else text[:57] + "..."


def _type_name(tp: Any) -> str:
    if tp is float:
        return "a finite number"
    if tp is int:
        return "an integer"
    if tp is bool:
        return "true or false"
    if tp is str:
        return "a string"
    if dataclasses.is_dataclass(tp):
        return "a mapping"
    return str(tp)


def _bounds(meta: Mapping[str, Any]) -> str:
    parts = []
    for key, sym in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
        if key in meta:
            parts.append(f"{sym} {meta[key]}")
    return " and ".join(parts)


def _check_bounds(value: float, meta: Mapping[str, Any], path: str, tp: Any) -> None:
    ok = (
        ("gt" not in meta or value > meta["gt"])
        and ("ge" not in meta or value >= meta["ge"])
        and ("lt" not in meta or value < meta["lt"])
        and ("le" not in meta or value <= meta["le"])
    )
    if not ok:
        raise _Fail(path, f"expected {_type_name(tp)} {_bounds(meta)}, got {_show(value)}")


def _is_union(tp: Any) -> bool:
    return get_origin(tp) in (Union, types.UnionType)


def _tag_of(cls: type) -> tuple[str, str] | None:
    """(field, value) of a dataclass's Literal tag with a default, if it has one."""
    for f in dataclasses.fields(cls):
        tp = _hints(cls)[f.name]
        if get_origin(tp) is Literal and len(get_args(tp)) == 1:
            return f.name, str(get_args(tp)[0])
    return None


def _convert(value: Any, tp: Any, path: str, meta: Mapping[str, Any]) -> Any:
    if tp is Any:
        return _plain(value, path)
    if _is_union(tp):
        options = get_args(tp)
        if value is None and type(None) in options:
            return None
        options = tuple(o for o in options if o is not type(None))
        if len(options) == 1:
            return _convert(value, options[0], path, meta)
        if all(dataclasses.is_dataclass(o) for o in options):
            return _convert_tagged(value, options, path)
        raise TypeError(f"unsupported union {tp}")  # a programming error, not a config one
    origin = get_origin(tp)
    if origin is Literal:
        allowed = get_args(tp)
        if value not in allowed or isinstance(value, bool) != isinstance(allowed[0], bool):
            choices = ", ".join(str(a) for a in allowed)
            raise _Fail(path, f"expected one of {choices}, got {_show(value)}")
        return value
    if origin is tuple:
        args = get_args(tp)
        if not isinstance(value, list | tuple):
            raise _Fail(path, f"expected a list, got {_show(value)}")
        if len(args) == 2 and args[1] is Ellipsis:
            if len(value) > MAX_ITEMS:
                raise _Fail(path, f"at most {MAX_ITEMS} items, got {len(value)}")
            return tuple(_convert(v, args[0], _join(path, i), meta) for i, v in enumerate(value))
        if len(value) != len(args):
            raise _Fail(path, f"expected a list of {len(args)} items, got {len(value)}")
        return tuple(
            _convert(v, a, _join(path, i), meta)
            for i, (v, a) in enumerate(zip(value, args, strict=True))
        )
    if origin is dict:
        if not isinstance(value, Mapping):
            raise _Fail(path, f"expected a mapping, got {_show(value)}")
        key_tp, val_tp = get_args(tp)
        return {
            _convert(k, key_tp, path, {}): _convert(v, val_tp, _join(path, k), meta)
            for k, v in value.items()
        }
    if dataclasses.is_dataclass(tp):
        return _convert_dataclass(value, typing.cast(type, tp), path)
    if tp is bool:
        if not isinstance(value, bool):
            raise _Fail(path, f"expected true or false, got {_show(value)}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise _Fail(path, f"expected an integer, got {_show(value)}")
        if not -INT_LIMIT < value < INT_LIMIT:
            raise _Fail(path, f"expected an integer of at most 18 digits, got {_show(value)}")
        _check_bounds(value, meta, path, tp)
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise _Fail(path, f"expected a finite number, got {_show(value)}")
        try:
            number = float(value)
        except OverflowError:  # a 400-digit integer
            number = math.inf
        if not math.isfinite(number):
            raise _Fail(path, f"expected a finite number, got {_show(value)}")
        _check_bounds(number, meta, path, tp)
        return number
    if tp is str:
        if not isinstance(value, str):
            raise _Fail(path, f"expected a string, got {_show(value)}")
        one_of = meta.get("one_of")
        if one_of is not None and value not in one_of:
            raise _Fail(path, f"expected one of {', '.join(one_of)}, got {_show(value)}")
        return value
    raise TypeError(f"unsupported type {tp}")


def _plain(value: Any, path: str) -> Any:
    """Free-form data (provenance notes): only JSON-like values, finite numbers."""
    if isinstance(value, float) and not math.isfinite(value):
        raise _Fail(path, f"expected a finite number, got {_show(value)}")
    if (
        isinstance(value, int)
        and not isinstance(value, bool)
        and not -INT_LIMIT < value < INT_LIMIT
    ):
        raise _Fail(path, f"expected an integer of at most 18 digits, got {_show(value)}")
    if value is None or isinstance(value, str | int | float | bool):
        return value
    if isinstance(value, list | tuple):
        return [_plain(v, _join(path, i)) for i, v in enumerate(value)]
    if isinstance(value, Mapping):
        return {str(k): _plain(v, _join(path, k)) for k, v in value.items()}
    raise _Fail(path, f"unsupported value {_show(value)}")


def _convert_tagged(value: Any, options: tuple[Any, ...], path: str) -> Any:
    if not isinstance(value, Mapping):
        raise _Fail(path, f"expected a mapping, got {_show(value)}")
    tags = {_tag_of(o): o for o in options}
    fields = {t[0] for t in tags if t is not None}
    if len(fields) != 1 or None in tags:
        raise TypeError(f"union at {path} has no common Literal tag")
    tag_field = fields.pop()
    if tag_field not in value:
        # Without the tag, the union's first variant is the default (backend: sim, model: fopdt).
        return _convert_dataclass(value, options[0], path)
    tag = value.get(tag_field)
    for (_, tag_value), cls in tags.items():  # type: ignore[misc]
        if tag == tag_value:
            return _convert_dataclass(value, cls, path)
    choices = ", ".join(t[1] for t in tags if t is not None)
    raise _Fail(_join(path, tag_field), f"expected one of {choices}, got {_show(tag)}")


def _convert_dataclass(value: Any, cls: type, path: str) -> Any:
    if value is None:
        value = {}
    if not isinstance(value, Mapping):
        raise _Fail(path, f"expected a mapping, got {_show(value)}")
    hints = _hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    for key in value:
        if key not in fields:
            known = ", ".join(fields)
            raise _Fail(_join(path, key), f"unknown key (known keys: {known})")
    kwargs = {}
    for name, f in fields.items():
        if name in value:
            kwargs[name] = _convert(value[name], hints[name], _join(path, name), f.metadata)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise _Fail(_join(path, name), "missing required key")
    obj = cls(**kwargs)
    check = getattr(obj, "check", None)
    if callable(check):
        try:
            check()
        except ValueError as exc:
            raise _Fail(path, str(exc)) from None
    return obj


def load(cls: type[T], data: Any, *, file: str | None = None, prefix: str = "") -> T:
    """Build ``cls`` from parsed data; raise ConfigError naming the file and key path."""
    try:
        return typing.cast(T, _convert_dataclass(data, cls, prefix))
    except _Fail as fail:
        raise ConfigError(fail.message, file=file, key=fail.path or None) from None


def replace(obj: T, changes: Mapping[str, Any], *, source: str) -> T:
    """Return a copy of dataclass ``obj`` with ``changes`` applied and checked again."""
    data = to_plain(obj)
    assert isinstance(data, dict)
    data.update(changes)
    return load(type(obj), data, file=source)


def to_plain(obj: Any) -> Any:
    """Dataclasses -> dicts/lists, for storing the resolved config in a log."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple | list):
        return [to_plain(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_plain(v) for k, v in obj.items()}
    return obj
