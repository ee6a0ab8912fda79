"""Whether two commands agree, as the server would execute them, and the situation a see shows.

Kind agreement is the paper's yardstick. Parameter agreement asks more: the same kind, and
arguments that the server turns into the same effect within a tolerance (a turn within 1°,
a dash or kick power within 10 %, a direction within 5°), each argument clipped to the
server's bounds first (a dash of 603 is a dash of 100).

>>> agree(Command("turn", (30.0,)), Command("turn", (30.6,)))
True
>>> agree(Command("dash", (603.0,)), Command("dash", (100.0,)))
True
>>> agree(Command("kick", (100.0, -30.0)), Command("kick", (100.0, -40.0)))
False
>>> from understudy.protocol import parse_see
>>> situation(parse_see("(see 0 ((b) 0.8 12))").objects)
'within_reach'
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Final

from understudy.protocol.commands import Command
from understudy.soccer.angles import norm_deg
from understudy.soccer.scene import ObjectType, SeenObject

__all__ = ["SITUATIONS", "Bounds", "agree", "situation"]


@dataclass(frozen=True, slots=True)
class Bounds:
    """The server's argument bounds and the tolerances of agreement (rcssserver's defaults)."""

    min_power: float = -100.0
    max_power: float = 100.0
    min_moment: float = -180.0
    max_moment: float = 180.0
    turn_tolerance: float = 1.0  # degrees
    power_tolerance: float = 0.10  # a share of the original's power
    power_floor: float = 1.0  # powers this close agree however small they are
    direction_tolerance: float = 5.0  # degrees
    # player_size + ball_size + kickable_margin: the ball can be kicked within this distance
    reach: float = 0.3 + 0.085 + 0.7


DEFAULT_BOUNDS: Final = Bounds()

SITUATIONS: Final = ("ball_unseen", "far_off_centre", "far_centred", "within_reach")
"""The situations fidelity is broken down by, from what the see shows of the ball."""


def _clip(v: float, lo: float, hi: float) -> float:
    return min(hi, max(lo, v))


def _angle_close(a: float, b: float, tol: float) -> bool:
    return abs(norm_deg(a - b)) <= tol


def _power_close(a: float, b: float, bounds: Bounds) -> bool:
    a = _clip(a, bounds.min_power, bounds.max_power)
    b = _clip(b, bounds.min_power, bounds.max_power)
    return abs(a - b) <= max(bounds.power_floor, bounds.power_tolerance * abs(b))


def agree(imitator: Command, original: Command, bounds: Bounds = DEFAULT_BOUNDS) -> bool:
    """True when the two commands are of one kind and have the same effect within tolerance.

    `original` is the reference: a power's tolerance is a share of the original's power.
    """
    if imitator.kind != original.kind:
        return False
    a, b = imitator.numbers, original.numbers
    if len(a) != len(b):
        return False
    kind = original.kind
    if kind in ("turn", "turn_neck"):
        lo, hi = bounds.min_moment, bounds.max_moment
        return abs(_clip(a[0], lo, hi) - _clip(b[0], lo, hi)) <= bounds.turn_tolerance
    if kind in ("dash", "kick", "tackle"):
        if not _power_close(a[0], b[0], bounds):
            return False
        return all(
            _angle_close(x, y, bounds.direction_tolerance)
            for x, y in zip(a[1:], b[1:], strict=True)
        )
    if kind in ("catch", "pointto"):
        return all(
            _angle_close(x, y, bounds.direction_tolerance) for x, y in zip(a, b, strict=True)
        )
    # move, change_view, say, ...: the same arguments (numbers within a tenth)
    words_a = [x for x in imitator.args if not isinstance(x, float)]
    words_b = [x for x in original.args if not isinstance(x, float)]
    return words_a == words_b and all(
        math.isclose(x, y, abs_tol=0.1) for x, y in zip(a, b, strict=True)
    )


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
