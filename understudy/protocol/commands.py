"""Client commands: parsed into typed values and formatted back to the text the server accepts.

>>> parse_command('(dash 603.0)')
Command(kind='dash', args=(603.0,))
>>> parse_command('(init Carleton (version 9))').args
('Carleton', 9.0, False)
>>> format_command(Command('kick', (100.0, -30.5)))
'(kick 100.0 -30.5)'
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

from understudy.protocol.errors import ProtocolError
from understudy.protocol.sexpr import SExpr, parse_sexpr

__all__ = [
    "ACTION_KINDS",
    "BODY_KINDS",
    "COMMAND_KINDS",
    "Command",
    "format_command",
    "parse_command",
]

Arg = float | str | bool  # bool only in init (goalie)


@dataclass(frozen=True, slots=True)
class Command:
    """A client command: its kind and its arguments (numbers as floats, words as strings).

    `init` is the one with structure: args are (team, version, goalie).
    """

    kind: str
    args: tuple[Arg, ...] = ()

    def text(self) -> str:
        """The command as the server reads it."""
        return format_command(self)

    @property
    def numbers(self) -> tuple[float, ...]:
        """The numeric arguments, in order."""
        return tuple(a for a in self.args if isinstance(a, float) and not isinstance(a, bool))


# kind -> allowed argument shapes; "n" a number, "w" a word, "s" a word or quoted string.
_SHAPES: Final[dict[str, tuple[str, ...]]] = {
    "dash": ("n", "nn"),
    "turn": ("n",),
    "turn_neck": ("n",),
    "kick": ("nn",),
    "catch": ("n",),
    "tackle": ("n", "nw", "nn"),
    "move": ("nn",),
    "say": ("s",),
    "change_view": ("w", "ww"),
    "change_focus": ("nn",),
    "pointto": ("nn", "w"),
    "attentionto": ("ww", "wn", "w"),
    "score": ("",),
    "sense_body": ("",),
    "bye": ("",),
    "synch_see": ("",),
    "done": ("",),
    "ear": ("ww", "w", "www", "wwn"),
    "gaussian_see": ("",),
    "compression": ("n",),
    "clang": ("w", "ww", "nn"),
}

COMMAND_KINDS: Final = frozenset({*_SHAPES, "init", "reconnect"})
"""Every command kind the parser knows."""

ACTION_KINDS: Final = (
    "dash",
    "turn",
    "kick",
    "turn_neck",
    "catch",
    "tackle",
    "move",
    "say",
    "change_view",
    "pointto",
    "attentionto",
)
"""The commands that act in the world (what an imitator may answer with)."""

BODY_KINDS: Final = frozenset({"dash", "turn", "kick", "move", "catch", "tackle"})
"""The body commands: the server carries out one a cycle (neck, view, attention and say may go
beside it)."""


def _number(atom: str, text: str) -> float:
    try:
        v = float(atom)
    except ValueError:
        raise ProtocolError(
            f"expected a number, got {atom!r}", text, max(0, text.find(atom))
        ) from None
    if not math.isfinite(v):
        raise ProtocolError(f"non-finite number {atom!r}", text, max(0, text.find(atom)))
    return v


def _is_number(atom: str) -> bool:
    try:
        float(atom)
    except ValueError:
        return False
    return True


def _parse_init(tree: list[SExpr], text: str) -> Command:
    # (init TEAM [(version V)] [(goalie)])
    if len(tree) < 2 or not isinstance(tree[1], str):
        raise ProtocolError("init needs a team name", text, 0)
    team = tree[1].strip('"')
    version = 3.0  # the server's default when the client names none
    goalie = False
    for part in tree[2:]:
        if (
            isinstance(part, list)
            and len(part) == 2
            and part[0] == "version"
            and isinstance(part[1], str)
        ):
            version = _number(part[1], text)
        elif part == ["goalie"]:
            goalie = True
        else:
            raise ProtocolError("unexpected part of init", text, 0)
    return Command("init", (team, version, goalie))


def parse_command(text: str) -> Command:
    """Parse a client command; ProtocolError for anything the server would refuse as illegal."""
    tree = parse_sexpr(text)
    if not isinstance(tree, list) or not tree or not isinstance(tree[0], str):
        raise ProtocolError("a command starts with its name", text, 0)
    kind = tree[0]
    if kind == "init":
        return _parse_init(tree, text)
    if kind == "reconnect":
        if len(tree) != 3 or not all(isinstance(t, str) for t in tree[1:]):
            raise ProtocolError("reconnect takes a team and a uniform number", text, 0)
        return Command("reconnect", (str(tree[1]).strip('"'), _number(str(tree[2]), text)))
    shapes = _SHAPES.get(kind)
    if shapes is None:
        raise ProtocolError(f"unknown command {kind!r}", text, 1)
    atoms = tree[1:]
    if not all(isinstance(a, str) for a in atoms):
        raise ProtocolError(f"{kind} takes no nested arguments", text, 0)
    words = [str(a) for a in atoms]
    if kind == "say":
        # say takes the rest of the message as one string
        if not words:
            raise ProtocolError("say needs a message", text, 0)
        return Command("say", (" ".join(words),))
    shape = "".join("n" if _is_number(w) else "w" for w in words)
    if shape not in shapes:
        raise ProtocolError(
            f"{kind} takes {' or '.join(repr(s) for s in shapes)} (n number, w word),"
            f" got {shape!r}",
            text,
            0,
        )
    pairs = zip(words, shape, strict=True)
    args: tuple[Arg, ...] = tuple(_number(w, text) if s == "n" else w for w, s in pairs)
    return Command(kind, args)


def _fmt(a: Arg) -> str:
    if isinstance(a, float):
        return repr(a)
    return str(a)


def format_command(cmd: Command) -> str:
    """The text of a command, in the form the server accepts."""
    if cmd.kind == "init":
        team, version, goalie = cmd.args
        goalie_part = " (goalie)" if goalie else ""
        v = float(version)
        vtext = repr(int(v)) if v.is_integer() else repr(v)
        return f"(init {team} (version {vtext}){goalie_part})"
    if cmd.kind == "reconnect":
        team, unum = cmd.args
        return f"(reconnect {team} {int(float(unum))})"
    if not cmd.args:
        return f"({cmd.kind})"
    return "(" + cmd.kind + " " + " ".join(_fmt(a) for a in cmd.args) + ")"
