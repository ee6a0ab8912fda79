"""`.lsf` logs: one raw protocol message per line, both directions, in arrival order.

This is the format the classic LogServer proxy wrote. Files may be gzip-compressed (detected by
content, not by name). Reading is streamed; a malformed line is reported with its number and
skipped, never fatal.
"""

from __future__ import annotations

import gzip
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from understudy.cases.case import PlayerId
from understudy.protocol import (
    Command,
    Init,
    Message,
    ProtocolError,
    clean,
    is_command,
    message_kind,
    parse_line,
    skim,
)

__all__ = ["LogEntry", "LogReader", "LsfWriter", "open_text", "read_log"]

_GZIP_MAGIC = b"\x1f\x8b"


def open_text(path: str | Path) -> IO[str]:
    """Open a log for reading as text, gunzipping when the content is gzip."""
    with open(path, "rb") as probe:
        head = probe.read(2)
    if head == _GZIP_MAGIC:
        return gzip.open(path, "rt", encoding="utf-8", errors="replace")
    return open(path, encoding="utf-8", errors="replace")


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
    which comes first in every log; sees read before it have only unknown players.
    Malformed lines are collected in `errors` (and their numbers in `malformed_lines`).

    Server messages whose kind is in `skim` are not parsed, only checked for shape, and come as
    `Skimmed`: a reader that needs only sees and commands (an import) skips the cost of the
    sense_body and param messages that make up most of a log.
    """

    path: str | Path
    player: PlayerId | None = None
    skim: frozenset[str] = frozenset()
    errors: list[ProtocolError] = field(default_factory=list)
    name: str | None = None  # what errors call the file (an upload's own name); its path if None

    @property
    def malformed_lines(self) -> list[int]:
        return [e.line or 0 for e in self.errors]

    def __iter__(self) -> Iterator[LogEntry]:
        team: str | None = None
        source = self.name or str(self.path)
        with open_text(self.path) as f:
            for number, raw in enumerate(f, 1):
                text = clean(raw)
                if not text:
                    continue
                try:
                    if self.skim and message_kind(text) in self.skim and not is_command(text):
                        item = skim(text) or parse_line(text, team)
                    else:
                        item = parse_line(text, team)
                except ProtocolError as e:
                    self.errors.append(e.located(source=source, line=number))
                    continue
                if isinstance(item, Command) and item.kind in ("init", "reconnect"):
                    team = str(item.args[0])
                    self.player = PlayerId(team)
                elif isinstance(item, Init) and self.player is not None:
                    self.player = PlayerId(self.player.team, item.unum, item.side)
                yield LogEntry(number, text, item)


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
