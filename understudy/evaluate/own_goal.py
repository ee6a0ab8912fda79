"""Kicks toward the player's own goal: a plain sign of an imitation that mixed up the sides.

A kick goes toward the player's own goal when its direction lies within `OWN_GOAL_TOLERANCE`
degrees of that goal as seen in the see the kick answers (the most recent see before it, the
pairing of `understudy.cases.pairing`). Scenes are named relative to the viewer's side
(`understudy.soccer.sides`: the log reader and `parse_see(..., side=...)` do it), so the own
goal is `g l` whichever side the player is on. The see gives directions relative
to the head and a kick's direction is relative to the body; the two agree for players that never
turn their neck (Krislet, the imitators). A kick whose see shows no own goal is not counted as
one: where the goal is cannot be told.

- `toward_own_goal`: the test for one kick;
- `own_goal_kicks`: the kicks of one player's `.lsf` log and how many of them went toward its own
  goal, its side read from the log's `init` reply; and how many of those it sent in `play_on`
  (the referee's play mode as the log heard it), apart from those of a pause, such as the one
  after a goal, in which the server refuses every kick.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Final

from understudy.cases.lsf import LogEntry, LogReader
from understudy.cases.pairing import CASE_SKIM, LogSummary, cases_from_entries
from understudy.protocol import Command, Hear, Init, Reconnect
from understudy.soccer.angles import norm_deg
from understudy.soccer.scene import ObjectType, Scene
from understudy.soccer.sides import own_goal

__all__ = ["OWN_GOAL_TOLERANCE", "OwnGoalKicks", "own_goal_kicks", "toward_own_goal"]

OWN_GOAL_TOLERANCE: Final = 15.0
"""Degrees between a kick's direction and the own goal's within which it counts as toward it."""


def toward_own_goal(scene: Scene, kick: Command, tolerance: float = OWN_GOAL_TOLERANCE) -> bool:
    """Whether `kick` (a kick command answering `scene`, a scene named relative to the
    player's side) goes within `tolerance` degrees of the player's own goal as the scene shows
    it; False when it shows none.

    >>> from understudy.protocol import parse_see
    >>> see = "(see 0 ((g l) 30 -40) ((g r) 70 10) ((b) 0.6 0))"
    >>> toward_own_goal(parse_see(see, side="l"), Command("kick", (100.0, -30.0)))
    True
    >>> toward_own_goal(parse_see(see, side="r"), Command("kick", (100.0, -30.0)))
    False
    """
    if kick.kind != "kick":
        return False
    direction = float(kick.args[1]) if len(kick.args) > 1 else 0.0
    own = own_goal("l")  # the left side's names are every viewer's
    for o in scene.objects:
        if o.type is ObjectType.GOAL and o.name == own and not o.close:
            return abs(norm_deg(direction - o.direction)) <= tolerance
    return False


@dataclass(frozen=True, slots=True)
class OwnGoalKicks:
    """One player's kicks, those of them toward its own goal, and of those the ones in play."""

    side: str | None
    kicks: int
    toward_own_goal: int
    toward_own_goal_in_play: int = 0


def own_goal_kicks(log: str | Path, tolerance: float = OWN_GOAL_TOLERANCE) -> OwnGoalKicks:
    """The kicks of one player's log, each paired with the see before it, and how many of them
    went toward its own goal (`toward_own_goal`), in all and in `play_on`; the side is the
    log's `init` reply's, the play mode the latest the referee announced."""
    side: str | None = None
    mode = "before_kick_off"

    def entries() -> Iterator[LogEntry]:
        nonlocal side, mode
        for e in LogReader(log, skim=CASE_SKIM - {"hear"}):
            if isinstance(e.item, Init | Reconnect):
                side, mode = e.item.side, e.item.play_mode
            elif isinstance(e.item, Hear) and e.item.sender == "referee":
                mode = e.item.message
            yield e

    kicks = toward = in_play = 0
    for case in cases_from_entries(entries(), LogSummary(str(log)), kinds=("kick",)):
        kicks += 1
        if side is not None and toward_own_goal(case.scene, case.action, tolerance):
            toward += 1
            in_play += mode == "play_on"
    return OwnGoalKicks(side, kicks, toward, in_play)
