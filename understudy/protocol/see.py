"""The `see` message: the hot path of every imitator, parsed straight into a `Scene`.

Grammar (protocol 5 to 19): `(see TIME (NAME VALUES [t|k])...)`, where VALUES is
`dir`, `dist dir`, `dist dir distchg dirchg`, or for players also `... bodydir headdir`, an optional
pointing direction, and an optional tackle/kick flag.

>>> s = parse_see('(see 12 ((b) 5.5 -3 0.1 0) ((p "A" 2 goalie) 10 20) ((f c) 30 4))', team="A")
>>> [(o.type.label, o.name, o.distance) for o in s.objects]
[('ball', 'b', 5.5), ('teammate', 'p', 10.0), ('flag', 'f c', 30.0)]
"""

from __future__ import annotations

import math
import re
from typing import Final

from understudy.field import FLAGS, GOALS, LINES
from understudy.protocol.errors import ProtocolError
from understudy.scene import ObjectType, Scene, SeenObject

__all__ = ["parse_see"]

_HEAD: Final = re.compile(r"\s*\(see\s+(-?\d+)")
_ITEM: Final = re.compile(r"\s*\(\(([^()]*)\)([-+0-9.eE \ttk]*)\)")
_END: Final = re.compile(r"\s*\)\s*\Z")

_LONG: Final = {
    "ball": "b",
    "goal": "g",
    "flag": "f",
    "line": "l",
    "player": "p",
    "Ball": "B",
    "Goal": "G",
    "Flag": "F",
    "Player": "P",
}

# name text -> (type, canonical name, team, unum, goalie, close). Player types are resolved per
# call from the team; here a player is UNKNOWN with its team.
_Resolved = tuple[ObjectType, str, str | None, int | None, bool, bool]
_NAMES: dict[str, _Resolved] = {}
_NAME_CACHE_MAX: Final = 50_000
_FIRST_PLAYER: Final = int(ObjectType.TEAMMATE)


def _static_names() -> dict[str, _Resolved]:
    out: dict[str, _Resolved] = {}
    for n in FLAGS:
        out[n] = (ObjectType.FLAG, n, None, None, False, False)
    for n in GOALS:
        out[n] = (ObjectType.GOAL, n, None, None, False, False)
    for n in LINES:
        out[n] = (ObjectType.LINE, n, None, None, False, False)
    out["b"] = (ObjectType.BALL, "b", None, None, False, False)
    out["B"] = (ObjectType.BALL, "b", None, None, False, True)
    out["F"] = (ObjectType.FLAG, "F", None, None, False, True)
    out["G"] = (ObjectType.GOAL, "G", None, None, False, True)
    out["P"] = (ObjectType.UNKNOWN, "P", None, None, False, True)
    out["p"] = (ObjectType.UNKNOWN, "p", None, None, False, False)
    return out


_STATIC: Final = _static_names()


def _resolve(name: str) -> _Resolved | None:
    """Resolve a name's text, or None when it is not a name the server sends."""
    words = name.split()  # also normalises white space inside the name
    if not words:
        return None
    head = _LONG.get(words[0], words[0])
    if head != "p":
        return _STATIC.get(" ".join((head, *words[1:])))
    if len(words) == 1:
        return _STATIC["p"]
    team = words[1]
    if team.startswith('"'):
        if len(team) < 2 or not team.endswith('"'):
            return None
        team = team[1:-1]
    if not team or '"' in team:
        return None
    if len(words) == 2:
        return (ObjectType.UNKNOWN, "p", team, None, False, False)
    if not words[2].isdigit():
        return None
    unum = int(words[2])
    goalie = False
    if len(words) == 4:
        if words[3] != "goalie":
            return None
        goalie = True
    elif len(words) > 4:
        return None
    return (ObjectType.UNKNOWN, "p", team, unum, goalie, False)


def _lookup(name: str) -> _Resolved | None:
    hit = _NAMES.get(name)
    if hit is None:
        hit = _resolve(name)
        if hit is not None:
            if len(_NAMES) >= _NAME_CACHE_MAX:
                _NAMES.clear()  # bounded: hostile input must not grow it without limit
            _NAMES[name] = hit
    return hit


