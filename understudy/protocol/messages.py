"""Server messages as typed values; `parse_message` tells every message kind apart.

An unknown message kind is kept as raw text (`Unknown`), never an error; a malformed message of a
known kind raises ProtocolError.

>>> parse_message('(init l 1 before_kick_off)')
Init(side='l', unum=1, play_mode='before_kick_off')
>>> parse_message('(hear 0 referee kick_off_l)')
Hear(time=0, sender='referee', message='kick_off_l', direction=None)
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from understudy.protocol.errors import ProtocolError
from understudy.protocol.see import parse_see
from understudy.protocol.sexpr import SExpr, format_sexpr, parse_sexpr
from understudy.soccer.scene import Scene

__all__ = [
    "ChangePlayerType",
    "ErrorMessage",
    "Hear",
    "Init",
    "Message",
    "Ok",
    "Params",
    "PlayerParam",
    "PlayerType",
    "Reconnect",
    "SenseBody",
    "ServerParam",
    "Skimmed",
    "Think",
    "Unknown",
    "WarningMessage",
    "message_kind",
    "parse_message",
    "parse_params",
    "skim",
]

ParamValue = float | str


@dataclass(frozen=True, slots=True)
class Init:
    side: str
    unum: int
    play_mode: str


@dataclass(frozen=True, slots=True)
class Reconnect:
    side: str
    play_mode: str


@dataclass(frozen=True, slots=True)
class Params:
    """Named parameters: `(NAME value)...`; numbers as floats, strings unquoted."""

    values: dict[str, ParamValue] = field(default_factory=dict)

    def number(self, name: str, default: float) -> float:
        v = self.values.get(name, default)
        return v if isinstance(v, float) else default


@dataclass(frozen=True, slots=True)
class ServerParam(Params):
    pass


@dataclass(frozen=True, slots=True)
class PlayerParam(Params):
    pass


@dataclass(frozen=True, slots=True)
class PlayerType(Params):
    pass


@dataclass(frozen=True, slots=True)
class ChangePlayerType:
    unum: int
    type_id: int | None  # only a teammate's new type is told


@dataclass(frozen=True, slots=True)
class SenseBody:
    """The body sense: `values` maps each top-level field to its atoms (nested fields flattened
    as `arm.movable`, ...)."""

    time: int
    values: dict[str, tuple[ParamValue, ...]]

    @property
    def view_mode(self) -> tuple[str, str]:
        q, w = self.values.get("view_mode", ("high", "normal"))
        return str(q), str(w)

    def number(self, name: str, index: int = 0, default: float = 0.0) -> float:
        v = self.values.get(name)
        if v is None or len(v) <= index or not isinstance(v[index], float):
            return default
        return v[index]  # type: ignore[return-value]


@dataclass(frozen=True, slots=True)
class See:
    time: int
    scene: Scene


@dataclass(frozen=True, slots=True)
class Hear:
    time: int
    sender: str  # "referee", "self", "online_coach_left", ... or "player" for a direction
    message: str
    direction: float | None = None


@dataclass(frozen=True, slots=True)
class Ok:
    args: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class ErrorMessage:
    reason: str


@dataclass(frozen=True, slots=True)
class WarningMessage:
    reason: str


@dataclass(frozen=True, slots=True)
class Think:
    """Synch mode's `(think)`: the cycle's messages are out, the server waits for `(done)`."""


@dataclass(frozen=True, slots=True)
class Unknown:
    kind: str
    text: str


@dataclass(frozen=True, slots=True)
class Skimmed:
    """A message of a known kind whose content a reader chose not to parse: only its shape (one
    balanced s-expression starting with its kind) was checked."""

    kind: str
    text: str


def skim(text: str) -> Skimmed | None:
    """A message's kind and text if its shape is sound, else None (cheap: no tokenising).

    >>> skim("(sense_body 0 (view_mode high normal))")
    Skimmed(kind='sense_body', text='(sense_body 0 (view_mode high normal))')
    >>> skim("(sense_body 0 (view_mode") is None
    True
    """
    kind = message_kind(text)
    if not kind or not text.endswith(")") or text.count("(") != text.count(")"):
        return None
    return Skimmed(kind, text)


Message = (
    Init
    | Reconnect
    | ServerParam
    | PlayerParam
    | PlayerType
    | ChangePlayerType
    | SenseBody
    | See
    | Hear
    | Ok
    | ErrorMessage
    | WarningMessage
    | Think
    | Unknown
    | Skimmed
)


def _value(atom: str) -> ParamValue:
    if atom.startswith('"') and atom.endswith('"') and len(atom) >= 2:
        return atom[1:-1]
    try:
        return float(atom)
    except ValueError:
        return atom


def parse_params(tree: list[SExpr], text: str) -> dict[str, ParamValue]:
    """`(NAME value)` pairs into a dict.

    Protocol 7 sends the param messages positionally (bare values, no names); those come back
    keyed by position, `"0"`, `"1"`, ...
    """
    if tree and all(isinstance(p, str) for p in tree):
        return {str(i): _value(str(p)) for i, p in enumerate(tree)}
    out: dict[str, ParamValue] = {}
    for part in tree:
        if not (
            isinstance(part, list)
            and len(part) == 2
            and isinstance(part[0], str)
            and isinstance(part[1], str)
        ):
            at = max(0, text.find(format_sexpr(part)))
            raise ProtocolError("expected (name value)", text, at)
        out[part[0]] = _value(part[1])
    return out


def _int(atom: SExpr, text: str) -> int:
    if isinstance(atom, str):
        try:
            return int(atom)
        except ValueError:
            pass
    raise ProtocolError(f"expected an integer, got {format_sexpr(atom)!r}", text, 0)


def _flatten(
    prefix: str, parts: list[SExpr], out: dict[str, tuple[ParamValue, ...]], text: str
) -> None:
    atoms: list[ParamValue] = []
    for p in parts:
        if isinstance(p, str):
            atoms.append(_value(p))
        elif p and isinstance(p[0], str):
            _flatten(f"{prefix}.{p[0]}", p[1:], out, text)
        else:
            raise ProtocolError("malformed sense_body field", text, 0)
    if atoms or prefix not in out:
        out[prefix] = tuple(atoms)


_KIND = re.compile(r"\s*\(([^\s()]*)")


def message_kind(text: str) -> str:
    """The kind of a message (its first word) without parsing it.

    >>> message_kind('(see 0 ((b) 1 2))')
    'see'
    """
    m = _KIND.match(text)
    return m.group(1) if m else ""


def parse_message(text: str, team: str | None = None, side: str | None = None) -> Message:
    """Parse one server message; `team` (the viewer's) tells teammates from opponents in a see,
    and `side` (the viewer's) names its goals and flags relative to that side (`parse_see`)."""
    kind = message_kind(text)
    if kind == "see":
        s = parse_see(text, team, side)
        return See(s.time, s)
    if kind == "":
        raise ProtocolError("a message starts with '('", text, 0)
    tree = parse_sexpr(text)
    assert isinstance(tree, list)
    args = tree[1:]
    if kind == "init":
        if len(args) != 3:
            raise ProtocolError("init takes side, unum and play mode", text, 0)
        told = args[0]
        if told not in ("l", "r"):
            raise ProtocolError(f"side must be l or r, not {format_sexpr(told)}", text, 6)
        return Init(str(told), _int(args[1], text), str(args[2]))
    if kind == "reconnect":
        if len(args) != 2 or not all(isinstance(a, str) for a in args):
            raise ProtocolError("reconnect takes side and play mode", text, 0)
        return Reconnect(str(args[0]), str(args[1]))
    if kind == "server_param":
        return ServerParam(parse_params(args, text))
    if kind == "player_param":
        return PlayerParam(parse_params(args, text))
    if kind == "player_type":
        return PlayerType(parse_params(args, text))
    if kind == "change_player_type":
        if len(args) not in (1, 2):
            raise ProtocolError("change_player_type takes unum [type]", text, 0)
        type_id = _int(args[1], text) if len(args) == 2 else None
        return ChangePlayerType(_int(args[0], text), type_id)
    if kind == "sense_body":
        if not args:
            raise ProtocolError("sense_body needs a time", text, 0)
        values: dict[str, tuple[ParamValue, ...]] = {}
        for part in args[1:]:
            if not isinstance(part, list) or not part or not isinstance(part[0], str):
                raise ProtocolError("malformed sense_body field", text, 0)
            _flatten(part[0], part[1:], values, text)
        return SenseBody(_int(args[0], text), values)
    if kind == "hear":
        if len(args) < 3:
            raise ProtocolError("hear takes time, sender and message", text, 0)
        t = _int(args[0], text)
        sender = args[1]
        rest = " ".join(format_sexpr(a) for a in args[2:])
        if isinstance(sender, str):
            try:
                direction = float(sender)
            except ValueError:
                return Hear(t, sender, rest)
            # (hear T DIR [our|opp UNUM] "msg") from a player
            return Hear(t, "player", format_sexpr(args[-1]), direction)
        raise ProtocolError("malformed hear sender", text, 0)
    if kind == "ok":
        return Ok(tuple(format_sexpr(a) for a in args))
    if kind == "error":
        return ErrorMessage(" ".join(format_sexpr(a) for a in args))
    if kind == "warning":
        return WarningMessage(" ".join(format_sexpr(a) for a in args))
    if kind == "think":
        if args:
            raise ProtocolError("think takes no arguments", text, 0)
        return Think()
    return Unknown(kind, text)
