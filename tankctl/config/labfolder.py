"""A lab folder: an editable copy of the shipped rig files, profiles, gain sets and
models that a lab keeps (and calibrates) under version control (``tankctl init``).

tankctl looks in the working directory first (``./hardware``, ``./config``), so
commands run inside the folder use its files.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from tankctl.config.files import shipped_dir
from tankctl.core.errors import UsageError

__all__ = ["LAB_FILES", "init_lab"]

LAB_FILES = ("hardware", "config/gains", "config/profiles", "config/models")
"""What a lab folder gets from the shipped defaults. Not ``config/run.yaml``: without
one, the defaults follow the installed tankctl (add one to fix them for the lab)."""

README = """# Lab folder

Made by `tankctl init` (tankctl {version}). Run tankctl commands from this folder: it
looks in `./hardware` and `./config` first, then the user config folder, then the files
shipped with tankctl (`tankctl paths` prints the order).

- `hardware/lab-tank.yaml`: the lab rig (NI-DAQmx channels, scaling, limits, alarms).
  Calibrate it with `tankctl check --rig lab-tank --calibrate`; keep it under version
  control. `hardware/sim.yaml` is the virtual tank.
- `config/gains/`: gain sets (`--gains NAME`), `config/profiles/`: experiment profiles
  (`--profile NAME`), `config/models/`: identified plant models.
- `config/run.yaml` (optional): defaults for flags, e.g. `gains: paper`, and
  `log_dir:` for where runs go (default `runs/` in the working directory).

Try: `tankctl check --rig sim`, then
`tankctl run --setpoint 40 --speed max --duration 600 --no-console`.
"""


def init_lab(folder: Path) -> list[Path]:
    """Write a lab folder at ``folder`` (created if missing); returns the files written.
    Refuses (one line, nothing written) if any of them exists already."""
    source = shipped_dir()
    plan: list[tuple[Path, Path]] = []
    for part in LAB_FILES:
        for src in sorted((source / part).glob("*")):
            if src.is_file() and src.suffix in (".yaml", ".yml", ".md"):
                plan.append((src, folder / part / src.name))
    if not plan:
        raise UsageError(f"tankctl's shipped files are missing (looked in {source})")
    readme = folder / "README.md"
    existing = [str(dst) for _, dst in plan if dst.exists()]
    if readme.exists():
        existing.append(str(readme))
    if existing:
        more = f" (and {len(existing) - 1} more)" if len(existing) > 1 else ""
        raise UsageError(f"{existing[0]} exists already{more}: nothing written")
    if folder.exists() and not folder.is_dir():
        raise UsageError(f"{folder} is not a folder")
    from tankctl.core.provenance import __version__

    written = []
    try:
        for src, dst in plan:
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, dst)
            written.append(dst)
        readme.write_text(README.format(version=__version__), encoding="utf-8")
    except OSError as exc:
        raise UsageError(f"{folder}: cannot write: {exc.strerror}") from None
    written.append(readme)
    return written
