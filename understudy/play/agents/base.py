"""What every reference agent shares: its view of the match and the policy interface.

A policy is scene in, commands out, plus its own state. The runner calls `think` at most once
per simulator cycle with the latest `Perception`; `now_ms` is the simulated clock (100 ms per
cycle), so timers behave the same in real time and in the pitch's fast mode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

from understudy.protocol import Command, SenseBody
from understudy.soccer.field import FLAGS, GOALS
from understudy.soccer.scene import ObjectType, Scene, SeenObject

__all__ = ["Perception", "Policy", "locate", "turn_to", "visible"]


@dataclass
class Perception:
    """The agent's memory: identity, the latest see and sense_body, the play mode, what it heard."""

    team: str
    side: str = "l"
    unum: int = 0
    play_mode: str = "before_kick_off"
    scene: Scene | None = None
    sense: SenseBody | None = None
    heard: list[tuple[str, str]] = field(default_factory=list)  # (sender, message)
    new_see: bool = False  # a see arrived since the last think


class Policy(Protocol):
    """A reference agent's behaviour."""

    name: str

    def think(self, p: Perception, now_ms: float) -> list[Command]:
        """The commands for this cycle (often none)."""
        ...


def visible(scene: Scene | None, name: str) -> SeenObject | None:
    """A named object of the latest see (`b`, `g r`, `f c`, ...), or None."""
    if scene is None:
        return None
    for o in scene.objects:
        if o.name == name and not o.close and o.distance is not None:
            return o
    return None


_LANDMARKS = {**FLAGS, **GOALS}


def locate(scene: Scene | None) -> tuple[float, float, float] | None:
    """Self-localisation from the seen flags: (x, y, head angle in degrees), or None.

    The head angle comes from the bearing between pairs of flags (circular mean), the position
    from averaging each flag's absolute position minus its seen offset.
    """
    if scene is None:
        return None
    seen = [
        (o, _LANDMARKS[o.name])
        for o in scene.objects
        if o.type in (ObjectType.FLAG, ObjectType.GOAL)
        and not o.close
        and o.distance is not None
        and o.name in _LANDMARKS
    ]
    if len(seen) < 2:
        return None
    seen.sort(key=lambda t: t[0].distance or 0.0)
    base, bpos = seen[0]
    sx = sy = 0.0
    for o, pos in seen[1:]:
        rel = (o.x - base.x, o.y - base.y)
        ab = (pos[0] - bpos[0], pos[1] - bpos[1])
        th = math.atan2(ab[1], ab[0]) - math.atan2(rel[1], rel[0])
        w = math.hypot(*ab)
        sx += w * math.cos(th)
        sy += w * math.sin(th)
    head = math.atan2(sy, sx)
    xs = ys = 0.0
    for o, pos in seen:
        d = o.distance or 0.0
        a = head + math.radians(o.direction)
        xs += pos[0] - d * math.cos(a)
        ys += pos[1] - d * math.sin(a)
    n = len(seen)
    return xs / n, ys / n, math.degrees(head)


def turn_to(
    target: tuple[float, float],
    me: tuple[float, float, float],
    tolerance: float = 10.0,
    power: float = 100.0,
) -> Command:
    """Turn toward an absolute point when off by more than `tolerance` degrees, else dash."""
    x, y, head = me
    bearing = math.degrees(math.atan2(target[1] - y, target[0] - x)) - head
    bearing = (bearing + 180.0) % 360.0 - 180.0
    if abs(bearing) > tolerance:
        return Command("turn", (float(round(bearing)),))
    return Command("dash", (power,))
