"""Foundations every other part may import: errors, units, names, small OS helpers.

Imports nothing else of tankctl (tests/test_layers.py)."""
