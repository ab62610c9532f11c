"""The README and docs/ stay readable and their links resolve (docs/architecture.md).

Every relative Markdown link in README.md and docs/*.md must name a file in the
repository, and a ``#fragment`` must name a heading of the target page (GitHub's
anchor rules). The README stays short, carries the test command that .ci/run runs,
and nothing cites a file outside the repository.
"""

from __future__ import annotations

import re
import unicodedata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README_MAX_LINES = 250

_FENCE = re.compile(r"^(```|~~~)")
_CODE_SPAN = re.compile(r"(`+)(?:(?!\1).)+?\1")
_LINK = re.compile(r"\[(?:[^\[\]]|\[[^\[\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")
_EXTERNAL = ("http://", "https://", "mailto:", "ftp://")


def doc_files(root: Path = ROOT) -> list[Path]:
    return [root / "README.md", *sorted((root / "docs").glob("*.md"))]


def _prose_lines(text: str) -> list[tuple[int, str]]:
    """(line number, line without code spans), fenced code blocks left out."""
    lines, fenced = [], False
    for number, line in enumerate(text.splitlines(), start=1):
        if _FENCE.match(line.lstrip()):
            fenced = not fenced
            continue
        if not fenced:
            lines.append((number, _CODE_SPAN.sub("", line)))
    return lines


def slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces to '-'."""
    text = _CODE_SPAN.sub(lambda m: m.group(0).strip("`"), heading).lower()
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)  # a link in a heading: its text
    kept = "".join(
        ch for ch in text if ch in " -_" or unicodedata.category(ch)[0] in ("L", "M", "N")
    )
    return kept.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    found: set[str] = set()
    seen: dict[str, int] = {}
    fenced = False
    for line in path.read_text(encoding="utf-8").splitlines():
        if _FENCE.match(line.lstrip()):
            fenced = not fenced
            continue
        match = None if fenced else _HEADING.match(line)
        if match:
            base = slug(match.group(2))
            n = seen.get(base, 0)
            seen[base] = n + 1
            found.add(base if n == 0 else f"{base}-{n}")
    return found


def broken_links(path: Path, root: Path = ROOT) -> list[str]:
    """Every relative link in ``path`` that does not resolve, as 'file:line: target: why'."""
    problems = []
    text = path.read_text(encoding="utf-8")
    rel = path.relative_to(root)
    for number, line in _prose_lines(text):
        for target in _LINK.findall(line):
            if target.startswith(_EXTERNAL):
                continue
            file_part, _, fragment = target.partition("#")
            dest = (path.parent / file_part).resolve() if file_part else path
            where = f"{rel}:{number}: {target}"
            if root.resolve() not in (dest, *dest.parents):
                problems.append(f"{where}: outside the repository")
            elif not dest.exists():
                problems.append(f"{where}: no such file")
            elif fragment and dest.suffix == ".md" and fragment not in anchors(dest):
                problems.append(f"{where}: no heading with that anchor")
    return problems


@pytest.mark.parametrize("path", doc_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves(path: Path) -> None:
    assert broken_links(path) == []


def test_the_checker_finds_a_missing_file_a_bad_anchor_and_an_escape(tmp_path: Path) -> None:
    repo = tmp_path / "repo"
    (repo / "docs").mkdir(parents=True)
    (repo / "docs" / "a.md").write_text(
        "# Page A\n\n## The `run` flags: all of them\n", encoding="utf-8"
    )
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "elsewhere" / "notes.md").write_text("# x\n", encoding="utf-8")
    readme = repo / "README.md"
    readme.write_text(
        "[ok](docs/a.md) [ok too](docs/a.md#the-run-flags-all-of-them) [web](https://x.org)\n"
        "`[not a link](nowhere.md)`\n"
        "```\n[in a fence](nowhere.md)\n```\n"
        "[gone](docs/b.md) [bad anchor](docs/a.md#flags) [out](../elsewhere/notes.md)\n",
        encoding="utf-8",
    )
    assert broken_links(readme, root=repo) == [
        "README.md:6: docs/b.md: no such file",
        "README.md:6: docs/a.md#flags: no heading with that anchor",
        "README.md:6: ../elsewhere/notes.md: outside the repository",
    ]


def test_slug_follows_github() -> None:
    assert slug("`tankctl analyze RUN.mcap [--json]`") == "tankctl-analyze-runmcap---json"
    assert slug("Crash safety: the supervisor") == "crash-safety-the-supervisor"
    assert slug("Paper gains vs tuned gains") == "paper-gains-vs-tuned-gains"


def test_readme_is_short() -> None:
    lines = (ROOT / "README.md").read_text(encoding="utf-8").count("\n")
    assert lines <= README_MAX_LINES, f"README.md has {lines} lines; move detail into docs/"


def test_readme_carries_the_ci_test_command_verbatim() -> None:
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    marker = next(i for i, line in enumerate(ci) if "test command, verbatim" in line)
    command = ci[marker + 1].strip()
    assert command.startswith("python3 -m venv")
    assert command in (ROOT / "README.md").read_text(encoding="utf-8")


def test_nothing_cites_a_file_outside_the_repository() -> None:
    forbidden = ("SPEC" + " §", "../" + "shared")
    files = [
        *doc_files(),
        *(p for folder in ("tankctl", "tests", "scripts") for p in (ROOT / folder).rglob("*.py")),
        *(ROOT / "config").rglob("*.yaml"),
        *(ROOT / "hardware").glob("*"),
    ]
    hits = [
        f"{p.relative_to(ROOT)}:{n}"
        for p in files
        if p.is_file()
        for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), start=1)
        if any(f in line for f in forbidden)
    ]
    assert hits == []


# A repo path as the docs name it: a top-level folder of the repository, then a file or
# folder (``tankctl/laws/ntsmc.py``, ``config/gains/``, ``scripts/bench.py``). Placeholders
# (``<law>``, ``*``, ``{…}``, ``NAME``) name a family, not one path, and are not checked.
_ROOTS = ("tankctl", "docs", "tests", "scripts", "config", "hardware", "examples", ".ci")
_PATH = re.compile(
    r"(?<![\w./-])(?:\.\./)?((?:" + "|".join(re.escape(r) for r in _ROOTS) + r")/[\w./-]*[\w/])"
)
_PLACEHOLDER = re.compile(r"[<>*{}]|/[A-Z_]+(?:\.|/|$)")
# Named in the docs on purpose, but not files of the repository:
NOT_IN_REPO = {
    "tankctl/data/": "in the installed package only (setup.py copies config/ and hardware/ there)",
    "config/gains/x.yaml": "the file name in an example error message",
}


def named_paths(path: Path) -> list[tuple[int, str]]:
    """(line, repo path) for every repo path named in a doc, code and links included."""
    found = []
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        for m in _PATH.finditer(line):
            name = m.group(1).rstrip(".")
            tail = line[m.end(1) : m.end(1) + 1]
            if (tail and tail in "<*{") or _PLACEHOLDER.search(name):
                continue
            found.append((number, name))
    return found


def test_every_repo_path_named_in_the_docs_exists() -> None:
    missing = []
    for doc in doc_files():
        base = doc.parent
        for number, name in named_paths(doc):
            if name in NOT_IN_REPO:
                continue
            if not ((ROOT / name).exists() or (base / name).exists()):
                missing.append(f"{doc.relative_to(ROOT)}:{number}: {name}")
    assert not missing, "paths named in the docs that do not exist:\n  " + "\n  ".join(missing)


def test_the_path_check_finds_a_missing_path(tmp_path: Path) -> None:
    doc = tmp_path / "x.md"
    doc.write_text("see `tankctl/model_gains.py` and tankctl/laws/<law>.py, docs/a.md.\n")
    assert named_paths(doc) == [(1, "tankctl/model_gains.py"), (1, "docs/a.md")]
