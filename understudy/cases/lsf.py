"""`.lsf` logs: one raw protocol message per line, both directions, in arrival order.

This is the format the classic LogServer proxy wrote. A line holding a client's several commands
of one datagram (`(turn 60)(turn_neck 0)(done)`) reads as those commands, one entry each.
Files may be gzip-compressed (detected by content, not by name). Reading is streamed; a malformed
line is reported with its number and skipped, never fatal.
"""

from __future__ import annotations

import gzip
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from understudy.cases.case import PlayerId
from understudy.cases.limits import DEFAULT_LIMITS, LogLimits, note_malformed, read_lines
from understudy.protocol import (
    Command,
    Init,
    Message,
    ProtocolError,
    Reconnect,
    clean,
    is_command,
    message_kind,
    parse_line,
    skim,
    split_commands,
)

__all__ = ["LogEntry", "LogReader", "LsfWriter", "read_log"]


@dataclass(frozen=True, slots=True)
class LogEntry:
    """One parsed line: its number (1-based), its text and what it says."""

    line: int
    text: str
    item: Message | Command  # Message includes Skimmed


@dataclass
class LogReader:
    """Streams a log's entries, learning the player's identity from the init exchange.

    Teammates and opponents in a see are told apart by the team name of the player's own `init`,
    which comes first in every log; sees read before it have only unknown players. The side of
    the server's init (or reconnect) reply names every later see's goals and flags relative to
    the player's side (`understudy.soccer.sides`), so that left and right players' cases agree.
    Malformed lines are collected in `errors` (and their numbers in `malformed_lines`). Reading
    stops with `LogTooLarge` past one of `limits`; errors name the file as `source` (default:
    its path).

    Server messages whose kind is in `skim` are not parsed, only checked for shape, and come as
    `Skimmed`: a reader that needs only sees and commands (an import) skips the cost of the
    sense_body and param messages that make up most of a log.
    """

    path: str | Path
    player: PlayerId | None = None
    skim: frozenset[str] = frozenset()
    errors: list[ProtocolError] = field(default_factory=list)
    limits: LogLimits = DEFAULT_LIMITS
    source: str | None = None

    @property
    def malformed_lines(self) -> list[int]:
        return [e.line or 0 for e in self.errors]

    def __iter__(self) -> Iterator[LogEntry]:
        team: str | None = None
        side: str | None = None
        source = str(self.path) if self.source is None else self.source
        for number, raw in read_lines(self.path, self.limits, source=source):
            for text in _messages(clean(raw)):
                entry = self._entry(number, text, team, side, source)
                if entry is None:
                    continue
                item = entry.item
                if isinstance(item, Command) and item.kind in ("init", "reconnect"):
                    team, side = str(item.args[0]), None
                    self.player = PlayerId(team)
                elif isinstance(item, Init) and self.player is not None:
                    side = item.side
                    self.player = PlayerId(self.player.team, item.unum, item.side)
                elif isinstance(item, Reconnect) and self.player is not None:
                    side = item.side
                    self.player = PlayerId(self.player.team, self.player.unum, item.side)
                yield entry

    def _entry(
        self, number: int, text: str, team: str | None, side: str | None, source: str
    ) -> LogEntry | None:
        """One message as an entry, or None (noted in `errors`) when it is malformed."""
        try:
            if self.skim and message_kind(text) in self.skim and not is_command(text):
                item = skim(text) or parse_line(text, team, side)
            else:
                item = parse_line(text, team, side)
        except ProtocolError as e:
            note_malformed(self.errors, e.located(source=source, line=number), self.limits)
            return None
        return LogEntry(number, text, item)


def _messages(text: str) -> list[str]:
    """The messages of one logged line: a client that sends a cycle's commands in one datagram
    (`(turn 60)(turn_neck 0)(done)`, as agent2d-style teams do) gets one line for all of them.

    Only a line of commands is split, and only when every part is one: the server sends one
    message a datagram, and a line with anything else between its parts stays whole, to be
    reported malformed.
    """
    if not text:
        return []
    if not is_command(text):
        return [text]
    parts = split_commands(text)
    if len(parts) > 1 and all(is_command(p) for p in parts):
        return parts
    return [text]


def read_log(path: str | Path) -> tuple[list[LogEntry], LogReader]:
    """All entries of a log, and the reader (identity and errors)."""
    reader = LogReader(path)
    return list(reader), reader


class LsfWriter:
    """Writes a log line by line, flushed after each call so a crash loses at most what that call
    was writing. (A flush hands the bytes to the kernel with write(); no fsync: a crash of the
    process loses nothing already written, only one of the machine can.)"""

    def __init__(self, path: str | Path, *, compress: bool | None = None) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if compress is None:
            compress = self.path.suffix == ".gz"
        self._f: IO[str]
        if compress:
            self._f = gzip.open(self.path, "wt", encoding="utf-8")  # noqa: SIM115
        else:
            self._f = open(self.path, "w", encoding="utf-8")  # noqa: SIM115

    def _put(self, message: str | bytes) -> bool:
        text = clean(message).replace("\n", " ")
        if text:
            self._f.write(text + "\n")
        return bool(text)

    def write(self, message: str | bytes) -> None:
        """Append one message (NUL padding and line breaks removed)."""
        if self._put(message):
            self._f.flush()

    def write_all(self, messages: Iterable[str | bytes]) -> None:
        """Append several, flushed once at the end: one write() for what fits the buffer."""
        for m in messages:
            self._put(m)
        self._f.flush()

    def close(self) -> None:
        self._f.close()

    def __enter__(self) -> LsfWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
