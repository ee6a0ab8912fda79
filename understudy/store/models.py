"""The database schema: teams and their tokens, case bases, cases, weight sets, imports, and
the matches a team uploaded for replay.

A case row keeps what the log said (the raw see text, the viewer's team, the command text): the
scene is re-parsed when an index is built, which measured faster end to end than storing and
decoding a second, parsed encoding (see `understudy.store.loader`).
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from sqlalchemy import (
    JSON,
    BigInteger,
    Boolean,
    DateTime,
    Float,
    ForeignKey,
    Index,
    Integer,
    LargeBinary,
    MetaData,
    String,
    Text,
    TypeDecorator,
    UniqueConstraint,
)
from sqlalchemy.engine import Dialect
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column

__all__ = [
    "TEAM_NAME_MAX",
    "ApiToken",
    "Base",
    "CaseBase",
    "CaseRow",
    "ImportRecord",
    "MatchRow",
    "Team",
    "TrainingJob",
    "UtcDateTime",
    "WeightSetRow",
    "as_utc",
]

# Named constraints so that migrations (and SQLite batch mode) can refer to them.
NAMING = {
    "ix": "ix_%(column_0_label)s",
    "uq": "uq_%(table_name)s_%(column_0_N_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}

TEAM_NAME_MAX = 64
"""The longest team name kept (a team's, and a case's viewer team read from its log)."""

# SQLite autoincrements only INTEGER PRIMARY KEY; Postgres gets a 64-bit id for cases.
_BigId = BigInteger().with_variant(Integer(), "sqlite")


def _now() -> datetime:
    return datetime.now(UTC)


def as_utc(t: datetime) -> datetime:
    """The same moment in UTC; a naive datetime is taken as UTC already."""
    return t.replace(tzinfo=UTC) if t.tzinfo is None else t.astimezone(UTC)


class UtcDateTime(TypeDecorator[datetime]):
    """A moment, stored in UTC and read back aware, in UTC, on every database: SQLite keeps no
    offset and handed back naive datetimes, which the APIs then served as local times."""

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        return None if value is None else as_utc(value)

    def process_result_value(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        return None if value is None else as_utc(value)


class Base(DeclarativeBase):
    metadata = MetaData(naming_convention=NAMING)


class Team(Base):
    __tablename__ = "teams"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(TEAM_NAME_MAX), unique=True)
    created_at: Mapped[datetime] = mapped_column(UtcDateTime(), default=_now)


class ApiToken(Base):
    """A team's API token; only its SHA-256 is stored (tokens are 256-bit random, not passwords)."""

    __tablename__ = "api_tokens"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    team_id: Mapped[int] = mapped_column(ForeignKey("teams.id", ondelete="CASCADE"), index=True)
    token_hash: Mapped[str] = mapped_column(String(64), unique=True)
    label: Mapped[str] = mapped_column(String(128), default="")
    created_at: Mapped[datetime] = mapped_column(UtcDateTime(), default=_now)
    # a token past `expires_at` or with `revoked_at` set finds no team (kept for the record)
    expires_at: Mapped[datetime | None] = mapped_column(UtcDateTime(), nullable=True)
    revoked_at: Mapped[datetime | None] = mapped_column(UtcDateTime(), nullable=True)


