"""``tankctl init [DIR]``: write an editable lab folder (rig files, profiles, gain sets,
models, a README) from the shipped defaults."""

from __future__ import annotations

import argparse
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "init",
        help="write an editable lab folder (rig files, profiles, gain sets, README)",
        description="Copy the shipped rig files (hardware/), gain sets, profiles and models "
        "(config/) into DIR, with a README, so a lab keeps its own calibrated files under "
        "version control. tankctl commands run inside DIR use them first. Never overwrites.",
        epilog="Exit codes: 0 written, 2 a file exists already or DIR is not writable.",
    )
    p.add_argument("dir", nargs="?", default=".", metavar="DIR", help="folder (default: .)")
    p.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    from pathlib import Path

    from tankctl.config.labfolder import init_lab

    folder = Path(args.dir)
    written = init_lab(folder)
    print(
        f"wrote {len(written)} files to {folder}/: "
        + ", ".join(sorted({str(p.relative_to(folder).parts[0]) for p in written}))
    )
    cd = "" if args.dir == "." else f"cd {folder} && "
    print(f"next: {cd}tankctl check --rig sim   (tankctl paths shows the search order)")
    return 0
