"""Game states from rcssserver's text game log (`.rcg`, ULG5/ULG6): the vision's input, recorded.

Only what the vision needs is read: each `(show T ...)` frame's ball and players (position,
velocity, body and neck angles) and the team names from `(team ...)`. A frame repeated for the
same time (the server logs stalled cycles again) keeps its first copy.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path
from typing import Final

from understudy.lsf import open_text
from understudy.vision import BallState, PlayerState, Snapshot

__all__ = ["read_snapshots"]

_BALL: Final = re.compile(r"\(\(b\) (\S+) (\S+) (\S+) (\S+)\)")
_PLAYER: Final = re.compile(
    r"\(\((l|r) (\d+)\) (\d+) (0x[0-9a-fA-F]+|\d+) (\S+) (\S+) (\S+) (\S+) (\S+) (\S+)")
_GOALIE_FLAG: Final = 0x8


def read_snapshots(path: str | Path) -> Iterator[Snapshot]:
    """Every distinct frame of a text game log, in time order."""
    teams = {"l": "", "r": ""}
    last = -1
    with open_text(path) as f:
        for line in f:
            if line.startswith("(team "):
                words = line.split()
                if len(words) >= 4:
                    teams = {"l": words[2], "r": words[3]}
                continue
            if not line.startswith("(show "):
                continue
            time = int(line.split(maxsplit=2)[1])
            if time == last:
                continue
            last = time
            b = _BALL.search(line)
            if b is None:
                continue
            ball = BallState(*(float(v) for v in b.groups()))
            players = []
            for m in _PLAYER.finditer(line):
                side, unum, _type, state, x, y, vx, vy, body, neck = m.groups()
                flags = int(state, 0)
                if flags == 0:
                    continue  # not on the field
                players.append(PlayerState(side, int(unum), teams[side], float(x), float(y),
                                           float(vx), float(vy), float(body), float(neck),
                                           goalie=bool(flags & _GOALIE_FLAG)))
            yield Snapshot(time, ball, tuple(players))
