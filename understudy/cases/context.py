"""A case's context: what the player knew beside the see when it acted.

The paper's first limitation: a case holds only what one see shows. The context adds what the
rest of the message stream told the player before it acted:

- the body sense (`sense_body`): stamina, speed, head angle (to the body), view mode;
- the play mode: the init reply's, then the referee's;
- the last action command it sent (its kind and numbers);
- memory: for the ball and each goal out of view, where it was last seen (egocentric, as then
  seen) and how many sees ago.

The see's own change values (distance and direction change, facing) are in its `Scene` already.
A case's context is the one as of its see (`pairing.cases_from_entries`): a body sense that
comes between the see and the command is not in it, as a live query, made when the see
arrives, cannot know it either.

`ContextTracker` keeps the context up as a stream goes by, one message at a time: the log
readers (`follow`) and the live imitator and shadow (`see`, `sense_body`, `hear`, `sent`) use
the same one, so a case imported from a log and a query built live carry the same context.

>>> from understudy.protocol import Command, parse_see
>>> t = ContextTracker()
>>> t.see(parse_see("(see 0 ((b) 5 0))").objects)
>>> t.sent(Command("dash", (80.0,)))
>>> t.see(parse_see("(see 1 ((f c) 20 0))").objects)
>>> c = t.now()
>>> c.last_action, c.memory
(Command(kind='dash', args=(80.0,)), (Remembered(name='b', distance=5.0, direction=0.0, age=1),))
>>> CaseContext.from_json(c.to_json()) == c
True
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Final

from understudy.protocol import (
    ACTION_KINDS,
    Command,
    Hear,
    Init,
    ProtocolError,
    Reconnect,
    See,
    SenseBody,
    Skimmed,
    message_kind,
    parse_command,
    parse_message,
    parse_see,
)
from understudy.soccer.scene import SeenObject

if TYPE_CHECKING:  # lsf imports case, which imports this module
    from understudy.cases.lsf import LogEntry

__all__ = ["REMEMBERED", "Body", "CaseContext", "ContextTracker", "Remembered", "head_angle"]

REMEMBERED: Final = ("b", "g l", "g r")
"""The objects a context remembers when out of view: the ball and the two goals."""

_TEXT_MAX: Final = 64  # a play mode or view mode is a word or two: anything longer is refused
_AGE_MAX: Final = 1 << 20
# the body sense's fields a context keeps, read off a skimmed message's text (the full parse of
# every sense_body would double what reading a log's cases costs); the full parse reads the
# same atoms, as floats
_BODY_FIELD: Final = re.compile(
    r"\((stamina|speed|head_angle|view_mode) ([^()\s]+)(?: ([^()\s]+))?"
)


def _number(v: object, where: str) -> float | None:
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ValueError(f"context {where}: expected a finite number or null, got {v!r}")
    return float(v)


def _text(v: object, where: str) -> str | None:
    if v is None:
        return None
    if not isinstance(v, str) or len(v) > _TEXT_MAX:
        raise ValueError(f"context {where}: expected a string of at most {_TEXT_MAX} characters")
    return v


@dataclass(frozen=True, slots=True)
class Body:
    """The latest body sense: stamina, speed (m/cycle), head angle (degrees), view mode
    (`quality width`, as `high normal`); None where the server did not send it."""

    stamina: float | None = None
    speed: float | None = None
    head_angle: float | None = None
    view_mode: str | None = None


@dataclass(frozen=True, slots=True)
class Remembered:
    """An object out of view: where it was last seen (distance, direction as then seen) and
    how many sees ago."""

    name: str
    distance: float
    direction: float
    age: int


@dataclass(frozen=True, slots=True)
class CaseContext:
    """What a player knew beside its latest see (see the module)."""

    body: Body | None = None
    play_mode: str | None = None
    last_action: Command | None = None
    memory: tuple[Remembered, ...] = ()

    def remembered(self, name: str) -> Remembered | None:
        """The memory of one object, None when it is in view or was never seen."""
        return next((m for m in self.memory if m.name == name), None)

    def to_json(self) -> dict[str, Any]:
        """The context as JSON (what the store keeps and `/retrieve` takes)."""
        b = self.body
        return {
            "body": None
            if b is None
            else {
                "stamina": b.stamina,
                "speed": b.speed,
                "head_angle": b.head_angle,
                "view_mode": b.view_mode,
            },
            "play_mode": self.play_mode,
            "last_action": None if self.last_action is None else self.last_action.text(),
            "memory": [
                {"name": m.name, "distance": m.distance, "direction": m.direction, "age": m.age}
                for m in self.memory
            ],
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> CaseContext:
        """A context from `to_json`'s shape; missing fields are unknown; errors name the field."""
        body = data.get("body")
        b: Body | None = None
        if body is not None:
            if not isinstance(body, Mapping):
                raise ValueError("context body: expected an object or null")
            b = Body(
                _number(body.get("stamina"), "body.stamina"),
                _number(body.get("speed"), "body.speed"),
                _number(body.get("head_angle"), "body.head_angle"),
                _text(body.get("view_mode"), "body.view_mode"),
            )
        action = _text(data.get("last_action"), "last_action")
        last: Command | None = None
        if action is not None:
            try:
                last = parse_command(action)
            except ValueError as e:
                raise ValueError(f"context last_action: {e}") from None
            if last.kind not in ACTION_KINDS:
                raise ValueError(f"context last_action: {last.kind!r} is not an action")
        memory = data.get("memory") or []
        if not isinstance(memory, list) or len(memory) > len(REMEMBERED):
            raise ValueError(f"context memory: expected at most {len(REMEMBERED)} objects")
        seen: list[Remembered] = []
        for i, m in enumerate(memory):
            where = f"memory[{i}]"
            if not isinstance(m, Mapping) or m.get("name") not in REMEMBERED:
                raise ValueError(f"context {where}: expected an object named one of {REMEMBERED}")
            d = _number(m.get("distance"), f"{where}.distance")
            a = _number(m.get("direction"), f"{where}.direction")
            age = m.get("age")
            if d is None or a is None or d < 0:
                raise ValueError(f"context {where}: needs a distance >= 0 and a direction")
            if not isinstance(age, int) or isinstance(age, bool) or not 0 <= age <= _AGE_MAX:
                raise ValueError(f"context {where}.age: expected a whole number of sees")
            seen.append(Remembered(m["name"], d, a, age))
        if len({m.name for m in seen}) != len(seen):
            raise ValueError("context memory: an object is remembered twice")
        return cls(b, _text(data.get("play_mode"), "play_mode"), last, tuple(seen))


