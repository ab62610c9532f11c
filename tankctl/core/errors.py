"""Every error tankctl raises on purpose. Each carries the exit code it ends with.

Exit codes (docs/cli.md): 0 done, 1 runtime fault, 2 usage or config error,
130 interrupted.
"""

from __future__ import annotations

EXIT_OK = 0
EXIT_FAULT = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


class TankctlError(Exception):
    """Base class: a one-line message meant for the operator."""

    exit_code = EXIT_FAULT


class UsageError(TankctlError):
    """A bad flag or a bad combination of flags."""

    exit_code = EXIT_USAGE


class ConfigError(TankctlError):
    """A configuration file (or value) is invalid. Names the file and key path."""

    exit_code = EXIT_USAGE

    def __init__(self, message: str, *, file: str | None = None, key: str | None = None):
        self.file = file
        self.key = key
        self.detail = message
        where = ": ".join(p for p in (file, key) if p)
        super().__init__(f"{where}: {message}" if where else message)


class RigError(TankctlError):
    """The rig (hardware or virtual) failed."""


class RigUnavailableError(RigError):
    """The rig cannot be opened at all (driver missing, device absent): nothing was driven."""

    exit_code = EXIT_USAGE


class ReadError(RigError):
    """A read of the level failed."""


class WriteError(RigError):
    """A write of the pump output failed."""


class LogError(TankctlError):
    """The MCAP log cannot be written."""


class LogPathError(LogError):
    """The log path is unusable; found before the rig is opened."""

    exit_code = EXIT_USAGE
