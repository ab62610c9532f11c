"""``tankctl`` command line. Each subcommand lives in ``tankctl.cli.commands.<name>`` with
``register(subparsers)`` and ``main(args) -> exit code``; heavy imports stay inside
``main`` so ``tankctl --help`` starts fast.

Errors are one line on stderr: ``tankctl run: --period: expected ...`` and exit 2.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import importlib
import os
import sys
from collections.abc import Callable, Sequence
from typing import NoReturn

from tankctl.core.errors import EXIT_FAULT, EXIT_USAGE, TankctlError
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
    """Run ``body``; a tankctl error, an I/O failure or Ctrl-C becomes one line and its
    exit code (2 for a name no file system takes, 1 for other I/O failures)."""
    try:
        return body()
    except TankctlError as exc:
        print(f"tankctl {command}: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print(f"tankctl {command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        raise  # main's: the reader of our output left
    except OSError as exc:
        print(f"tankctl {command}: {io_line(exc)}", file=sys.stderr)
        return EXIT_USAGE if exc.errno == errno.ENAMETOOLONG else EXIT_FAULT


def io_line(exc: OSError) -> str:
    """One line for an I/O failure: what failed on which file, never a traceback."""
    what = exc.strerror or type(exc).__name__
    if exc.errno == errno.ENAMETOOLONG:
        what = "a path component is longer than the file system takes (255 bytes)"
    name = exc.filename
    if isinstance(name, str | bytes) and len(name) > 80:
        name = f"{os.fsdecode(name)[:60]}…"
    return f"{name}: {what}" if name else what


def _working_folder_error() -> str | None:
    """The working folder is gone (deleted under the shell): every relative path fails."""
    try:
        os.getcwd()
    except FileNotFoundError:
        return "the working folder no longer exists (deleted?): cd to a folder that does"
    except OSError as exc:
        return f"the working folder cannot be read: {exc.strerror}"
    return None


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)  # `run` re-runs it supervised
    if not getattr(args, "command", None):
        parser.print_help()
        return EXIT_USAGE
    gone = _working_folder_error()
    if gone is not None:
        print(f"tankctl {args.command}: {gone}", file=sys.stderr)
        return EXIT_USAGE
    try:
        return report_errors(args.command, lambda: int(args.handler(args)))
    except BrokenPipeError:
        # `tankctl analyze ... | head`: the reader left; no traceback, and none at exit.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    finally:
        _quiet_stdout_at_exit()


def _quiet_stdout_at_exit() -> None:
    """Standard output that cannot be written (``> /dev/full``): what is still buffered
    would fail again at exit with a traceback of its own; the one line was said."""
    try:
        sys.stdout.flush()
    except OSError:
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())


if __name__ == "__main__":
    raise SystemExit(main())
