"""What a player sees: the objects of one `see` message, as values.

A scene is egocentric: every object has a polar position (distance, direction) relative to the
viewer's head, from which the Cartesian position follows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import NamedTuple

__all__ = ["OBJECT_TYPES", "ObjectType", "Scene", "SeenObject"]


class ObjectType(IntEnum):
    """The seven object types the similarity weighs separately (the paper's Table 2 columns)."""

    BALL = 0
    GOAL = 1
    FLAG = 2
    LINE = 3
    TEAMMATE = 4
    OPPONENT = 5
    UNKNOWN = 6  # a player whose team is not visible

    @property
    def label(self) -> str:
        return _LABELS[self]

    @property
    def is_player(self) -> bool:
        return self >= ObjectType.TEAMMATE


_LABELS = {
    ObjectType.BALL: "ball",
    ObjectType.GOAL: "goal",
    ObjectType.FLAG: "flag",
    ObjectType.LINE: "line",
    ObjectType.TEAMMATE: "teammate",
    ObjectType.OPPONENT: "opponent",
    ObjectType.UNKNOWN: "unknown",
}

OBJECT_TYPES: tuple[ObjectType, ...] = tuple(ObjectType)


class SeenObject(NamedTuple):
    """One object of a see message.

    A NamedTuple rather than a dataclass: a see holds ~30 objects and the parser builds millions
    of them, and tuple construction is several times cheaper than a frozen dataclass's.

    `name` is the canonical short name (`b`, `g r`, `f p l t`, `l b`; `p` for players, whose
    identity is in `team`/`unum`); a close object seen outside the view cone keeps its capital
    (`B`, `F`, `G`, `P`) and `close` is true. `distance` is None when the server sent a direction
    alone (low view quality).
    """

    type: ObjectType
    name: str
    distance: float | None
    direction: float
    dist_change: float | None = None
    dir_change: float | None = None
    body_dir: float | None = None
    head_dir: float | None = None
    team: str | None = None
    unum: int | None = None
    goalie: bool = False
    close: bool = False
    point_dir: float | None = None
    flag: str | None = None  # "t" (tackling) or "k" (kicking), protocol 13+

    @property
    def x(self) -> float:
        """Egocentric x: metres straight ahead of the viewer's head."""
        r = self.distance if self.distance is not None else 0.0
        return r * math.cos(math.radians(self.direction))

    @property
    def y(self) -> float:
        """Egocentric y: metres to the viewer's right (server directions grow clockwise)."""
        r = self.distance if self.distance is not None else 0.0
        return r * math.sin(math.radians(self.direction))

    @property
    def named(self) -> bool:
        """True for objects that carry a unique name and so match by name (ball, flags, ...)."""
        return not self.type.is_player and not (self.close and self.name in ("F", "G"))


@dataclass(frozen=True, slots=True)
class Scene:
    """The objects of one see message at simulator time `time`."""

    time: int
    objects: tuple[SeenObject, ...]

    def of_type(self, t: ObjectType) -> tuple[SeenObject, ...]:
        """The objects of one type, in message order."""
        return tuple(o for o in self.objects if o.type == t)

    def counts(self) -> dict[ObjectType, int]:
        """How many objects of each type the scene holds (every type present as a key)."""
        out = dict.fromkeys(OBJECT_TYPES, 0)
        for o in self.objects:
            out[o.type] += 1
        return out
