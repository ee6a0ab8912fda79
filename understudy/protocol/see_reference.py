"""A second see parser, written for clarity over speed: the oracle the fast one is tested
against, and the baseline the parse benchmark compares with.

It walks the generic s-expression tree instead of matching the message with regular expressions.
"""

from __future__ import annotations

import math

from understudy.protocol.errors import ProtocolError
from understudy.protocol.sexpr import SExpr, parse_sexpr
from understudy.soccer.scene import ObjectType, Scene, SeenObject
from understudy.soccer.sides import relative_to_side

__all__ = ["parse_see_reference"]

_KINDS = {
    "b": "b",
    "ball": "b",
    "g": "g",
    "goal": "g",
    "f": "f",
    "flag": "f",
    "l": "l",
    "line": "l",
    "p": "p",
    "player": "p",
    "B": "B",
    "Ball": "B",
    "G": "G",
    "Goal": "G",
    "F": "F",
    "Flag": "F",
    "P": "P",
    "Player": "P",
}


def _object(name: list[SExpr], values: list[str], team: str | None, text: str) -> SeenObject:
    from understudy.soccer.field import FLAGS, GOALS, LINES

    words = [w for w in name if isinstance(w, str)]
    if len(words) != len(name) or not words or words[0] not in _KINDS:
        raise ProtocolError("unknown object name", text, 0)
    head = _KINDS[words[0]]
    flag = values.pop() if values and values[-1] in ("t", "k") else None
    try:
        nums = [float(v) for v in values]
    except ValueError:
        raise ProtocolError("malformed number", text, 0) from None
    if not all(math.isfinite(v) for v in nums):
        raise ProtocolError("non-finite number", text, 0)
    if head in ("p", "P"):
        typ, oteam, unum, goalie = ObjectType.UNKNOWN, None, None, False
        if len(words) >= 2:
            oteam = words[1][1:-1] if words[1].startswith('"') else words[1]
            if not oteam or '"' in oteam:
                raise ProtocolError("bad team name", text, 0)
            if team is not None:
                typ = ObjectType.TEAMMATE if oteam == team else ObjectType.OPPONENT
        if len(words) >= 3:
            if not words[2].isdigit():
                raise ProtocolError("bad uniform number", text, 0)
            unum = int(words[2])
        if len(words) == 4:
            if words[3] != "goalie":
                raise ProtocolError("bad player name", text, 0)
            goalie = True
        if len(words) > 4 or len(nums) not in (1, 2, 3, 4, 6, 7):
            raise ProtocolError("bad player", text, 0)
        dist = None if len(nums) == 1 else nums[0]
        direction = nums[0] if len(nums) == 1 else nums[1]
        changes = nums[2:4] if len(nums) >= 4 else [None, None]
        facing = nums[4:6] if len(nums) >= 6 else [None, None]
        point = nums[2] if len(nums) == 3 else nums[6] if len(nums) == 7 else None
        return SeenObject(
            typ,
            head,
            dist,
            direction,
            changes[0],
            changes[1],
            facing[0],
            facing[1],
            oteam,
            unum,
            goalie,
            head == "P",
            point,
            flag,
        )
    if flag is not None or len(nums) not in (1, 2, 4):
        raise ProtocolError("bad object values", text, 0)
    canon = " ".join([head, *words[1:]])
    if head == "B":
        typ, canon = ObjectType.BALL, "b"
    elif head in ("F", "G"):
        typ = ObjectType.FLAG if head == "F" else ObjectType.GOAL
        if len(words) != 1:
            raise ProtocolError("unknown object name", text, 0)
    elif canon == "b":
        typ = ObjectType.BALL
    elif canon in GOALS:
        typ = ObjectType.GOAL
    elif canon in FLAGS:
        typ = ObjectType.FLAG
    elif canon in LINES:
        typ = ObjectType.LINE
    else:
        raise ProtocolError("unknown object name", text, 0)
    dist = None if len(nums) == 1 else nums[0]
    direction = nums[0] if len(nums) == 1 else nums[1]
    changes = nums[2:4] if len(nums) == 4 else [None, None]
    return SeenObject(
        typ,
        canon,
        dist,
        direction,
        changes[0],
        changes[1],
        None,
        None,
        None,
        None,
        False,
        head in ("B", "F", "G"),
    )


def parse_see_reference(text: str, team: str | None = None, side: str | None = None) -> Scene:
    """Parse a see message through the generic s-expression tree, named for the viewer's side."""
    tree = parse_sexpr(text)
    if not isinstance(tree, list) or len(tree) < 2 or tree[0] != "see":
        raise ProtocolError("not a see message", text, 0)
    time_atom = tree[1]
    if not isinstance(time_atom, str) or not time_atom.lstrip("-").isdigit():
        raise ProtocolError("bad time", text, 0)
    objects = []
    for item in tree[2:]:
        if not isinstance(item, list) or not item or not isinstance(item[0], list):
            raise ProtocolError("expected ((name) values)", text, 0)
        values = item[1:]
        if not all(isinstance(v, str) for v in values):
            raise ProtocolError("nested values", text, 0)
        objects.append(_object(item[0], [str(v) for v in values], team, text))
    return relative_to_side(Scene(int(time_atom), tuple(objects)), side)
