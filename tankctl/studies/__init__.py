"""Studies built on the batch simulator: tables for docs/tuning.md and ``tankctl reproduce``."""
