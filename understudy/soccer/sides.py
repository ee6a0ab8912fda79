"""Sides: every scene named as a left-side player would name it.

rcssserver names goals, flags and lines absolutely (`g l` is the left goal for both teams), while
every position in a see is relative to the viewer. The field is symmetric about its centre, so a
right-side player at (x, y) sees exactly what a left-side player at (-x, -y), turned half a
circle, sees, with every `l`/`r` and `t`/`b` in the names swapped. Renaming a right-side viewer's
objects so makes scenes relative to the viewer's side: `g l` is always the viewer's own goal and
`g r` the one it attacks, so one case base can hold players of both sides.

>>> from understudy.soccer.scene import ObjectType, Scene, SeenObject
>>> s = Scene(0, (SeenObject(ObjectType.GOAL, "g l", 20.0, 5.0),))
>>> relative_to_side(s, "r").objects[0].name
'g r'
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Final

from understudy.soccer.field import NAMED_OBJECTS
from understudy.soccer.scene import Scene

__all__ = ["MIRRORED", "SIDES", "mirrored", "own_goal", "relative_to_side"]

SIDES: Final = ("l", "r")

_SWAP: Final = {"l": "r", "r": "l", "t": "b", "b": "t"}


def _mirror(name: str) -> str:
    head, *rest = name.split(" ")
    return " ".join((head, *(_SWAP.get(w, w) for w in rest)))


MIRRORED: Final = MappingProxyType({n: _mirror(n) for n in NAMED_OBJECTS})
"""Each named object's name as seen from the other side (the ball and `f c` keep theirs)."""


def mirrored(name: str) -> str:
    """The name an object has for a viewer of the other side (players and close objects keep
    theirs).

    >>> mirrored("f t l 20"), mirrored("l b"), mirrored("p")
    ('f b r 20', 'l t', 'p')
    """
    return MIRRORED.get(name, name)


def own_goal(side: str) -> str:
    """The absolute name of the goal a player of `side` defends.

    >>> own_goal("l"), own_goal("r")
    ('g l', 'g r')
    """
    if side not in SIDES:
        raise ValueError(f"side must be l or r, not {side!r}")
    return f"g {side}"


def relative_to_side(scene: Scene, side: str | None) -> Scene:
    """The scene as a left-side viewer names it: unchanged for `l` (and for None, a side not
    known), every name mirrored for `r`."""
    if side is None or side == "l":
        return scene
    if side != "r":
        raise ValueError(f"side must be l or r, not {side!r}")
    get = MIRRORED.get
    return Scene(scene.time, tuple(o._replace(name=get(o.name, o.name)) for o in scene.objects))
