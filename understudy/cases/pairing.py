"""Cases from a log: each command paired with the most recent see before it.

The policy is explicit because players differ: Krislet acts on its own 200 ms timer, so some sees
get no command and some get several.

- `Pairing.EACH_COMMAND` (the default): every action command becomes a case with the latest see
  before it; a see followed by two commands gives two cases.
- `Pairing.FIRST_COMMAND`: only the first action command after each see counts; later commands
  before the next see are dropped (counted as `commands_dropped`).
- `Pairing.ANSWER`: a case is the first datagram after each see (the commands of one logged
  line): its body command (`BODY_KINDS`) is the action and the other action commands beside it
  (turn_neck, change_view, attentionto, say, pointto) are the case's `extras`. A player such as
  Pyrus2D answers each see with one datagram holding all of them. Later datagrams before the
  next see, and a second body command in the datagram, are dropped (`commands_dropped`); a see
  whose answer holds no body command makes no case (`sees_without_command`). `kinds` filters
  the body command; extras are always kept.

Commands before the first see have no scene and make no case (`commands_without_see`). Only
commands that act on the world (ACTION_KINDS) pair; `init`, `bye`, `sense_body` and the like never
do. Which of the action kinds a learner keeps is the caller's choice (`kinds`).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Collection, Iterable, Iterator
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path

from understudy.cases.case import Case, PlayerId
from understudy.cases.context import CaseContext, ContextTracker
from understudy.cases.lsf import LogEntry, LogReader
from understudy.protocol import ACTION_KINDS, BODY_KINDS, Command, See, Skimmed

__all__ = [
    "CASE_SKIM",
    "CONTEXT_SKIM",
    "LogSummary",
    "Pairing",
    "cases_from_entries",
    "read_cases",
    "summarise",
]

CASE_SKIM = frozenset(
    {"sense_body", "hear", "server_param", "player_param", "player_type", "change_player_type"}
)
"""The kinds a case reader only shape-checks: cases need sees and commands, and these make up
most of a log's lines (`logs summary` still parses every line)."""

CONTEXT_SKIM = CASE_SKIM
"""What a reader of cases with their contexts only shape-checks: the same (the context tracker
reads what it needs of a skimmed body sense or hear off its text)."""


class Pairing(StrEnum):
    EACH_COMMAND = "each-command"
    FIRST_COMMAND = "first-command"
    ANSWER = "answer"


@dataclass
class LogSummary:
    """What a log holds; `to_json()` is the stable shape of `understudy logs summary --json`."""

    path: str
    player: PlayerId | None = None
    messages: Counter[str] = field(default_factory=Counter)
    sees: int = 0
    commands: Counter[str] = field(default_factory=Counter)
    cases: int = 0
    sees_without_command: int = 0
    commands_without_see: int = 0
    commands_dropped: int = 0
    malformed: int = 0
    malformed_lines: list[int] = field(default_factory=list)

    def to_json(self) -> dict[str, object]:
        return {
            "path": self.path,
            "player": None
            if self.player is None
            else {"team": self.player.team, "unum": self.player.unum},
            "messages": dict(self.messages),
            "sees": self.sees,
            "commands": dict(self.commands),
            "cases": self.cases,
            "sees_without_command": self.sees_without_command,
            "commands_without_see": self.commands_without_see,
            "malformed": self.malformed,
            "malformed_lines": self.malformed_lines[:10],
        }


def cases_from_entries(
    entries: Iterable[LogEntry],
    summary: LogSummary,
    *,
    pairing: Pairing = Pairing.EACH_COMMAND,
    kinds: Collection[str] | None = None,
    context: ContextTracker | None = None,
) -> Iterator[Case]:
    """Pair commands with sees, counting into `summary` as it goes; with a `context` tracker
    (which must see every entry: read with CONTEXT_SKIM) each case carries the context as of
    its see, which is what a live query, made when the see arrives, knows too."""
    if context is not None:
        entries = context.follow(entries)
    if pairing is Pairing.ANSWER:
        yield from _answers(entries, summary, kinds, context)
        return
    last: LogEntry | None = None
    at_see: CaseContext | None = None
    answered = True  # whether the latest see has had a command
    wanted = set(ACTION_KINDS if kinds is None else kinds)
    for e in entries:
        item = e.item
        if isinstance(item, Command):
            if not _count_command(summary, item, last is not None):
                continue
            if answered and pairing is Pairing.FIRST_COMMAND:
                summary.commands_dropped += 1
                continue
            answered = True
            if item.kind not in wanted:
                continue
            assert last is not None and isinstance(last.item, See)  # _count_command checked it
            summary.cases += 1
            yield Case(last.item.scene, item, last.text, summary.path, last.line, at_see)
        else:
            if isinstance(item, See):
                if not answered:
                    summary.sees_without_command += 1
                last, answered = e, False
                if context is not None:
                    at_see = context.now()
            _count_message(summary, item)
    if last is not None and not answered:
        summary.sees_without_command += 1


