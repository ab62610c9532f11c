"""``tankctl paths``: where named files are looked up, in order, and what each folder
holds; where runs are written."""

from __future__ import annotations

import argparse
from typing import Any

FOLDERS = (
    ("hardware", "rigs"),
    ("config/gains", "gain sets"),
    ("config/profiles", "profiles"),
    ("config/models", "models"),
)


def register(sub: Any) -> None:
    p = sub.add_parser(
        "paths",
        help="where rigs, gain sets and profiles are looked up, and where runs go",
        description="Named files (--rig NAME, --gains NAME, --profile NAME) are looked up in "
        "this order: an explicit path (anything with a / or ending .yaml), the lab folder "
        "(the current directory's hardware/ and config/), the user config folder "
        "($TANKCTL_HOME, else the platform's), then the files shipped with tankctl.",
    )
    p.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    from pathlib import Path

    from tankctl.config.files import labelled_roots, load_run_config

    print("Named files are looked up in this order (after an explicit path):")
    for i, root in enumerate(labelled_roots(), 1):
        state = "" if root.path.is_dir() else "  (does not exist)"
        print(f"  {i}. {root.label}: {root.path}{state}")
        for folder, what in FOLDERS:
            names = sorted(p.stem for p in (root.path / folder).glob("*.yaml"))
            if names:
                print(f"       {folder + '/':17} {what}: {', '.join(names)}")
    run, run_path = load_run_config(None)
    where = f"from {run_path}" if run_path else "built-in default"
    print(f"Run config: {run_path or 'none (built-in defaults)'}")
    print(f"Runs are written to: {Path(run.log_dir).resolve()} (log_dir, {where}; --log-dir)")
    return 0