def parse_see(text: str, team: str | None = None) -> Scene:
    """Parse a see message; `team` is the viewer's team name, which tells teammates from opponents.

    Players whose team is not visible, and every player when `team` is None, are UNKNOWN.
    Raises ProtocolError naming the position of the first thing that does not fit the grammar.
    """
    m = _HEAD.match(text)
    if m is None:
        raise ProtocolError("not a see message", text, 0)
    time = int(m.group(1))
    pos = m.end()
    objects: list[SeenObject] = []
    item = _ITEM.match
    isfinite = math.isfinite
    new = tuple.__new__  # skips the NamedTuple constructor: every field is given here
    while True:
        im = item(text, pos)
        if im is None:
            break
        name, raw = im.group(1), im.group(2)
        res = _NAMES.get(name) or _lookup(name)
        if res is None:
            raise ProtocolError(f"unknown object name {name!r}", text, im.start(1))
        typ, canon, oteam, unum, goalie, close = res
        parts = raw.split()
        flag = None
        if parts and parts[-1] in ("t", "k"):
            flag = parts.pop()
        try:
            vals = list(map(float, parts))
        except ValueError:
            raise ProtocolError("malformed number", text, im.start(2)) from None
        # The value alphabet rules out nan/inf; only an overflowing exponent reaches them.
        if ("e" in raw or "E" in raw) and not all(map(isfinite, vals)):
            raise ProtocolError("non-finite number", text, im.start(2))
        n = len(vals)
        if typ >= _FIRST_PLAYER:
            if oteam is not None and team is not None:
                typ = ObjectType.TEAMMATE if oteam == team else ObjectType.OPPONENT
            if n == 1:
                obj = new(
                    SeenObject,
                    (
                        typ,
                        canon,
                        None,
                        vals[0],
                        None,
                        None,
                        None,
                        None,
                        oteam,
                        unum,
                        goalie,
                        close,
                        None,
                        flag,
                    ),
                )
            elif n == 2:
                obj = new(
                    SeenObject,
                    (
                        typ,
                        canon,
                        vals[0],
                        vals[1],
                        None,
                        None,
                        None,
                        None,
                        oteam,
                        unum,
                        goalie,
                        close,
                        None,
                        flag,
                    ),
                )
            elif n == 3:
                obj = new(
                    SeenObject,
                    (
                        typ,
                        canon,
                        vals[0],
                        vals[1],
                        None,
                        None,
                        None,
                        None,
                        oteam,
                        unum,
                        goalie,
                        close,
                        vals[2],
                        flag,
                    ),
                )
            elif n == 4:
                obj = new(
                    SeenObject,
                    (
                        typ,
                        canon,
                        vals[0],
                        vals[1],
                        vals[2],
                        vals[3],
                        None,
                        None,
                        oteam,
                        unum,
                        goalie,
                        close,
                        None,
                        flag,
                    ),
                )
            elif n == 6:
                obj = new(
                    SeenObject,
                    (
                        typ,
                        canon,
                        vals[0],
                        vals[1],
                        vals[2],
                        vals[3],
                        vals[4],
                        vals[5],
                        oteam,
                        unum,
                        goalie,
                        close,
                        None,
                        flag,
                    ),
                )
            elif n == 7:
                obj = new(
                    SeenObject,
                    (
                        typ,
                        canon,
                        vals[0],
                        vals[1],
                        vals[2],
                        vals[3],
                        vals[4],
                        vals[5],
                        oteam,
                        unum,
                        goalie,
                        close,
                        vals[6],
                        flag,
                    ),
                )
            else:
                raise ProtocolError(f"a player takes 1-7 values, not {n}", text, im.start(2))
        else:
            if flag is not None:
                raise ProtocolError("only players carry a t/k flag", text, im.start(2))
            if n == 2:
                obj = new(
                    SeenObject,
                    (
                        typ,
                        canon,
                        vals[0],
                        vals[1],
                        None,
                        None,
                        None,
                        None,
                        None,
                        None,
                        False,
                        close,
                        None,
                        None,
                    ),
                )
            elif n == 4:
                obj = new(
                    SeenObject,
                    (
                        typ,
                        canon,
                        vals[0],
                        vals[1],
                        vals[2],
                        vals[3],
                        None,
                        None,
                        None,
                        None,
                        False,
                        close,
                        None,
                        None,
                    ),
                )
            elif n == 1:
                obj = new(
                    SeenObject,
                    (
                        typ,
                        canon,
                        None,
                        vals[0],
                        None,
                        None,
                        None,
                        None,
                        None,
                        None,
                        False,
                        close,
                        None,
                        None,
                    ),
                )
            else:
                raise ProtocolError(
                    f"{typ.label} takes 1, 2 or 4 values, not {n}", text, im.start(2)
                )
        objects.append(obj)
        pos = im.end()
    if _END.match(text, pos) is None:
        rest = text[pos:]
        raise ProtocolError("expected an object or ')'", text, pos + len(rest) - len(rest.lstrip()))
    return Scene(time, tuple(objects))