def head_angle(context: CaseContext | None) -> float | None:
    """The head angle the body sense gave, relative to the body; None where it is not known.

    >>> head_angle(CaseContext(body=Body(head_angle=30.0))), head_angle(None)
    (30.0, None)
    """
    return None if context is None or context.body is None else context.body.head_angle


def _finite(v: object) -> float | None:
    return v if isinstance(v, float) and math.isfinite(v) else None


class ContextTracker:
    """The context kept up as a player's messages go by (see the module)."""

    def __init__(self) -> None:
        self.body: Body | None = None
        self.play_mode: str | None = None
        self.last_action: Command | None = None
        self.memory: tuple[Remembered, ...] = ()
        self._sees = 0
        self._last_seen: dict[str, tuple[float, float, int]] = {}

    def now(self) -> CaseContext:
        """The context as of the latest message."""
        return CaseContext(self.body, self.play_mode, self.last_action, self.memory)

    def see(self, objects: Iterable[SeenObject]) -> None:
        """A see came: what of the remembered objects it shows, and so what is out of view."""
        self._sees += 1
        shown = {
            o.name: o
            for o in objects
            if o.name in REMEMBERED and not o.close and o.distance is not None
        }
        self.memory = tuple(
            Remembered(name, d, a, self._sees - when)
            for name, (d, a, when) in sorted(self._last_seen.items())
            if name not in shown
        )
        for name, o in shown.items():
            assert o.distance is not None
            self._last_seen[name] = (o.distance, o.direction, self._sees)

    def sense_body(self, item: SenseBody) -> None:
        """A body sense came."""
        v = item.values

        def first(name: str) -> float | None:
            got = v.get(name)
            return _finite(got[0]) if got else None

        mode = v.get("view_mode")
        self.body = Body(
            first("stamina"),
            first("speed"),
            first("head_angle"),
            " ".join(str(x) for x in mode)[:_TEXT_MAX] if mode else None,
        )

    def skimmed(self, item: Skimmed) -> None:
        """A message the reader only shape-checked: a body sense or a hear, read as cheaply as
        what the context needs of it allows."""
        if item.kind == "sense_body":
            fields: dict[str, tuple[str, str | None]] = {}
            for m in _BODY_FIELD.finditer(item.text):
                fields.setdefault(m[1], (m[2], m[3]))

            def first(name: str) -> float | None:
                got = fields.get(name)
                if got is None:
                    return None
                try:
                    return _finite(float(got[0]))
                except ValueError:
                    return None

            mode = fields.get("view_mode")
            self.body = Body(
                first("stamina"),
                first("speed"),
                first("head_angle"),
                " ".join(x for x in mode if x is not None)[:_TEXT_MAX] if mode else None,
            )
        elif item.kind == "hear" and "referee" in item.text:
            heard = parse_message(item.text)
            if isinstance(heard, Hear):
                self.hear(heard)

    def hear(self, item: Hear) -> None:
        """A hear came: the referee's changes the play mode."""
        if item.sender == "referee":
            self.play_mode = item.message[:_TEXT_MAX]

    def init(self, item: Init | Reconnect) -> None:
        """The init (or reconnect) reply: the first play mode."""
        self.play_mode = item.play_mode[:_TEXT_MAX]

    def sent(self, command: Command) -> None:
        """The player sent a command; an action one is the next case's last action."""
        if command.kind in ACTION_KINDS:
            self.last_action = command

    def message(self, item: object) -> None:
        """Any parsed message or command, dispatched to the methods above."""
        if isinstance(item, See):
            self.see(item.scene.objects)
        elif isinstance(item, SenseBody):
            self.sense_body(item)
        elif isinstance(item, Hear):
            self.hear(item)
        elif isinstance(item, Init | Reconnect):
            self.init(item)
        elif isinstance(item, Skimmed):
            self.skimmed(item)

    def server_text(self, text: str, team: str | None, side: str | None) -> None:
        """A server message as it came (live: the imitator and the shadow), read as a log's
        reader reads it (sees named relative to `side`); malformed ones are passed over."""
        kind = message_kind(text)
        try:
            if kind == "see":
                self.see(parse_see(text, team, side).objects)
            elif kind in ("sense_body", "hear"):
                self.skimmed(Skimmed(kind, text))
            elif kind in ("init", "reconnect"):
                self.message(parse_message(text))
        except ProtocolError:
            pass  # what the log reader would count as a malformed line

    def follow(self, entries: Iterable[LogEntry]) -> Iterator[LogEntry]:
        """The entries, unchanged, keeping the context up: when an entry is yielded, `now()`
        is the context before it (a command's case takes the context it was sent in)."""
        for e in entries:
            item = e.item
            if not isinstance(item, Command):
                self.message(item)
            yield e
            if isinstance(item, Command):
                self.sent(item)
