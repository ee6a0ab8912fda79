"""The matches a team uploaded, kept as replays: add, list, get, the replay's bytes, delete.

A match belongs to one team: every read and delete is by the team's id and the match's, so
another team's id finds nothing (`NotFound`, as for an id that never existed). The replay is
stored as the gzipped compact JSON of `understudy.report.replay`, which the store does not read:
it keeps what the service hands it. A team holds at most `max_matches` (a `Conflict` past it).
"""

from __future__ import annotations

import uuid
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

from sqlalchemy import delete, func, insert, select
from sqlalchemy.ext.asyncio import AsyncEngine

from understudy.store.models import MatchRow
from understudy.store.records import Conflict, NotFound

__all__ = ["MatchInfo", "MatchUpload", "Matches"]


@dataclass(frozen=True, slots=True)
class MatchUpload:
    """What is known of a match when it is stored: its logs' names and figures."""

    file_name: str
    label: str
    left: str
    right: str
    score_left: int
    score_right: int
    cycles: int
    players: int
    commands: bool
    originals: bool
    sha256: str
    size: int
    replay_bytes: int


@dataclass(frozen=True, slots=True)
class MatchInfo:
    id: str
    team_id: int
    upload: MatchUpload
    created_at: datetime


_COLUMNS = (
    MatchRow.id, MatchRow.team_id, MatchRow.file_name, MatchRow.label, MatchRow.left,
    MatchRow.right, MatchRow.score_left, MatchRow.score_right, MatchRow.cycles,
    MatchRow.players, MatchRow.commands, MatchRow.originals, MatchRow.sha256, MatchRow.size,
    MatchRow.replay_bytes, MatchRow.created_at,
)  # fmt: skip


def _info(r: Any) -> MatchInfo:
    return MatchInfo(r[0], r[1], MatchUpload(*r[2:-1]), r[-1])


class Matches:
    """The matches table over one engine."""

    def __init__(self, engine: AsyncEngine, max_matches: int = 1000) -> None:
        self.engine = engine
        self.max_matches = max_matches

    async def add(self, team_id: int, upload: MatchUpload, replay: bytes) -> MatchInfo:
        """Store a match's replay (gzipped JSON) for a team; its new id in the answer."""
        match_id = uuid.uuid4().hex
        now = datetime.now(UTC)
        async with self.engine.begin() as conn:
            held = (
                await conn.execute(
                    select(func.count()).select_from(MatchRow).where(MatchRow.team_id == team_id)
                )
            ).scalar_one()
            if held >= self.max_matches:
                raise Conflict(
                    f"the team holds {held} matches, the most it may: delete one first"
                    " (DELETE /matches/{id})"
                )
            values = {f: getattr(upload, f) for f in MatchUpload.__dataclass_fields__}
            await conn.execute(
                insert(MatchRow).values(
                    id=match_id, team_id=team_id, replay=replay, created_at=now, **values
                )
            )
        return MatchInfo(match_id, team_id, upload, now)

    async def matches(self, team_id: int, limit: int = 200) -> list[MatchInfo]:
        """A team's matches, newest first."""
        async with self.engine.connect() as conn:
            rows = await conn.execute(
                select(*_COLUMNS)
                .where(MatchRow.team_id == team_id)
                .order_by(MatchRow.created_at.desc(), MatchRow.id)
                .limit(limit)
            )
            return [_info(r) for r in rows]

    async def match(self, team_id: int, match_id: str) -> MatchInfo:
        async with self.engine.connect() as conn:
            r = (
                await conn.execute(
                    select(*_COLUMNS).where(MatchRow.team_id == team_id, MatchRow.id == match_id)
                )
            ).first()
        if r is None:
            raise NotFound(f"no match {match_id!r}")
        return _info(r)

    async def replay(self, team_id: int, match_id: str) -> bytes:
        """The match's replay as stored: gzipped JSON."""
        async with self.engine.connect() as conn:
            r = (
                await conn.execute(
                    select(MatchRow.replay).where(
                        MatchRow.team_id == team_id, MatchRow.id == match_id
                    )
                )
            ).scalar()
        if r is None:
            raise NotFound(f"no match {match_id!r}")
        return bytes(r)

    async def delete(self, team_id: int, match_id: str) -> None:
        async with self.engine.begin() as conn:
            r = await conn.execute(
                delete(MatchRow).where(MatchRow.team_id == team_id, MatchRow.id == match_id)
            )
        if r.rowcount == 0:
            raise NotFound(f"no match {match_id!r}")
