"""A real match's summary, read from rcssserver's game log and command log, in the shape of the
practice pitch's (`understudy pitch --summary`), so that a match on either is compared by the
same code (`understudy.play.compare.team_figures`).

- the score and the teams (left, right): the game log's last `team` record;
- per player, its commands by kind (the command log's, `init` and synch mode's `done` left out),
  and of those the ones sent with the match under way (`understudy.soccer.play_modes`: the
  referee's decisions in the command log say when);
- from the game log's frames of `play_on` (one per cycle): the player's cycles on the field, the
  ones it ended within `NEAR_BALL` of the ball, its mean distance to the ball;
- its kicks that reached the ball: the server's kick counter, which counts only those (a kick
  out of reach is refused and not counted).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from understudy.cases.rcg import GameLog, PlayModeRecord, ShowRecord, TeamRecord
from understudy.cases.rcl import ClientCommand, CommandLog, RefereeDecision
from understudy.pitch.world import NEAR_BALL
from understudy.soccer.play_modes import under_way

__all__ = ["game_summary"]

_NOT_PLAY = frozenset({"init", "done"})


@dataclass
class _Player:
    side: str
    unum: int
    commands: Counter[str] = field(default_factory=Counter)
    play_commands: Counter[str] = field(default_factory=Counter)
    play_cycles: int = 0
    near_ball_cycles: int = 0
    distance_sum: float = 0.0
    ball_kicks: int = 0


def game_summary(rcg: str | Path, rcl: str | Path) -> dict[str, Any]:
    """The pitch summary's fields of a match from its `.rcg` and `.rcl` (see the module)."""
    players: dict[tuple[str, int], _Player] = {}
    teams = {"l": "", "r": ""}
    score = [0, 0]
    mode = "before_kick_off"
    time = 0

    def player(side: str, unum: int) -> _Player:
        return players.setdefault((side, unum), _Player(side, unum))

    for record in GameLog(rcg):
        if isinstance(record, TeamRecord):
            teams = {"l": record.left, "r": record.right}
            score = [record.score_left, record.score_right]
        elif isinstance(record, PlayModeRecord):
            mode = record.mode
        elif isinstance(record, ShowRecord):
            time = record.time
            ball = record.snapshot.ball
            for (side, unum), info in record.info.items():
                if info.state and "kick" in info.counts:  # a state of 0: not on the field
                    player(side, unum).ball_kicks = info.counts["kick"]
            if mode != "play_on" or record.stall:
                continue
            for s in record.snapshot.players:
                p = player(s.side, s.unum)
                d = math.hypot(ball.x - s.x, ball.y - s.y)
                p.play_cycles += 1
                p.near_ball_cycles += d <= NEAR_BALL
                p.distance_sum += d
    side_of = {name: side for side, name in teams.items() if name}
    decided = "before_kick_off"  # the referee's latest decision, in the command log's order
    for c in CommandLog(rcl):
        if isinstance(c, RefereeDecision):
            decided = c.message
        if not isinstance(c, ClientCommand) or c.unum is None or c.team not in side_of:
            continue  # a referee's decision, a coach's command, a team not on the field
        if c.command.kind not in _NOT_PLAY:
            p = player(side_of[c.team], c.unum)
            p.commands[c.command.kind] += 1
            if under_way(decided):
                p.play_commands[c.command.kind] += 1
    return {
        "score": score,
        "teams": [teams["l"], teams["r"]],
        "cycles": time,
        "time": time,
        "play_mode": mode,
        "players": [
            {
                "team": teams[p.side],
                "unum": p.unum,
                "side": p.side,
                "commands": dict(sorted(p.commands.items())),
                "play_commands": dict(sorted(p.play_commands.items())),
                "play_cycles": p.play_cycles,
                "near_ball_cycles": p.near_ball_cycles,
                "ball_distance_mean": (
                    round(p.distance_sum / p.play_cycles, 3) if p.play_cycles else None
                ),
                "ball_kicks": p.ball_kicks,
            }
            for _, p in sorted(players.items())
        ],
    }
