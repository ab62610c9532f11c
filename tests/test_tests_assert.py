"""Every test function checks something: a test that cannot fail is not a test.

A test "checks" when its body (or a helper it calls, defined in the same file or in a
tests/ helper module) holds an ``assert``, a ``pytest.raises``/``warns``/``fail``, or a call
to a function whose name says it checks (check, assert, expect, verify, must). The few
tests whose check is elsewhere by design are in ``ALLOWED``, each with its reason.
"""

from __future__ import annotations

import ast
from pathlib import Path

TESTS = Path(__file__).resolve().parent
Functions = dict[str, ast.FunctionDef | ast.AsyncFunctionDef]

CHECK_WORDS = ("check", "assert", "expect", "verify", "must", "fails", "refuse")
PYTEST_CHECKS = {"raises", "warns", "fail", "deprecated_call"}

ALLOWED: dict[str, str] = {
    "test_config.py::test_yaml_reader_never_raises_anything_but_config_error": (
        "a no-raise fuzz: any exception but ConfigError escapes and fails it"
    ),
}


def _called_name(node: ast.Call) -> str:
    f = node.func
    if isinstance(f, ast.Name):
        return f.id
    if isinstance(f, ast.Attribute):
        return f.attr
    return ""


def _is_pytest_check(node: ast.Call) -> bool:
    f = node.func
    return (
        isinstance(f, ast.Attribute)
        and f.attr in PYTEST_CHECKS
        and isinstance(f.value, ast.Name)
        and f.value.id == "pytest"
    )


def _functions(tree: ast.Module) -> dict[str, ast.FunctionDef | ast.AsyncFunctionDef]:
    out: dict[str, ast.FunctionDef | ast.AsyncFunctionDef] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            out.setdefault(node.name, node)
    return out


def _helpers() -> dict[str, ast.FunctionDef | ast.AsyncFunctionDef]:
    """Functions of tests/ modules that are not test files (mcap_check.py, logged.py …)."""
    out: dict[str, ast.FunctionDef | ast.AsyncFunctionDef] = {}
    for path in sorted(TESTS.glob("*.py")):
        if not path.name.startswith("test_"):
            out.update(_functions(ast.parse(path.read_text(encoding="utf-8"))))
    return out


def checks(fn: ast.AST, known: Functions, seen: set[str]) -> bool:
    """True when ``fn`` (or what it calls among ``known``) holds a check."""
    for node in ast.walk(fn):
        if isinstance(node, ast.Assert):
            return True
        if isinstance(node, ast.Call):
            if _is_pytest_check(node):
                return True
            name = _called_name(node)
            if any(word in name.lower() for word in CHECK_WORDS):
                return True
            if name in known and name not in seen:
                seen.add(name)
                if checks(known[name], known, seen):
                    return True
    return False


def silent_tests(path: Path, helpers: Functions) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    known = {**helpers, **_functions(tree)}
    found = []
    for name, fn in _functions(tree).items():
        if name.startswith("test_") and not checks(fn, known, {name}):
            found.append(f"{path.name}::{name}")
    return found


def test_every_test_function_checks_something() -> None:
    helpers = _helpers()
    silent = [
        t
        for path in sorted(TESTS.glob("test_*.py"))
        for t in silent_tests(path, helpers)
        if t not in ALLOWED
    ]
    assert not silent, "test functions that assert nothing:\n  " + "\n  ".join(silent)


def test_allow_list_names_only_tests_that_exist() -> None:
    helpers = _helpers()
    names = {
        f"{p.name}::{n}"
        for p in TESTS.glob("test_*.py")
        for n in _functions(ast.parse(p.read_text(encoding="utf-8")))
    }
    stale = [t for t in ALLOWED if t not in names]
    assert not stale, f"ALLOWED names tests that are gone: {stale}"
    assert helpers  # the helper modules were found, so calls into them are followed


def test_the_check_finds_a_test_that_asserts_nothing(tmp_path: Path) -> None:
    p = tmp_path / "test_sample.py"
    p.write_text(
        "import pytest\n"
        "def helper(x):\n    assert x\n"
        "def test_silent():\n    x = 1\n    if x:\n        pass\n"
        "def test_asserts():\n    assert 1\n"
        "def test_via_helper():\n    helper(1)\n"
        "def test_raises():\n    with pytest.raises(ValueError):\n        int('x')\n"
        "def test_named():\n    check_things()\n",
        encoding="utf-8",
    )
    assert silent_tests(p, {}) == ["test_sample.py::test_silent"]
