"""The control laws by name, in a module with no imports so the command line's
``--controller`` choices cost nothing at ``tankctl --help``."""

LAWS = ("ntsmc", "tsmc", "smc", "pid", "smcr")
