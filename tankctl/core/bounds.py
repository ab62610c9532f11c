"""Field metadata for the strict config loader (``tankctl.config.typedload``): ranges
checked when a file is loaded, so a wrong number is refused with its key path."""

POSITIVE = {"gt": 0.0}
NONNEGATIVE = {"ge": 0.0}
PERCENT = {"ge": 0.0, "le": 100.0}
