"""A case: what a player saw, and what it did next."""

from __future__ import annotations

from dataclasses import dataclass

from understudy.cases.context import CaseContext
from understudy.protocol.commands import Command
from understudy.soccer.scene import Scene

__all__ = ["Case", "PlayerId"]


@dataclass(frozen=True, slots=True)
class PlayerId:
    """Who a log belongs to, from its init exchange."""

    team: str
    unum: int | None = None
    side: str | None = None

    def __str__(self) -> str:
        return f"{self.team}_{self.unum if self.unum is not None else '?'}"


@dataclass(frozen=True, slots=True)
class Case:
    """A scene and the command the observed player answered it with.

    `see_text` keeps the raw message for provenance; `source`/`line` say where it was read;
    `context` is what the player knew beside the see (None: not known, as for cases stored
    before contexts were); `extras` the commands sent beside the body command `action` in the
    same answer (neck, view, attention, say: `Pairing.ANSWER` only; empty otherwise).
    """

    scene: Scene
    action: Command
    see_text: str = ""
    source: str = ""
    line: int = 0
    context: CaseContext | None = None
    extras: tuple[Command, ...] = ()