class CaseBase(Base):
    __tablename__ = "case_bases"
    __table_args__ = (UniqueConstraint("team_id", "name"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    team_id: Mapped[int] = mapped_column(ForeignKey("teams.id", ondelete="CASCADE"), index=True)
    name: Mapped[str] = mapped_column(String(128))
    version: Mapped[int] = mapped_column(Integer, default=0)
    created_at: Mapped[datetime] = mapped_column(UtcDateTime(), default=_now)
    updated_at: Mapped[datetime] = mapped_column(UtcDateTime(), default=_now)
    # what adapted reuse learned of the cases (`understudy.reuse.adaptation.Adaptation`), and
    # the version it was learned at: a newer version (an import) makes it stale
    adaptation: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    adaptation_version: Mapped[int | None] = mapped_column(Integer, nullable=True)


class ImportRecord(Base):
    """One imported log file: where it came from and what it held."""

    __tablename__ = "imports"
    __table_args__ = (Index("ix_imports_case_base_sha256", "case_base_id", "sha256"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    case_base_id: Mapped[int] = mapped_column(ForeignKey("case_bases.id", ondelete="CASCADE"))
    file_name: Mapped[str] = mapped_column(String(512))
    sha256: Mapped[str] = mapped_column(String(64))
    size: Mapped[int] = mapped_column(BigInteger)
    player: Mapped[str | None] = mapped_column(String(128), nullable=True)
    cases: Mapped[int] = mapped_column(Integer)
    sees: Mapped[int] = mapped_column(Integer)
    commands: Mapped[int] = mapped_column(Integer)
    malformed: Mapped[int] = mapped_column(Integer)
    errors: Mapped[list[str]] = mapped_column(JSON, default=list)
    # the cycles between the player's body commands (`understudy.cases.pace`): {"2": 90, ...}
    command_gaps: Mapped[dict[str, int] | None] = mapped_column(JSON, nullable=True)
    created_at: Mapped[datetime] = mapped_column(UtcDateTime(), default=_now)


class CaseRow(Base):
    """A stored case. Its id orders the case base (ties in k-NN go to the case stored first)."""

    __tablename__ = "cases"
    __table_args__ = (Index("ix_cases_case_base_id_id", "case_base_id", "id"),)

    id: Mapped[int] = mapped_column(_BigId, primary_key=True, autoincrement=True)
    case_base_id: Mapped[int] = mapped_column(ForeignKey("case_bases.id", ondelete="CASCADE"))
    import_id: Mapped[int] = mapped_column(ForeignKey("imports.id", ondelete="CASCADE"), index=True)
    kind: Mapped[str] = mapped_column(String(32))
    action: Mapped[str] = mapped_column(Text)
    team: Mapped[str | None] = mapped_column(String(TEAM_NAME_MAX), nullable=True)
    # the viewer's side (l or r), which names the see's goals and flags relative to it; None
    # where it is not known (rows stored before it was kept, logs without an init reply)
    side: Mapped[str | None] = mapped_column(String(1), nullable=True)
    see: Mapped[str] = mapped_column(Text)
    line: Mapped[int] = mapped_column(Integer)
    # the case's context as JSON text (CaseContext.to_json); None for rows stored before it was
    # kept: the empty context
    context: Mapped[str | None] = mapped_column(Text, nullable=True)
    # the commands sent beside the body command in the same answer (Case.extras: neck, view,
    # attention, say), as their texts; None where there are none (other pairings, older rows)
    extras: Mapped[list[str] | None] = mapped_column(JSON, nullable=True)


class WeightSetRow(Base):
    """Seven per-type weights (ObjectType order), and where they came from."""

    __tablename__ = "weight_sets"
    __table_args__ = (UniqueConstraint("team_id", "name"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    team_id: Mapped[int] = mapped_column(ForeignKey("teams.id", ondelete="CASCADE"), index=True)
    name: Mapped[str] = mapped_column(String(128))
    ball: Mapped[float] = mapped_column(Float)
    goal: Mapped[float] = mapped_column(Float)
    flag: Mapped[float] = mapped_column(Float)
    line: Mapped[float] = mapped_column(Float)
    teammate: Mapped[float] = mapped_column(Float)
    opponent: Mapped[float] = mapped_column(Float)
    unknown: Mapped[float] = mapped_column(Float)
    # the context features' weights (weights.FEATURES order); None: all 0, as before them
    features: Mapped[list[float] | None] = mapped_column(JSON, nullable=True)
    origin: Mapped[str] = mapped_column(String(16))  # equal | expert | trainer
    job_id: Mapped[str | None] = mapped_column(String(64), nullable=True)
    metrics: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    created_at: Mapped[datetime] = mapped_column(UtcDateTime(), default=_now)
    updated_at: Mapped[datetime] = mapped_column(UtcDateTime(), default=_now)


class TrainingJob(Base):
    """A weight-learning job: its request, who runs it (claim, heartbeat) and how it ended.

    status: queued -> running -> succeeded | failed | cancelled; a running job whose worker
    stops heartbeating is requeued once (`attempts` counts claims), then failed.
    """

    __tablename__ = "training_jobs"
    __table_args__ = (Index("ix_training_jobs_status_created_at", "status", "created_at"),)

    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    team_id: Mapped[int] = mapped_column(ForeignKey("teams.id", ondelete="CASCADE"), index=True)
    case_base_id: Mapped[int] = mapped_column(ForeignKey("case_bases.id", ondelete="CASCADE"))
    test_case_base_id: Mapped[int | None] = mapped_column(
        ForeignKey("case_bases.id", ondelete="CASCADE"), nullable=True
    )
    weight_set: Mapped[str] = mapped_column(String(128))
    request: Mapped[dict[str, Any]] = mapped_column(JSON)
    status: Mapped[str] = mapped_column(String(16))
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    worker: Mapped[str | None] = mapped_column(String(128), nullable=True)
    cancel_requested: Mapped[bool] = mapped_column(Boolean, default=False)
    generation: Mapped[int] = mapped_column(Integer, default=0)
    generations: Mapped[int] = mapped_column(Integer)
    best_fitness: Mapped[float | None] = mapped_column(Float, nullable=True)
    eta_s: Mapped[float | None] = mapped_column(Float, nullable=True)
    # the best fitness so far after each generation, written with each heartbeat
    history: Mapped[list[float] | None] = mapped_column(JSON, nullable=True)
    result: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    error: Mapped[str | None] = mapped_column(Text, nullable=True)
    created_at: Mapped[datetime] = mapped_column(UtcDateTime(), default=_now)
    started_at: Mapped[datetime | None] = mapped_column(UtcDateTime(), nullable=True)
    heartbeat_at: Mapped[datetime | None] = mapped_column(UtcDateTime(), nullable=True)
    finished_at: Mapped[datetime | None] = mapped_column(UtcDateTime(), nullable=True)


class MatchRow(Base):
    """A match a team uploaded (its game log, perhaps its command log and puppets' answers),
    kept as its replay: `understudy.report.replay`'s compact JSON, gzipped. The logs themselves
    are not kept: the replay is what is shown."""

    __tablename__ = "matches"
    __table_args__ = (Index("ix_matches_team_id_created_at", "team_id", "created_at"),)

    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    team_id: Mapped[int] = mapped_column(ForeignKey("teams.id", ondelete="CASCADE"))
    file_name: Mapped[str] = mapped_column(String(512))
    label: Mapped[str] = mapped_column(String(128), default="")
    left: Mapped[str] = mapped_column(String(TEAM_NAME_MAX))
    right: Mapped[str] = mapped_column(String(TEAM_NAME_MAX))
    score_left: Mapped[int] = mapped_column(Integer)
    score_right: Mapped[int] = mapped_column(Integer)
    cycles: Mapped[int] = mapped_column(Integer)
    players: Mapped[int] = mapped_column(Integer)
    commands: Mapped[bool] = mapped_column(Boolean)  # whether a command log came with it
    originals: Mapped[bool] = mapped_column(Boolean)  # whether puppets' answers did
    sha256: Mapped[str] = mapped_column(String(64))  # of the uploaded game log
    size: Mapped[int] = mapped_column(BigInteger)  # bytes uploaded, all files
    replay_bytes: Mapped[int] = mapped_column(Integer)  # the replay's JSON, uncompressed
    replay: Mapped[bytes] = mapped_column(LargeBinary)  # gzipped
    created_at: Mapped[datetime] = mapped_column(UtcDateTime(), default=_now)
