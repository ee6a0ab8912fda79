"""The store's API: teams and tokens, case bases, imports, weight sets, and loading cases.

Every method opens its own transaction. An import is one transaction: its import records, its
cases and the case base's new version are committed together or not at all.
"""

from __future__ import annotations

import asyncio
import hashlib
import hmac
import json
import secrets
from collections.abc import Awaitable, Callable, Collection, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from datetime import UTC, datetime
from functools import partial
from pathlib import Path
from typing import Any, cast

from sqlalchemy import Table, delete, func, insert, or_, select, text, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.ext.asyncio import AsyncConnection, AsyncEngine

from understudy.cases.limits import DEFAULT_LIMITS, LogLimits
from understudy.cases.pace import gaps_json, pace_of, stored_gaps
from understudy.cases.pairing import Pairing
from understudy.store.engine import make_engine
from understudy.store.logfiles import CaseTuple, ParsedLog, parse_log
from understudy.store.models import (
    ApiToken,
    CaseBase,
    CaseRow,
    ImportRecord,
    Team,
    WeightSetRow,
    as_utc,
)
from understudy.store.records import (
    WEIGHT_COLUMNS,
    CaseBaseDetail,
    CaseBaseInfo,
    Conflict,
    FileReport,
    ImportFailed,
    ImportInfo,
    IssuedToken,
    NotFound,
    StoredCase,
    TeamInfo,
    TokenInfo,
    WeightSetInfo,
    weight_fields,
    weight_values,
)

__all__ = ["CaseRowTuple", "LogFile", "Store", "hash_token"]

_CASES = cast(Table, CaseRow.__table__)
_BATCH = 5_000

CaseRowTuple = tuple[int, str, str | None, str | None, str, str, str | None, tuple[str, ...]]
"""A stored case as loaded: (id, see, team, side, kind, action, context JSON text or None,
extras' command texts)."""
WEIGHT_ORIGINS = ("equal", "expert", "trainer")


def hash_token(token: str) -> str:
    return hashlib.sha256(token.encode()).hexdigest()


def _now() -> datetime:
    return datetime.now(UTC)


@dataclass(frozen=True, slots=True)
class LogFile:
    """A log to import: where it is on disk, and the name to record (the uploaded file's)."""

    path: Path
    name: str


Progress = Callable[[FileReport], Awaitable[None] | None]


