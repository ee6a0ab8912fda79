"""Understudy: learn a RoboCup soccer player's behaviour by watching it, and play in its place."""

__version__ = "0.1.0"
