"""Where a run's code came from: the package version and the git commit, if any."""

from __future__ import annotations

import subprocess
from pathlib import Path

__version__ = "0.1.0"
"""The one definition of the version (pyproject reads it from here)."""


def git_commit() -> str:
    """The commit of the checkout tankctl runs from, or "" (an installed wheel, no git)."""
    root = Path(__file__).resolve().parents[2]
    try:
        out = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=2,
            check=False,
        )
        return out.stdout.strip() if out.returncode == 0 else ""
    except (OSError, subprocess.SubprocessError):
        return ""
