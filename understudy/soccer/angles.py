"""Angles as the server reports them: degrees folded into [-180, 180]."""

from __future__ import annotations

__all__ = ["norm_deg"]


def norm_deg(a: float) -> float:
    """An angle in degrees folded into [-180, 180].

    >>> norm_deg(190.0), norm_deg(-540.0)
    (-170.0, -180.0)
    """
    while a > 180.0:
        a -= 360.0
    while a < -180.0:
        a += 360.0
    return a
