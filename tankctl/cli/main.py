"""``tankctl`` command line. Each subcommand lives in ``tankctl.cli.commands.<name>`` with
``register(subparsers)`` and ``main(args) -> exit code``; heavy imports stay inside
``main`` so ``tankctl --help`` starts fast.

Errors are one line on stderr: ``tankctl run: --period: expected ...`` and exit 2.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Callable, Sequence
from typing import NoReturn

from tankctl.core.errors import EXIT_USAGE, TankctlError
from tankctl.core.provenance import __version__

COMMANDS = (
    "run",
    "devices",
    "check",
    "analyze",
    "compare",
    "plot",
    "identify",
    "reproduce",
    "replay",
    "tune",
    "sweep",
    "study",
    "log",
    "bench",
    "export",
    "paths",
    "init",
)


class OneLineParser(argparse.ArgumentParser):
    """argparse prints usage plus the error; an operator needs the one line that matters."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="tankctl",
        description="Real-time control of the level-tank rig (virtual tank or NI-DAQmx).",
        epilog="Named rigs, gain sets and profiles are looked up in the lab folder (./hardware, "
        "./config), the user config folder, then the shipped defaults: tankctl paths. "
        "Start a lab folder with tankctl init DIR.",
    )
    parser.add_argument("--version", action="version", version=f"tankctl {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    for name in COMMANDS:
        module = importlib.import_module(f"tankctl.cli.commands.{name.replace('-', '_')}")
        module.register(sub)
    return parser


def report_errors(command: str, body: Callable[[], int]) -> int:
    """Run ``body``; a tankctl error or Ctrl-C becomes one line and its exit code."""
    try:
        return body()
    except TankctlError as exc:
        print(f"tankctl {command}: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print(f"tankctl {command}: interrupted", file=sys.stderr)
        return 130


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)  # `run` re-runs it supervised
    if not getattr(args, "command", None):
        parser.print_help()
        return EXIT_USAGE
    try:
        return report_errors(args.command, lambda: int(args.handler(args)))
    except BrokenPipeError:
        # `tankctl analyze ... | head`: the reader left; no traceback, and none at exit.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
