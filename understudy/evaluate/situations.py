"""The situation a see is in, by what it shows of the ball: what fidelity is broken down by.

>>> from understudy.protocol import parse_see
>>> situation(parse_see("(see 0 ((b) 0.8 12))").objects)
'within_reach'
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Final

from understudy.reuse.agreement import DEFAULT_BOUNDS, Bounds
from understudy.soccer.scene import ObjectType, SeenObject

__all__ = ["SITUATIONS", "situation"]

SITUATIONS: Final = ("ball_unseen", "far_off_centre", "far_centred", "within_reach")
"""The situations fidelity is broken down by, from what the see shows of the ball."""


def situation(objects: Iterable[SeenObject], bounds: Bounds = DEFAULT_BOUNDS) -> str:
    """Which of `SITUATIONS` a see is in, by the ball: unseen, within reach, or far.

    Far splits by whether the ball is straight ahead: the see gives directions in whole degrees,
    so centred means a direction that rounds to 0.
    """
    ball = next((o for o in objects if o.type == ObjectType.BALL), None)
    if ball is None:
        return "ball_unseen"
    if ball.distance is not None and ball.distance <= bounds.reach:
        return "within_reach"
    return "far_centred" if abs(ball.direction) < 0.5 else "far_off_centre"
