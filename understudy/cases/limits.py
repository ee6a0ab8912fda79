"""Caps on what reading one log may cost, enforced while it streams.

A log arrives from anyone (an upload, a file handed to `understudy import`), often gzipped, so
its size on disk says little: a megabyte can inflate to a gigabyte on one line, or to millions of
tiny lines. Every reader of logs reads through `read_lines`, which stops at the first cap it
passes with a `LogTooLarge` naming the file, the line and the cap, so memory and time stay
bounded whatever the file holds.
"""

from __future__ import annotations

import gzip
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, cast

from understudy.protocol import ProtocolError

__all__ = [
    "DEFAULT_LIMITS",
    "GAME_LIMITS",
    "KiB",
    "LogLimits",
    "LogTooLarge",
    "MiB",
    "is_gzip",
    "note_malformed",
    "read_lines",
]

KiB = 1024
MiB = 1024 * KiB

_GZIP_MAGIC = b"\x1f\x8b"


@dataclass(frozen=True, slots=True)
class LogLimits:
    """The most one log may hold: bytes after decompression, bytes in one line, lines, and
    malformed lines (a file that is mostly noise is not a log)."""

    max_bytes: int = 64 * MiB
    max_line: int = 64 * KiB
    max_lines: int = 250_000
    max_malformed: int = 10_000

    def __post_init__(self) -> None:
        for name in ("max_bytes", "max_line", "max_lines", "max_malformed"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be at least 1, not {getattr(self, name)}")


# A player's log of a whole match is ~7 MB in ~20,000 lines of at most ~3 KB: the defaults
# leave about ten times that. A match's game log (.rcg) holds every player's every cycle, and its
# command log (.rcl) every player's commands, so they get ten times a full match of their own.
DEFAULT_LIMITS = LogLimits()
GAME_LIMITS = LogLimits(max_bytes=512 * MiB, max_lines=2_500_000)


class LogTooLarge(ValueError):
    """A log that passes one of its caps: reading stopped there."""

    def __init__(self, source: str, line: int, what: str, cap: str, limit: int) -> None:
        self.source = source
        self.line = line
        self.cap = cap
        self.limit = limit
        self.reason = f"line {line}: more than {limit:,} {what} (the {cap} cap)"
        super().__init__(f"{source}: {self.reason}")


def is_gzip(path: str | Path) -> bool:
    """Whether the file's content is gzip (told by its first bytes, not by its name)."""
    with open(path, "rb") as probe:
        return probe.read(2) == _GZIP_MAGIC


def _open_binary(path: str | Path) -> IO[bytes]:
    if is_gzip(path):
        return cast(IO[bytes], gzip.open(path, "rb"))
    return open(path, "rb")


def read_lines(
    path: str | Path, limits: LogLimits = DEFAULT_LIMITS, *, source: str | None = None
) -> Iterator[tuple[int, str]]:
    """Each line of a log (gunzipped when its content is gzip), numbered from 1 and without its
    line break, as UTF-8 text (undecodable bytes replaced); raises LogTooLarge at the first cap
    passed. `source` names the file in errors (default: its path).

    >>> import tempfile, os
    >>> with tempfile.NamedTemporaryFile("wb", suffix=".lsf", delete=False) as f:
    ...     _ = f.write(b"(see 0)\\n" * 3)
    >>> list(read_lines(f.name))
    [(1, '(see 0)'), (2, '(see 0)'), (3, '(see 0)')]
    >>> list(read_lines(f.name, LogLimits(max_lines=2), source="x.lsf"))
    Traceback (most recent call last):
    ...
    understudy.cases.limits.LogTooLarge: x.lsf: line 3: more than 2 lines (the max_lines cap)
    >>> os.unlink(f.name)
    """
    name = str(path) if source is None else source
    total = 0
    # binary reads with a length bound: a text iterator would build a gigabyte line in memory
    # before handing it over
    with _open_binary(path) as f:
        number = 0
        while raw := f.readline(limits.max_line + 2):
            number += 1
            total += len(raw)
            if total > limits.max_bytes:
                raise LogTooLarge(name, number, "bytes in the file", "max_bytes", limits.max_bytes)
            if number > limits.max_lines:
                raise LogTooLarge(name, number, "lines", "max_lines", limits.max_lines)
            body = raw.rstrip(b"\r\n")
            if len(body) > limits.max_line:
                raise LogTooLarge(name, number, "bytes in one line", "max_line", limits.max_line)
            yield number, body.decode("utf-8", errors="replace")


def note_malformed(errors: list[ProtocolError], error: ProtocolError, limits: LogLimits) -> None:
    """Keep one more malformed line's (located) error; past `max_malformed`, stop reading."""
    errors.append(error)
    if len(errors) > limits.max_malformed:
        where = error.source or "the log"
        cap = limits.max_malformed
        raise LogTooLarge(where, error.line or 0, "malformed lines", "max_malformed", cap)
