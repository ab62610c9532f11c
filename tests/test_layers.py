"""The package's layer rules (docs/architecture.md), checked on every module's imports.

Every import counts: top-level, inside functions, and type-only (``if TYPE_CHECKING:``).
The parts are the sub-packages of ``tankctl``; a rule forbids an edge from one part to
another (or to one module of another).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "tankctl"

# The HAL's backends (the Rig implementations and what only they use). Their models
# (plants, sensor chain, fault schedules) are plain numerics that batch may share.
BACKENDS = ("tankctl.hal.sim.rig", "tankctl.hal.sim.register", "tankctl.hal.daqmx")
LOOP = ("tankctl.runtime.loop",)

# part -> (only these parts may be imported | None, these modules/parts never)
RULES: dict[str, tuple[set[str] | None, tuple[str, ...]]] = {
    "core": ({"core"}, ()),
    "laws": ({"core", "laws"}, ()),
    "config": ({"core", "config", "laws"}, ()),
    "hal": ({"core", "config", "hal"}, ()),
    # The control elements (derivative filter, setpoint path, Smith predictor) run the
    # sim plants' FOPDT discretisation, so they may use the HAL's models, not its backends.
    "control": ({"core", "config", "laws", "hal", "control"}, BACKENDS),
    "log": ({"core", "log"}, ()),
    "analysis": (None, (*BACKENDS, *LOOP, "tankctl.cli", "tankctl.console")),
    # batch runs the elements' array forms (laws, control, hal.sim models), not the runtime.
    "batch": (None, (*BACKENDS, "tankctl.runtime", "tankctl.cli", "tankctl.console")),
    "runtime": (None, ("tankctl.console", "tankctl.cli")),
    "console": (None, ("tankctl.cli",)),
    "experiments": (None, ("tankctl.cli", "tankctl.console")),
    # The Python API drives the runtime as the command line does, without its screen half.
    "api": (None, ("tankctl.cli", "tankctl.console")),
}
TOP_LEVEL_ALLOWED = {"__init__.py", "__main__.py"}


def module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imported_modules(path: Path) -> list[tuple[int, str]]:
    """Every tankctl module this file imports (absolute or relative), with its line."""
    tree = ast.parse(path.read_text(), filename=str(path))
    this = module_name(path)
    package = this if path.name == "__init__.py" else this.rpartition(".")[0]
    found: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                mod = ".".join([*base, node.module] if node.module else base)
            else:
                mod = node.module or ""
            # ``from tankctl.hal import sim`` imports the module tankctl.hal.sim.
            found += [(node.lineno, f"{mod}.{a.name}") for a in node.names]
            found.append((node.lineno, mod))
    return [(line, m) for line, m in found if m == "tankctl" or m.startswith("tankctl.")]


def part_of(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def is_module(name: str) -> bool:
    rel = Path(*name.split(".")[1:])
    return (PACKAGE / rel).with_suffix(".py").is_file() or (PACKAGE / rel).is_dir()


def violations(root: Path = PACKAGE) -> list[str]:
    bad = []
    for path in sorted(root.rglob("*.py")):
        src = module_name(path)
        src_part = part_of(src)
        for line, target in imported_modules(path):
            if target != "tankctl" and not is_module(target):
                continue  # ``from tankctl.x import SomeName``: the module edge is listed too
            dst_part = part_of(target)
            where = f"{path.relative_to(root.parent)}:{line}: {src} imports {target}"
            if dst_part == "cli" and src_part not in ("cli", "") and src != "tankctl.__main__":
                bad.append(f"{where} (nothing imports the cli)")
                continue
            if dst_part == src_part:
                continue
            if target == "tankctl" and src_part:
                bad.append(f"{where} (parts import the part they need, not the package)")
                continue
            allowed, never = RULES.get(src_part, (None, ()))
            if allowed is not None and dst_part not in allowed:
                bad.append(f"{where} ({src_part} may import only {sorted(allowed)})")
            elif any(target == n or target.startswith(n + ".") for n in never):
                bad.append(f"{where} ({src_part} never imports {target})")
    return bad


def test_no_forbidden_imports() -> None:
    assert violations() == []


def test_top_level_holds_only_the_entry_points() -> None:
    loose = sorted(p.name for p in PACKAGE.glob("*.py") if p.name not in TOP_LEVEL_ALLOWED)
    assert loose == []
    for child in PACKAGE.iterdir():
        if child.is_dir() and child.name != "__pycache__":
            assert (child / "__init__.py").is_file(), f"{child.name} is not a package"


@pytest.mark.parametrize(
    ("part", "source", "reason"),
    [
        ("hal", "from tankctl.laws.base import clamp\n", "hal may import only"),
        ("log", "from tankctl.runtime.clock import Clock\n", "log may import only"),
        ("core", "import tankctl.config\n", "core may import only"),
        (
            "runtime",
            "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
            "    from tankctl.console.live import ConsoleDriver\n",
            "runtime never imports",
        ),
        ("batch", "def f():\n    from tankctl.hal.sim.rig import SimRig\n", "never imports"),
        ("analysis", "from tankctl.cli.main import main\n", "nothing imports the cli"),
    ],
)
def test_a_forbidden_import_is_caught(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, part: str, source: str, reason: str
) -> None:
    # A copy of the package with one bad module added: the checker must name it.
    import shutil

    copy = tmp_path / "tankctl"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    (copy / part / "_intruder.py").write_text(source)
    monkeypatch.setattr(__import__(__name__), "PACKAGE", copy)
    found = violations(copy)
    assert len(found) == 1, found
    assert f"tankctl.{part}._intruder" in found[0] and reason in found[0]
