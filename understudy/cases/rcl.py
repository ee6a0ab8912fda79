"""rcssserver's text command log (`.rcl`; gzip allowed), streamed.

One line per message the server received from a client, or referee decision, stamped with the
simulator time and, from rcssserver 12, the stoppage count (`T,S`: the S-th stalled cycle at
time T, e.g. before kick-off or during a goal pause):

    303,50\tRecv TeamA_1: (dash 67.0)
    303,51\t(referee kick_off_l)

A line holds one datagram, so a client that sends a cycle's commands together (agent2d-style
teams: `(turn 60.00)(change_view wide)(turn_neck 0.0)(done)`) gets them on one line; each is a
`ClientCommand` of its own, as the server carries each out.

A command received at `T,S` arrived after the cycle `T,S` was simulated and takes effect in the
next one. A malformed line is collected in `errors` (with its line number) and skipped.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

from understudy.cases.limits import GAME_LIMITS, LogLimits, note_malformed, read_lines
from understudy.protocol import Command, ProtocolError, parse_command, split_commands

__all__ = ["ClientCommand", "CommandLog", "RefereeDecision"]

_STAMP: Final = re.compile(r"(\d+)(?:,(\d+))?\t(.*)")
_RECV: Final = re.compile(r"Recv (.+?)_(\d+|Coach): (.*)")


@dataclass(frozen=True, slots=True)
class ClientCommand:
    """One command from a player (`unum`) or a team's online coach (`unum` None)."""

    line: int
    time: int
    stoppage: int
    team: str
    unum: int | None
    text: str
    command: Command


@dataclass(frozen=True, slots=True)
class RefereeDecision:
    line: int
    time: int
    stoppage: int
    message: str  # e.g. "kick_off_l"


@dataclass
class CommandLog:
    """Streams a command log's client commands and referee decisions, in the log's order."""

    path: str | Path
    errors: list[ProtocolError] = field(default_factory=list)
    limits: LogLimits = GAME_LIMITS
    source: str | None = None  # names the file in errors (default: its path)

    def __iter__(self) -> Iterator[ClientCommand | RefereeDecision]:
        source = str(self.path) if self.source is None else self.source
        for number, line in read_lines(self.path, self.limits, source=source):
            if not line.strip():
                continue
            m = _STAMP.fullmatch(line)
            if m is None:
                expected = "expected 'TIME[,STOPPAGE]<TAB>message'"
                error = ProtocolError(expected, line, 0, source=source, line=number)
                note_malformed(self.errors, error, self.limits)
                continue
            time, stoppage = int(m.group(1)), int(m.group(2) or 0)
            body = m.group(3).strip()
            if body.startswith("(referee "):
                yield RefereeDecision(number, time, stoppage, body[len("(referee ") : -1])
                continue
            r = _RECV.fullmatch(body)
            if r is None:
                continue  # what the server sent or said (Send ..., hear): not a command
            team, who, datagram = r.group(1), r.group(2), r.group(3).strip()
            for text in split_commands(datagram):
                try:
                    command = parse_command(text)
                except ProtocolError as e:
                    located = e.located(source=source, line=number)
                    note_malformed(self.errors, located, self.limits)
                    continue
                yield ClientCommand(
                    number,
                    time,
                    stoppage,
                    team,
                    None if who == "Coach" else int(who),
                    text,
                    command,
                )