class Store:
    """The repository over one database."""

    def __init__(self, engine: AsyncEngine) -> None:
        self.engine = engine

    @classmethod
    def from_url(cls, url: str, **kwargs: Any) -> Store:
        return cls(make_engine(url, **kwargs))

    async def close(self) -> None:
        await self.engine.dispose()

    async def ping(self) -> None:
        """Raises when the database cannot be reached."""
        async with self.engine.connect() as conn:
            await conn.execute(text("SELECT 1"))

    # -- teams and tokens ---------------------------------------------------------------------

    async def create_team(self, name: str) -> TeamInfo:
        async with self.engine.begin() as conn:
            try:
                r = await conn.execute(
                    insert(Team).values(name=name, created_at=_now()).returning(Team.id)
                )
            except IntegrityError:
                raise Conflict(f"team {name!r} already exists") from None
            return TeamInfo(r.scalar_one(), name)

    async def team(self, name: str) -> TeamInfo:
        async with self.engine.connect() as conn:
            r = (await conn.execute(select(Team.id).where(Team.name == name))).scalar()
        if r is None:
            raise NotFound(f"no team {name!r}")
        return TeamInfo(r, name)

    async def teams(self) -> list[TeamInfo]:
        async with self.engine.connect() as conn:
            rows = await conn.execute(select(Team.id, Team.name).order_by(Team.name))
            return [TeamInfo(i, n) for i, n in rows]

    async def ensure_team(self, name: str) -> TeamInfo:
        try:
            return await self.team(name)
        except NotFound:
            try:
                return await self.create_team(name)
            except Conflict:  # created meanwhile
                return await self.team(name)

    async def new_token(
        self, team: str, label: str = "", *, expires_at: datetime | None = None
    ) -> IssuedToken:
        """A new API token for a team, in force until `expires_at` (None: until revoked). The
        secret is in the answer only: the store keeps its hash."""
        info = await self.team(team)
        token = "us_" + secrets.token_urlsafe(32)
        now = _now()
        expires = None if expires_at is None else as_utc(expires_at)
        async with self.engine.begin() as conn:
            r = await conn.execute(
                insert(ApiToken)
                .values(
                    team_id=info.id,
                    token_hash=hash_token(token),
                    label=label,
                    created_at=now,
                    expires_at=expires,
                )
                .returning(ApiToken.id)
            )
            token_id: int = r.scalar_one()
        return IssuedToken(token, TokenInfo(token_id, team, label, now, expires, None))

    async def issue_token(
        self, team: str, label: str = "", *, expires_at: datetime | None = None
    ) -> str:
        """`new_token`'s secret alone, for the callers that only hand it on."""
        return (await self.new_token(team, label, expires_at=expires_at)).token

    async def tokens(self, team: str) -> list[TokenInfo]:
        """A team's tokens, expired and revoked ones too, oldest first."""
        info = await self.team(team)
        async with self.engine.connect() as conn:
            rows = await conn.execute(
                select(
                    ApiToken.id,
                    ApiToken.label,
                    ApiToken.created_at,
                    ApiToken.expires_at,
                    ApiToken.revoked_at,
                )
                .where(ApiToken.team_id == info.id)
                .order_by(ApiToken.id)
            )
            return [
                TokenInfo(i, team, label, created, ex, rev) for i, label, created, ex, rev in rows
            ]

    async def revoke_token(self, team: str, token_id: int) -> None:
        """Revoke one of a team's tokens for good (again: a no-op); NotFound for a token of
        another team or none."""
        info = await self.team(team)
        async with self.engine.begin() as conn:
            r = await conn.execute(
                update(ApiToken)
                .where(ApiToken.id == token_id, ApiToken.team_id == info.id)
                .values(revoked_at=func.coalesce(ApiToken.revoked_at, _now()))
            )
            if r.rowcount == 0:
                raise NotFound(f"team {team!r} has no token {token_id}")

    async def team_for_token(self, token: str) -> TeamInfo | None:
        """The team of a token in force; None for one unknown, expired or revoked."""
        digest = hash_token(token)
        async with self.engine.connect() as conn:
            row = (
                await conn.execute(
                    select(ApiToken.token_hash, Team.id, Team.name)
                    .join(Team, Team.id == ApiToken.team_id)
                    .where(
                        ApiToken.token_hash == digest,
                        ApiToken.revoked_at.is_(None),
                        or_(ApiToken.expires_at.is_(None), ApiToken.expires_at > _now()),
                    )
                )
            ).first()
        if row is None or not hmac.compare_digest(row[0], digest):
            return None
        return TeamInfo(row[1], row[2])

    # -- case bases ---------------------------------------------------------------------------

    async def create_case_base(self, team_id: int, name: str) -> CaseBaseInfo:
        now = _now()
        async with self.engine.begin() as conn:
            try:
                r = await conn.execute(
                    insert(CaseBase)
                    .values(team_id=team_id, name=name, version=0, created_at=now, updated_at=now)
                    .returning(CaseBase.id)
                )
            except IntegrityError:
                raise Conflict(f"case base {name!r} already exists") from None
            return CaseBaseInfo(r.scalar_one(), team_id, name, 0, 0, now, now)

    async def ensure_case_base(self, team_id: int, name: str) -> CaseBaseInfo:
        try:
            return await self.case_base(team_id, name)
        except NotFound:
            try:
                return await self.create_case_base(team_id, name)
            except Conflict:
                return await self.case_base(team_id, name)

    def _case_base_query(self) -> Any:
        n = (
            select(func.count())
            .select_from(_CASES)
            .where(_CASES.c.case_base_id == CaseBase.id)
            .scalar_subquery()
        )
        return select(
            CaseBase.id,
            CaseBase.team_id,
            CaseBase.name,
            CaseBase.version,
            n,
            CaseBase.created_at,
            CaseBase.updated_at,
        )

    async def case_base(self, team_id: int, name: str) -> CaseBaseInfo:
        """A team's case base by name; NotFound for a name the team does not own."""
        async with self.engine.connect() as conn:
            row = (
                await conn.execute(
                    self._case_base_query().where(
                        CaseBase.team_id == team_id, CaseBase.name == name
                    )
                )
            ).first()
        if row is None:
            raise NotFound(f"no case base {name!r}")
        return CaseBaseInfo(*row)

    async def case_base_version(self, team_id: int, name: str) -> tuple[int, int]:
        """(id, version) of a team's case base: the cheap lookup a retrieval makes."""
        async with self.engine.connect() as conn:
            row = (
                await conn.execute(
                    select(CaseBase.id, CaseBase.version).where(
                        CaseBase.team_id == team_id, CaseBase.name == name
                    )
                )
            ).first()
        if row is None:
            raise NotFound(f"no case base {name!r}")
        return row[0], row[1]

    async def case_bases(self, team_id: int) -> list[CaseBaseInfo]:
        async with self.engine.connect() as conn:
            rows = await conn.execute(
                self._case_base_query().where(CaseBase.team_id == team_id).order_by(CaseBase.name)
            )
            return [CaseBaseInfo(*r) for r in rows]

    async def case_base_detail(self, team_id: int, name: str) -> CaseBaseDetail:
        """A case base with its cases counted per action kind and its imports."""
        info = await self.case_base(team_id, name)
        async with self.engine.connect() as conn:
            kinds = await conn.execute(
                select(_CASES.c.kind, func.count())
                .where(_CASES.c.case_base_id == info.id)
                .group_by(_CASES.c.kind)
                .order_by(_CASES.c.kind)
            )
            imports = await conn.execute(
                select(ImportRecord)
                .where(ImportRecord.case_base_id == info.id)
                .order_by(ImportRecord.id)
            )
            learned = (
                await conn.execute(
                    select(CaseBase.adaptation, CaseBase.adaptation_version).where(
                        CaseBase.id == info.id
                    )
                )
            ).one()
            records = list(imports)
            return CaseBaseDetail(
                info,
                {k: n for k, n in kinds},
                tuple(
                    ImportInfo(
                        r.id,
                        r.file_name,
                        r.sha256,
                        r.size,
                        r.player,
                        r.cases,
                        r.sees,
                        r.commands,
                        r.malformed,
                        tuple(r.errors or ()),
                        r.created_at,
                    )
                    for r in records
                ),
                learned[0],
                learned[1],
                pace_of(stored_gaps(r.command_gaps for r in records)),
            )

    async def adaptation(self, case_base_id: int) -> tuple[int | None, dict[str, Any] | None]:
        """(version learned at, adaptation) of a case base: (None, None) before any."""
        async with self.engine.connect() as conn:
            row = (
                await conn.execute(
                    select(CaseBase.adaptation_version, CaseBase.adaptation).where(
                        CaseBase.id == case_base_id
                    )
                )
            ).first()
        return (None, None) if row is None else (row[0], row[1])

    async def set_adaptation(
        self, case_base_id: int, version: int, adaptation: dict[str, Any]
    ) -> bool:
        """Keep what was learned of a case base at `version`; False (nothing written) when the
        case base has moved on to a newer version meanwhile, or is gone."""
        async with self.engine.begin() as conn:
            r = await conn.execute(
                update(CaseBase)
                .where(CaseBase.id == case_base_id, CaseBase.version == version)
                .values(adaptation=adaptation, adaptation_version=version)
            )
            return bool(r.rowcount)

    async def delete_case_base(self, team_id: int, name: str) -> None:
        async with self.engine.begin() as conn:
            r = await conn.execute(
                delete(CaseBase).where(CaseBase.team_id == team_id, CaseBase.name == name)
            )
            if r.rowcount == 0:
                raise NotFound(f"no case base {name!r}")

    # -- imports ------------------------------------------------------------------------------

    async def import_logs(
        self,
        case_base_id: int,
        files: Sequence[LogFile],
        *,
        force: bool = False,
        executor: Executor | None = None,
        progress: Progress | None = None,
        kinds: Collection[str] | None = None,
        limits: LogLimits = DEFAULT_LIMITS,
        pairing: Pairing = Pairing.EACH_COMMAND,
    ) -> list[FileReport]:
        """Import logs into a case base in one transaction, and bump its version once.

        `pairing` makes the cases (`understudy.cases.pairing`; under `Pairing.ANSWER` each keeps
        its extras). `kinds` keeps only the cases whose action is of those kinds (None: every
        kind). A file
        past one of `limits` (bytes once decompressed, line length, lines) fails like a corrupt
        one; its reading stops at the cap.

        A file already imported into this case base (same SHA-256) is skipped unless `force`.
        Any file that cannot be imported (truncated, corrupt, no cases) refuses the whole import
        with ImportFailed, and nothing is written. Parsing runs in `executor` (threads by
        default; pass a process pool to parse on several cores), one file ahead of the inserts.
        """
        loop = asyncio.get_running_loop()
        reports: list[FileReport] = []
        imported = 0
        seen: dict[str, str] = {}
        async with self.engine.connect() as conn:
            await conn.begin()
            try:
                # Take the write lock first: concurrent imports into one case base serialise
                # here, so the duplicate check below cannot race.
                r = await conn.execute(
                    update(CaseBase)
                    .where(CaseBase.id == case_base_id)
                    .values(version=CaseBase.version + 1, updated_at=_now())
                    .returning(CaseBase.version)
                )
                if r.first() is None:
                    raise NotFound(f"no case base with id {case_base_id}")
                jobs = [
                    loop.run_in_executor(
                        executor,
                        partial(
                            parse_log,
                            f.path,
                            kinds=kinds,
                            limits=limits,
                            name=f.name,
                            pairing=pairing,
                        ),
                    )
                    for f in files
                ]
                for f, job in zip(files, jobs, strict=True):
                    parsed = await job
                    report = await self._import_one(conn, case_base_id, f, parsed, force, seen)
                    reports.append(report)
                    if report.status == "failed":
                        for j in jobs:
                            j.cancel()
                        raise ImportFailed(f"{f.name}: {report.message}", reports)
                    if report.status == "imported":
                        imported += 1
                    if progress is not None:
                        res = progress(report)
                        if res is not None:
                            await res
                if imported:
                    await conn.commit()
                else:
                    await conn.rollback()
            except BaseException:
                await conn.rollback()
                raise
        return reports

    async def add_cases(self, case_base_id: int, source: str, rows: Sequence[CaseTuple]) -> int:
        """Store already-parsed case rows as one import (benchmarks, generated case bases);
        the case base's version bumps in the same transaction. The import's id."""
        async with self.engine.begin() as conn:
            r = await conn.execute(
                update(CaseBase)
                .where(CaseBase.id == case_base_id)
                .values(version=CaseBase.version + 1, updated_at=_now())
                .returning(CaseBase.version)
            )
            if r.first() is None:
                raise NotFound(f"no case base with id {case_base_id}")
            r = await conn.execute(
                insert(ImportRecord)
                .values(
                    case_base_id=case_base_id,
                    file_name=source,
                    sha256="",
                    size=0,
                    player=None,
                    cases=len(rows),
                    sees=0,
                    commands=0,
                    malformed=0,
                    errors=[],
                    created_at=_now(),
                )
                .returning(ImportRecord.id)
            )
            import_id: int = r.scalar_one()
            await self._insert_cases(conn, case_base_id, import_id, rows)
        return import_id

    async def _import_one(
        self,
        conn: AsyncConnection,
        case_base_id: int,
        f: LogFile,
        parsed: ParsedLog,
        force: bool,
        seen: dict[str, str],
    ) -> FileReport:
        s = parsed.summary
        assert s is not None
        player = None if s.player is None else str(s.player)
        base = dict(
            file_name=f.name,
            sha256=parsed.sha256,
            size=parsed.size,
            player=player,
            sees=s.sees,
            commands=sum(s.commands.values()),
            malformed=s.malformed,
            errors=tuple(parsed.errors),
        )
        if parsed.failure:
            return FileReport(status="failed", message=parsed.failure, **base)  # type: ignore[arg-type]
        if not force:
            earlier = seen.get(parsed.sha256)
            if earlier is None:
                row = (
                    await conn.execute(
                        select(ImportRecord.id, ImportRecord.file_name)
                        .where(
                            ImportRecord.case_base_id == case_base_id,
                            ImportRecord.sha256 == parsed.sha256,
                        )
                        .limit(1)
                    )
                ).first()
                if row is not None:
                    earlier = f"import {row[0]} ({row[1]})"
            if earlier is not None:
                return FileReport(
                    status="skipped",
                    message=f"already imported as {earlier}; force to import it again",
                    **base,  # type: ignore[arg-type]
                )
        r = await conn.execute(
            insert(ImportRecord)
            .values(
                case_base_id=case_base_id,
                cases=len(parsed.rows),
                created_at=_now(),
                command_gaps=gaps_json(parsed.gaps) or None,
                **{**base, "errors": list(parsed.errors)},
            )
            .returning(ImportRecord.id)
        )
        import_id = r.scalar_one()
        seen[parsed.sha256] = f"{f.name} in this import"
        await self._insert_cases(conn, case_base_id, import_id, parsed.rows)
        return FileReport(status="imported", cases=len(parsed.rows), import_id=import_id, **base)  # type: ignore[arg-type]

    async def _insert_cases(
        self, conn: AsyncConnection, case_base_id: int, import_id: int, rows: Sequence[CaseTuple]
    ) -> None:
        if conn.dialect.driver == "asyncpg":
            # COPY on the transaction's own connection: ~3x an executemany of INSERTs.
            raw = await conn.get_raw_connection()
            pg = raw.driver_connection
            assert pg is not None
            await pg.copy_records_to_table(
                "cases",
                columns=[
                    "case_base_id",
                    "import_id",
                    "kind",
                    "action",
                    "team",
                    "side",
                    "see",
                    "line",
                    "context",
                    "extras",
                ],
                # asyncpg takes a json column's value as its text
                records=[
                    (case_base_id, import_id, *r[:7], json.dumps(list(r[7])) if r[7] else None)
                    for r in rows
                ],
                schema_name=await pg.fetchval("SELECT current_schema()"),
            )
            return
        for start in range(0, len(rows), _BATCH):
            await conn.execute(
                insert(_CASES),
                [
                    {
                        "case_base_id": case_base_id,
                        "import_id": import_id,
                        "kind": k,
                        "action": a,
                        "team": t,
                        "side": side,
                        "see": s,
                        "line": n,
                        "context": ctx,
                        "extras": list(extras) if extras else None,
                    }
                    for k, a, t, side, s, n, ctx, extras in rows[start : start + _BATCH]
                ],
            )

    # -- weight sets --------------------------------------------------------------------------

    async def put_weight_set(
        self,
        team_id: int,
        name: str,
        values: Sequence[float],
        *,
        origin: str = "expert",
        job_id: str | None = None,
        metrics: dict[str, Any] | None = None,
    ) -> WeightSetInfo:
        """Create or replace a team's weight set (seven values, ObjectType order, and the
        context features' five after them, if any weighs)."""
        cols = weight_fields(tuple(values))
        if origin not in WEIGHT_ORIGINS:
            raise ValueError(f"origin must be one of {', '.join(WEIGHT_ORIGINS)}, not {origin!r}")
        now = _now()
        fields = dict(origin=origin, job_id=job_id, metrics=metrics, updated_at=now, **cols)
        async with self.engine.begin() as conn:
            r = await conn.execute(
                update(WeightSetRow)
                .where(WeightSetRow.team_id == team_id, WeightSetRow.name == name)
                .values(**fields)
            )
            if r.rowcount == 0:
                await conn.execute(
                    insert(WeightSetRow).values(
                        team_id=team_id, name=name, created_at=now, **fields
                    )
                )
        stored = tuple(cols[c] for c in WEIGHT_COLUMNS) + tuple(cols["features"] or ())
        return WeightSetInfo(name, stored, origin, job_id, metrics, now)

    async def weight_set(self, team_id: int, name: str) -> WeightSetInfo:
        async with self.engine.connect() as conn:
            row = (
                await conn.execute(
                    select(WeightSetRow).where(
                        WeightSetRow.team_id == team_id, WeightSetRow.name == name
                    )
                )
            ).first()
        if row is None:
            raise NotFound(f"no weight set {name!r}")
        return _weight_set(row)

    async def weight_sets(self, team_id: int) -> list[WeightSetInfo]:
        async with self.engine.connect() as conn:
            rows = await conn.execute(
                select(WeightSetRow)
                .where(WeightSetRow.team_id == team_id)
                .order_by(WeightSetRow.name)
            )
            return [_weight_set(r) for r in rows]

    async def delete_weight_set(self, team_id: int, name: str) -> None:
        async with self.engine.begin() as conn:
            r = await conn.execute(
                delete(WeightSetRow).where(
                    WeightSetRow.team_id == team_id, WeightSetRow.name == name
                )
            )
            if r.rowcount == 0:
                raise NotFound(f"no weight set {name!r}")

    # -- loading ------------------------------------------------------------------------------

    async def case_rows(self, case_base_id: int) -> tuple[int, list[CaseRowTuple]]:
        """A consistent snapshot of a case base: its version and its (id, see, team, side, kind,
        action, context, extras) rows in storage order."""
        async with self.engine.connect() as conn:
            if conn.dialect.name == "postgresql":
                await conn.execution_options(isolation_level="REPEATABLE READ")
            async with conn.begin():
                version = (
                    await conn.execute(select(CaseBase.version).where(CaseBase.id == case_base_id))
                ).scalar()
                if version is None:
                    raise NotFound(f"no case base with id {case_base_id}")
                rows = await conn.execute(
                    select(
                        _CASES.c.id,
                        _CASES.c.see,
                        _CASES.c.team,
                        _CASES.c.side,
                        _CASES.c.kind,
                        _CASES.c.action,
                        _CASES.c.context,
                        _CASES.c.extras,
                    )
                    .where(_CASES.c.case_base_id == case_base_id)
                    .order_by(_CASES.c.id)
                )
                return version, [
                    (r[0], r[1], r[2], r[3], r[4], r[5], r[6], tuple(r[7] or ())) for r in rows
                ]

    async def stored_cases(self, case_base_id: int, ids: Sequence[int]) -> dict[int, StoredCase]:
        """Some cases of a case base by database id, with the file and line each came from."""
        if not ids:
            return {}
        async with self.engine.connect() as conn:
            rows = await conn.execute(
                select(
                    _CASES.c.id,
                    _CASES.c.see,
                    _CASES.c.team,
                    _CASES.c.side,
                    _CASES.c.action,
                    ImportRecord.file_name,
                    _CASES.c.line,
                    _CASES.c.context,
                )
                .join(ImportRecord, ImportRecord.id == _CASES.c.import_id)
                .where(_CASES.c.case_base_id == case_base_id, _CASES.c.id.in_(list(ids)))
            )
            return {r[0]: StoredCase(*r) for r in rows}


def _weight_set(row: Any) -> WeightSetInfo:
    return WeightSetInfo(
        row.name,
        weight_values(row),
        row.origin,
        row.job_id,
        row.metrics,
        row.updated_at,
    )
