"""Field metadata for the strict config loader (``tankctl.config.typedload``): ranges
checked when a file is loaded, so a wrong number is refused with its key path."""

# Physically meaningful ranges, so a value that is a typo (1e12 s of dead time, a
# 1e-300 s period) is one line before anything is opened, not a MemoryError after.
MAX_RUN_S = 1e7
"""Longest run, profile time or fault time: ~116 days."""
MAX_DEAD_TIME_S = 3600.0
MAX_TAU_S = 1e5
MAX_PLANT_GAIN = 100.0
MIN_PERIOD_S = 1e-3
MIN_SPEED = 0.01
MAX_SPEED = 1e4
MAX_SEED = 2**63 - 1
RUN_T = {"ge": 0.0, "le": MAX_RUN_S}
RUN_D = {"gt": 0.0, "le": MAX_RUN_S}
DEAD = {"ge": 0.0, "le": MAX_DEAD_TIME_S}
TAU = {"gt": 0.0, "le": MAX_TAU_S}
GAIN = {"gt": 0.0, "le": MAX_PLANT_GAIN}
VOLTS = {"ge": -100.0, "le": 100.0}
HOLD_S = {"ge": 0.0, "le": 3600.0}
RATE = {"ge": 0.0, "le": 1e4}


POSITIVE = {"gt": 0.0}
NONNEGATIVE = {"ge": 0.0}
PERCENT = {"ge": 0.0, "le": 100.0}
