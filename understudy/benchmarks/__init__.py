"""Benchmarks: each prints figures next to a plain reference measured in the same run."""
