"""The fault kinds the virtual tank can inject, with their help text.

A module of its own with no imports, so ``tankctl run --help`` lists them fast.
"""

DEFAULT_VALUE = {
    "spike": 2.0,  # volts added to the AI signal
    "slow_read": 0.25,  # seconds spent inside each read
    "disturbance": 1.2,  # level percent (the paper's disturbance: a measurement offset)
    "load": -0.5,  # pump volts added at the plant's input
    "over_range": 22.0,  # loop current, mA
}

HELP = {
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

FAULT_KINDS = tuple(HELP)
