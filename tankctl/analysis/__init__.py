"""Metrics of a run (docs/experiments.md), the tables of the paper and reports.

- ``metrics``: pure functions on numpy arrays (step response, disturbance,
  error indices, chattering, loop timing);
- ``steps``: which steps, disturbances and windows a run has, and all its metrics;
- ``tables``: the paper's Tables 2–4 beside ours, as a list of table builders;
- ``report``: the Markdown report of ``tankctl reproduce``.
"""
