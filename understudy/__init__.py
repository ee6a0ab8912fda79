"""Understudy: learn a RoboCup soccer player's behaviour by watching it, and play in its place.

The pure core is laid out as the case-based reasoning cycle, one folder a layer, bottom first:
`soccer`, `protocol`, `pitch`, `cases`, `retrieve`, `reuse`, `evaluate`, `learn`, `play`,
`report`; above them `store` (SQLAlchemy), then the services (`services/`), `benchmarks` and
`cli`. A module imports its own layer and those below, never one above (`tests/test_layers.py`).
"""

__version__ = "0.1.0"