def _count_command(summary: LogSummary, item: Command, after_see: bool) -> bool:
    """A command, counted; whether it may pair (an action command after some see)."""
    summary.messages[item.kind] += 1
    summary.commands[item.kind] += 1
    if item.kind not in ACTION_KINDS:
        return False
    if not after_see:
        summary.commands_without_see += 1
        return False
    return True


def _count_message(summary: LogSummary, item: object) -> None:
    """A message that is not a command, counted by kind (a see also as a see)."""
    kind = item.kind if isinstance(item, Skimmed) else type(item).__name__
    if isinstance(item, See):
        kind = "see"
        summary.sees += 1
    summary.messages[_KIND_NAMES.get(kind, kind)] += 1


def _answers(
    entries: Iterable[LogEntry],
    summary: LogSummary,
    kinds: Collection[str] | None,
    context: ContextTracker | None,
) -> Iterator[Case]:
    """`Pairing.ANSWER` (the module's text): one case per see, from the first datagram after it."""
    wanted = set(ACTION_KINDS if kinds is None else kinds)
    see: LogEntry | None = None
    at_see: CaseContext | None = None
    answer: list[Command] = []  # the action commands of the datagram being read
    answer_line = 0  # its line; 0: none begun since the latest see
    answered = True  # the latest see's datagram is over

    def finish() -> Iterator[Case]:
        nonlocal answered
        if see is None or answered or not answer_line:
            return
        answered = True
        bodies = [c for c in answer if c.kind in BODY_KINDS]
        summary.commands_dropped += max(0, len(bodies) - 1)
        if not bodies:
            summary.sees_without_command += 1
            return
        if bodies[0].kind not in wanted:
            return
        assert isinstance(see.item, See)
        extras = tuple(c for c in answer if c.kind not in BODY_KINDS)
        summary.cases += 1
        yield Case(see.item.scene, bodies[0], see.text, summary.path, see.line, at_see, extras)

    for e in entries:
        if e.line != answer_line:
            yield from finish()
        item = e.item
        if isinstance(item, Command):
            if not _count_command(summary, item, see is not None):
                continue
            if answered:
                summary.commands_dropped += 1
            else:
                if not answer_line:
                    answer_line = e.line
                answer.append(item)
            continue
        if isinstance(item, See):
            if see is not None and not answered and not answer_line:
                summary.sees_without_command += 1
            see, answered, answer, answer_line = e, False, [], 0
            if context is not None:
                at_see = context.now()
        _count_message(summary, item)
    yield from finish()
    if see is not None and not answered:
        summary.sees_without_command += 1


_KIND_NAMES = {
    "Init": "init",
    "Reconnect": "reconnect",
    "ServerParam": "server_param",
    "PlayerParam": "player_param",
    "PlayerType": "player_type",
    "ChangePlayerType": "change_player_type",
    "SenseBody": "sense_body",
    "Hear": "hear",
    "Ok": "ok",
    "ErrorMessage": "error",
    "WarningMessage": "warning",
    "Think": "think",
}


def read_cases(
    path: str | Path,
    *,
    pairing: Pairing = Pairing.EACH_COMMAND,
    kinds: Collection[str] | None = None,
    source: str | None = None,
    context: bool = True,
) -> tuple[list[Case], LogSummary]:
    """Every case of one log, with its context unless `context` is false, and its summary (the
    CASE_SKIM kinds are only shape-checked); `source` names the file in errors (default: its
    path)."""
    reader = LogReader(path, skim=CASE_SKIM, source=source)
    summary = LogSummary(str(path))
    tracker = ContextTracker() if context else None
    cases = list(cases_from_entries(reader, summary, pairing=pairing, kinds=kinds, context=tracker))
    _finish(summary, reader)
    return cases, summary


def summarise(path: str | Path, *, pairing: Pairing = Pairing.EACH_COMMAND) -> LogSummary:
    """The summary of one log, without keeping its cases."""
    reader = LogReader(path)
    summary = LogSummary(str(path))
    for _ in cases_from_entries(reader, summary, pairing=pairing):
        pass
    _finish(summary, reader)
    return summary


def _finish(summary: LogSummary, reader: LogReader) -> None:
    summary.player = reader.player
    summary.malformed = len(reader.errors)
    summary.malformed_lines = reader.malformed_lines
