"""Writing a calibration back into a rig file without disturbing the rest of it.

A YAML round trip through a parser would drop the comments that document the
wiring and the choices in the file. So only the two value lines of the
top-level ``scaling:`` block are rewritten (their trailing comments kept); every
other byte of the file stays as it was. Before anything is written, the new text
is parsed and checked to load as the same rig with only the scaling changed. The
previous file is kept as ``<name>.yaml.bak`` and the new one replaces it
atomically.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from tankctl.config import RigConfig, Scaling, typedload
from tankctl.core.errors import ConfigError

_TOP_KEY = re.compile(r"^[^\s#][^:]*:")
_SCALING = re.compile(r"^scaling:\s*(#.*)?$")


def _value_line(key: str) -> re.Pattern[str]:
    return re.compile(rf"^(?P<indent>\s+){key}:(?P<gap>\s*)[^\s#]+(?P<rest>\s*(#.*)?)$")


def _is_value(line: str) -> bool:
    body = line.strip()
    return bool(body) and not body.startswith("#")


def format_scaling(scaling: Scaling) -> tuple[str, str]:
    # 6 significant digits of gain, 0.1 mV of offset: far below the 12-bit LSB (4.9 mV).
    return f"{scaling.gain:.6g}", f"{scaling.offset_v:.4f}"


def with_scaling(text: str, scaling: Scaling) -> str:
    """``text`` (a rig file) with the scaling block's gain and offset_v replaced."""
    gain_s, offset_s = format_scaling(scaling)
    lines = text.splitlines(keepends=True)
    start = next((i for i, line in enumerate(lines) if _SCALING.match(line.rstrip("\n"))), None)
    if start is None:
        if any(line.startswith("scaling:") for line in lines):
            raise ConfigError("scaling is not a block mapping (write it as 'scaling:' + lines)")
        tail = "" if not lines or lines[-1].endswith("\n") else "\n"
        return text + f"{tail}scaling:\n  gain: {gain_s}\n  offset_v: {offset_s}\n"
    end = start + 1
    while end < len(lines) and not _TOP_KEY.match(lines[end]):
        end += 1
    block = lines[start + 1 : end]
    indent = "  "
    for key, value in (("gain", gain_s), ("offset_v", offset_s)):
        pattern = _value_line(key)
        for i, line in enumerate(block):
            body = line.rstrip("\r\n")
            m = pattern.match(body)
            if m:
                indent = m["indent"]
                newline = line[len(body) :]
                block[i] = f"{m['indent']}{key}:{m['gap'] or ' '}{value}{m['rest']}{newline}"
                break
        else:
            # Missing key: add it right after the last value line of the block.
            last = max(
                (i for i, ln in enumerate(block) if ln[:1].isspace() and _is_value(ln)),
                default=-1,
            )
            block.insert(last + 1, f"{indent}{key}: {value}\n")
    return "".join(lines[: start + 1] + block + lines[end:])


def write_scaling(path: Path, old: RigConfig, scaling: Scaling) -> Scaling:
    """Rewrite ``path``'s scaling; returns the scaling as written (rounded)."""
    import yaml

    text = path.read_text(encoding="utf-8")
    new_text = with_scaling(text, scaling)
    written = typedload.load(RigConfig, yaml.safe_load(new_text), file=str(path))
    expected = typedload.to_plain(old)
    expected["scaling"] = typedload.to_plain(written.scaling)
    if typedload.to_plain(written) != expected:
        raise ConfigError(
            "rewriting the scaling block would change more than scaling", file=str(path)
        )
    backup = path.with_name(path.name + ".bak")
    backup.write_text(text, encoding="utf-8")
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(new_text, encoding="utf-8")
    os.replace(tmp, path)
    return written.scaling
