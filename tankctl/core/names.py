"""The names tankctl knows things by, each listed once: the control laws and the fault
kinds of the virtual tank (with their help text and the values they take).

A module with no imports, so the command line's choices cost nothing at ``--help``.
"""

LAWS = ("ntsmc", "tsmc", "smc", "pid", "smcr")
"""The built-in control laws, by the name ``--controller`` takes."""

FAULT_HELP = {
    "open_wire": "loop current 0 mA (AI reads -1.25 V)",
    "over_range": "loop current above 21 mA (value: mA, default 22)",
    "stuck": "AI value frozen at its value when the fault starts",
    "spike": "AI offset by value volts (default 2)",
    "nan": "AI returns NaN (trips at once)",
    "read_error": "the read call fails",
    "write_error": "the write call fails",
    "slow_read": "each read takes value seconds (default 0.25): overruns",
    "pump_failure": "the pump ignores the output (plant sees 0 V): no-response trip",
    "disturbance": "measurement offset: the level read is raised by value percent (default 1.2)",
    "load": "load at the pump: value volts added to the plant's input (default -0.5)",
    "law_error": "the control law raises an exception",
    "hang": "the read never returns (a hung driver): the supervisor's watchdog stops it",
}
"""Every fault kind the virtual tank can inject, with its ``--help`` text."""

FAULT_KINDS = tuple(FAULT_HELP)

FAULT_VALUES = {
    "spike": (2.0, -20.0, "volts added to the AI", 20.0),
    "slow_read": (0.25, 0.0, "seconds per read", 60.0),
    "disturbance": (1.2, -100.0, "level percent", 100.0),
    "over_range": (22.0, 0.0, "loop current in mA", 100.0),
    "load": (-0.5, -5.0, "pump volts added at the plant's input", 5.0),
}
"""Fault kinds that take a value: (default, lowest allowed, what it means, highest allowed)."""
