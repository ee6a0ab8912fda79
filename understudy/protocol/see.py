"""The `see` message: the hot path of every imitator, parsed straight into a `Scene`.

Grammar (protocol 5 to 19): `(see TIME (NAME VALUES [t|k])...)`, where VALUES is
`dir`, `dist dir`, `dist dir distchg dirchg`, or for players also `... bodydir headdir`, an optional
pointing direction, and an optional tackle/kick flag.

Two paths give the same `Scene` for every input. The server writes every see in one layout,
`(see T ((NAME) V V) ((NAME) V V))`: one space before each item, none before a closing
parenthesis, and t/k flags only now and then. The fast path takes that layout apart with
C-level calls (one `split` on ")", one join, one float pass over all the values) and builds
the objects in one loop; anything else (other spacing, flags, every error) goes to the general
path, which matches item by item and so can name the position of an error.

>>> s = parse_see('(see 12 ((b) 5.5 -3 0.1 0) ((p "A" 2 goalie) 10 20) ((f c) 30 4))', team="A")
>>> [(o.type.label, o.name, o.distance) for o in s.objects]
[('ball', 'b', 5.5), ('teammate', 'p', 10.0), ('flag', 'f c', 30.0)]
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from typing import Final, cast

from understudy.protocol.errors import ProtocolError
from understudy.soccer.field import FLAGS, GOALS, LINES
from understudy.soccer.scene import ObjectType, Scene, SeenObject
from understudy.soccer.sides import SIDES, mirrored

__all__ = ["parse_see"]

_HEAD: Final = re.compile(r"\s*\(see\s+(-?\d+)")
_ITEM: Final = re.compile(r"\s*\(\(([^()]*)\)([-+0-9.eE \ttk]*)\)")
_END: Final = re.compile(r"\s*\)\s*\Z")
# The value text the fast path takes: the general alphabet less the t/k flags. It also keeps
# out what float() takes but the grammar does not (nan, inf, 1_0, non-ASCII digits).
_FAST_VALUES: Final = re.compile(r"[-+0-9.eE \t]*")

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
# The fast path's names, per viewer team and side: the text before an item's first ')', with its
# " ((" (which the lookup checks, so a hit proves the name well formed) -> the resolved name with
# the player type already told from the team and the name made relative to the side.
_BY_TEAM: dict[tuple[str | None, bool], dict[str, _Resolved]] = {}
_TEAMS_MAX: Final = 16
_TEAM_NAMES_MAX: Final = _NAME_CACHE_MAX // _TEAMS_MAX  # all teams together: _NAMES's bound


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


def _team_names(key: tuple[str | None, bool]) -> dict[str, _Resolved]:
    if len(_BY_TEAM) >= _TEAMS_MAX:
        _BY_TEAM.clear()  # bounded like _NAMES: callers choose the team strings
    out: dict[str, _Resolved] = {}
    _BY_TEAM[key] = out
    return out


def _for_viewer(res: _Resolved, team: str | None, right: bool) -> _Resolved:
    """A resolved name with the player type told from `team` and the name relative to the side."""
    typ, canon, oteam, unum, goalie, close = res
    if typ >= _FIRST_PLAYER and oteam is not None and team is not None:
        typ = ObjectType.TEAMMATE if oteam == team else ObjectType.OPPONENT
    elif right:
        canon = mirrored(canon)
    return (typ, canon, oteam, unum, goalie, close)


def _fast_name(
    key: str, team: str | None, right: bool, names: dict[str, _Resolved]
) -> _Resolved | None:
    """Resolve a fast-path key (' ((' and the name's text) for the viewer, or None if it is not
    one."""
    if not key.startswith(" ((") or "(" in key[3:]:
        return None
    res = _lookup(key[3:])
    if res is None:
        return None
    res = _for_viewer(res, team, right)
    if len(names) >= _TEAM_NAMES_MAX:
        names.clear()
    names[key] = res
    return res


def parse_see(text: str, team: str | None = None, side: str | None = None) -> Scene:
    """Parse a see message; `team` is the viewer's team name, which tells teammates from opponents,
    and `side` (`l` or `r`) the viewer's side, which names the scene's goals, flags and lines as a
    left-side viewer would (`understudy.soccer.sides`; None keeps the server's names).

    Players whose team is not visible, and every player when `team` is None, are UNKNOWN.
    Raises ProtocolError naming the position of the first thing that does not fit the grammar.

    >>> parse_see("(see 3 ((g l) 20 5))", side="r").objects[0].name
    'g r'
    """
    if side is not None and side not in SIDES:
        raise ValueError(f"side must be l, r or None, not {side!r}")
    right = side == "r"
    # Every check below that fails hands the text to the general path, which parses what the
    # fast path does not take and locates errors; none of them raises here.
    if not text.startswith("(see "):
        return _parse_located(text, team, right)
    j = text.find(" ", 5)
    time = text[5:j]
    if j < 0 or not (time.isdigit() and time.isascii()):
        return _parse_located(text, team, right)
    # " ((N1) R1) ((N2) R2))" -> [" ((N1", " R1", " ((N2", " R2", "", ""]: once each name is
    # known and each value text is in the alphabet, the text is exactly the grammar's.
    parts = text[j:].split(")")
    raws = parts[1:-2:2]
    if len(parts) % 2 or parts[-1] or parts[-2] or not raws:
        return _parse_located(text, team, right)
    joined = " ".join(raws)
    if _FAST_VALUES.fullmatch(joined) is None:
        return _parse_located(text, team, right)
    try:
        vals = list(map(float, joined.split()))
    except ValueError:
        return _parse_located(text, team, right)
    if ("e" in joined or "E" in joined) and not all(map(math.isfinite, vals)):
        return _parse_located(text, team, right)
    viewer = (team, right)
    names = _BY_TEAM.get(viewer)
    if names is None:
        names = _team_names(viewer)
    keys = parts[0:-2:2]
    got = list(map(names.get, keys))
    if None in got:
        for k, key in enumerate(keys):
            if got[k] is None:
                got[k] = _fast_name(key, team, right, names)
                if got[k] is None:
                    return _parse_located(text, team, right)
    resolved = cast("list[_Resolved]", got)
    objects: list[SeenObject] = []
    append = objects.append
    new = tuple.__new__  # skips the NamedTuple constructor: every field is given here
    i = 0
    # The objects' displays are written out per value count rather than built by `_seen`, as
    # the general path does: that call and its slicing cost 30 % of this path (bench parse).
    for (typ, canon, oteam, unum, goalie, close), n in zip(
        resolved, map(len, map(str.split, raws)), strict=True
    ):
        # 1, 2 and 4 values suit every object; a non-player has team None, unum None, goalie
        # False in its resolved name, so one display serves both.
        if n == 2:
            obj = new(
                SeenObject,
                (
                    typ,
                    canon,
                    vals[i],
                    vals[i + 1],
                    None,
                    None,
                    None,
                    None,
                    oteam,
                    unum,
                    goalie,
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
                    vals[i],
                    vals[i + 1],
                    vals[i + 2],
                    vals[i + 3],
                    None,
                    None,
                    oteam,
                    unum,
                    goalie,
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
                    vals[i],
                    None,
                    None,
                    None,
                    None,
                    oteam,
                    unum,
                    goalie,
                    close,
                    None,
                    None,
                ),
            )
        elif typ < _FIRST_PLAYER:
            return _parse_located(text, team, right)
        elif n == 6:
            obj = new(
                SeenObject,
                (
                    typ,
                    canon,
                    vals[i],
                    vals[i + 1],
                    vals[i + 2],
                    vals[i + 3],
                    vals[i + 4],
                    vals[i + 5],
                    oteam,
                    unum,
                    goalie,
                    close,
                    None,
                    None,
                ),
            )
        elif n == 3:
            obj = new(
                SeenObject,
                (
                    typ,
                    canon,
                    vals[i],
                    vals[i + 1],
                    None,
                    None,
                    None,
                    None,
                    oteam,
                    unum,
                    goalie,
                    close,
                    vals[i + 2],
                    None,
                ),
            )
        elif n == 7:
            obj = new(
                SeenObject,
                (
                    typ,
                    canon,
                    vals[i],
                    vals[i + 1],
                    vals[i + 2],
                    vals[i + 3],
                    vals[i + 4],
                    vals[i + 5],
                    oteam,
                    unum,
                    goalie,
                    close,
                    vals[i + 6],
                    None,
                ),
            )
        else:
            return _parse_located(text, team, right)
        append(obj)
        i += n
    return Scene(int(time), tuple(objects))


_PLAYER_COUNTS: Final = frozenset((1, 2, 3, 4, 6, 7))
_OTHER_COUNTS: Final = frozenset((1, 2, 4))
_PAD: Final = tuple((None,) * (6 - k) for k in range(7))  # the absent of the six value fields


def _seen(res: _Resolved, v: Sequence[float], flag: str | None) -> SeenObject:
    """The object of a resolved name and its values, whose count (1-4, 6 or 7) says which
    fields they are: `dir`; `dist dir` [`distchg dirchg` [`bodydir headdir`]], each then
    optionally followed by the pointing direction (3 and 7)."""
    typ, canon, oteam, unum, goalie, close = res
    n = len(v)
    m = n - 1 if n == 3 or n == 7 else n  # the values before the pointing direction
    point = v[m] if m < n else None
    fields: tuple[float | None, ...] = (None, v[0]) if n == 1 else tuple(v[:m])
    return tuple.__new__(
        SeenObject,
        (typ, canon, *fields, *_PAD[len(fields)], oteam, unum, goalie, close, point, flag),
    )


def _parse_located(text: str, team: str | None, right: bool = False) -> Scene:
    """The general path: item by item, so that an error names its position."""
    m = _HEAD.match(text)
    if m is None:
        raise ProtocolError("not a see message", text, 0)
    time = int(m.group(1))
    pos = m.end()
    objects: list[SeenObject] = []
    item = _ITEM.match
    isfinite = math.isfinite
    while True:
        im = item(text, pos)
        if im is None:
            break
        name, raw = im.group(1), im.group(2)
        res = _NAMES.get(name) or _lookup(name)
        if res is None:
            raise ProtocolError(f"unknown object name {name!r}", text, im.start(1))
        typ, canon, oteam, unum, goalie, close = _for_viewer(res, team, right)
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
            if n not in _PLAYER_COUNTS:
                raise ProtocolError(f"a player takes 1-7 values, not {n}", text, im.start(2))
        elif flag is not None:
            raise ProtocolError("only players carry a t/k flag", text, im.start(2))
        elif n not in _OTHER_COUNTS:
            raise ProtocolError(f"{typ.label} takes 1, 2 or 4 values, not {n}", text, im.start(2))
        obj = _seen((typ, canon, oteam, unum, goalie, close), vals, flag)
        objects.append(obj)
        pos = im.end()
    if _END.match(text, pos) is None:
        rest = text[pos:]
        raise ProtocolError("expected an object or ')'", text, pos + len(rest) - len(rest.lstrip()))
    return Scene(time, tuple(objects))
