"""Reading one uploaded or local log into case rows, ready for a bulk insert.

Runs in a worker (thread or process): it only parses, it never touches the database.
"""

from __future__ import annotations

import hashlib
import json
import zlib
from collections import Counter
from collections.abc import Collection
from dataclasses import dataclass, field
from pathlib import Path

from understudy.cases.context import ContextTracker
from understudy.cases.limits import DEFAULT_LIMITS, LogLimits, LogTooLarge
from understudy.cases.lsf import LogReader
from understudy.cases.pace import GapCounter
from understudy.cases.pairing import CONTEXT_SKIM, LogSummary, Pairing, cases_from_entries
from understudy.protocol import format_command
from understudy.store.models import TEAM_NAME_MAX

__all__ = ["CaseTuple", "ParsedLog", "parse_log", "sha256_of"]

CaseTuple = tuple[str, str, str | None, str | None, str, int, str | None, tuple[str, ...]]
"""(kind, command text, viewer team, viewer side, see text, line, context JSON text or None,
extras' command texts): one case as the store keeps it (no extras: stored as NULL)."""

MAX_ERRORS_KEPT = 20


@dataclass
class ParsedLog:
    path: str
    sha256: str
    size: int
    rows: list[CaseTuple] = field(default_factory=list)
    summary: LogSummary | None = None
    errors: list[str] = field(default_factory=list)  # the first malformed lines, described
    failure: str = ""  # why the file cannot be imported at all, or ""
    gaps: Counter[int] = field(default_factory=Counter)  # cycles between body commands


def sha256_of(path: str | Path) -> tuple[str, int]:
    """The file's SHA-256 (hex) and size in bytes."""
    h = hashlib.sha256()
    size = 0
    with open(path, "rb") as f:
        while chunk := f.read(1 << 20):
            h.update(chunk)
            size += len(chunk)
    return h.hexdigest(), size


def parse_log(
    path: str | Path,
    *,
    pairing: Pairing = Pairing.EACH_COMMAND,
    kinds: Collection[str] | None = None,
    limits: LogLimits = DEFAULT_LIMITS,
    name: str | None = None,
) -> ParsedLog:
    """The case rows of one log; a truncated, corrupt, case-less or oversized file (past one of
    `limits`, checked while it streams) sets `failure`. Under `Pairing.ANSWER` each row keeps
    the case's extras. Messages name the file `name` (default:
    its path), so a server's temporary path never reaches a user."""
    digest, size = sha256_of(path)
    out = ParsedLog(str(path), digest, size)
    source = str(path) if name is None else name
    reader = LogReader(path, skim=CONTEXT_SKIM, limits=limits, source=source)
    summary = LogSummary(source)
    rows = out.rows
    counter = GapCounter(out.gaps)  # the player's pace, counted as the log streams past
    try:
        tracker = ContextTracker()
        for case in cases_from_entries(
            counter.watch(reader), summary, pairing=pairing, kinds=kinds, context=tracker
        ):
            player = reader.player
            team, side = (player.team, player.side) if player is not None else (None, None)
            action = format_command(case.action)
            ctx = None if case.context is None else json.dumps(case.context.to_json())
            extras = tuple(format_command(c) for c in case.extras)
            rows.append(
                (case.action.kind, action, team, side, case.see_text, case.line, ctx, extras)
            )
    except (EOFError, OSError, zlib.error) as e:
        out.failure = f"truncated or corrupt file: {e}"
    except LogTooLarge as e:
        # what was read of it is dropped now, not held until the whole import is refused
        rows.clear()
        out.failure = f"refused at {e.reason}"
    summary.player = reader.player
    summary.malformed = len(reader.errors)
    summary.malformed_lines = reader.malformed_lines
    out.summary = summary
    out.errors = [str(e) for e in reader.errors[:MAX_ERRORS_KEPT]]
    longest = max((len(r[2]) for r in rows if r[2]), default=0)
    if not out.failure and longest > TEAM_NAME_MAX:
        out.failure = (
            f"the player's team name is {longest} characters long: at most {TEAM_NAME_MAX} are kept"
        )
    if not out.failure and not rows:
        out.failure = (
            f"no cases in the file ({summary.sees} sees, "
            f"{sum(summary.commands.values())} commands, {summary.malformed} "
            "malformed lines): not a player's log?"
        )
    return out
