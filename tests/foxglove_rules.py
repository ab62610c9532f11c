"""The rules the JSON Schema parser of Foxglove Studio and Lichtblick applies to a
``jsonschema`` channel before it can show a single message of it (their
``parseJsonSchema``, rewritten here as a checker): the root and every nested
object is ``"type": "object"`` with a ``properties`` map; every property has
exactly one type among boolean, string, number, integer, object, array (no
``null``, no list of types); array items one of boolean, string, number,
integer, object; strings carry no contentEncoding but base64.

``datatypes`` returns what the viewer would build (type name -> fields), so a
test can also check that the plotted fields come out as float64."""

from __future__ import annotations

from typing import Any

_SCALARS = {"boolean": "bool", "string": "string", "number": "float64", "integer": "float64"}


class FoxgloveSchemaError(ValueError):
    pass


def datatypes(schema: dict[str, Any], name: str = "root") -> dict[str, dict[str, str]]:
    out: dict[str, dict[str, str]] = {}
    _object(schema, name, [], out)
    return out


def _object(schema: Any, name: str, path: list[str], out: dict[str, dict[str, str]]) -> None:
    if not isinstance(schema, dict) or schema.get("type") != "object":
        got = schema.get("type") if isinstance(schema, dict) else schema
        raise FoxgloveSchemaError(f'expected "type": "object" for {name}, got {got!r}')
    props = schema.get("properties")
    if not isinstance(props, dict):  # Object.entries(undefined) throws in the viewer
        raise FoxgloveSchemaError(f"object {'.'.join(path) or name} has no properties")
    fields: dict[str, str] = {}
    for field, sub in props.items():
        where = ".".join([*path, field])
        if "oneOf" in sub:
            if not all(isinstance(a.get("const"), int | float) for a in sub["oneOf"]):
                raise FoxgloveSchemaError(f"{where}: oneOf alternatives must be numbers")
            fields[field] = "uint32"
            continue
        kind = sub.get("type")
        if isinstance(kind, str) and kind in _SCALARS:
            if kind == "string" and sub.get("contentEncoding") not in (None, "base64"):
                raise FoxgloveSchemaError(f"{where}: contentEncoding {sub['contentEncoding']!r}")
            fields[field] = _SCALARS[kind]
        elif kind == "object":
            _object(sub, f"{name}.{field}", [*path, field], out)
            fields[field] = f"{name}.{field}"
        elif kind == "array":
            item = sub.get("items")
            item_kind = item.get("type") if isinstance(item, dict) else None
            if isinstance(item_kind, str) and item_kind in _SCALARS:
                if item_kind == "string" and item.get("contentEncoding") is not None:
                    raise FoxgloveSchemaError(f"{where}: contentEncoding in array items")
                fields[field] = _SCALARS[item_kind] + "[]"
            elif item_kind == "object":
                _object(item, f"{name}.{field}", [*path, field], out)
                fields[field] = f"{name}.{field}[]"
            else:
                raise FoxgloveSchemaError(f"unsupported type {item_kind!r} for array {where}")
        else:
            raise FoxgloveSchemaError(f"unsupported type {kind!r} for {where}")
    out[name] = fields
