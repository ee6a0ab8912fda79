"""What the store hands out: small frozen values, never ORM objects."""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import datetime
from typing import Any

from understudy.cases.pace import Pace

__all__ = [
    "FEATURE_COUNT",
    "WEIGHT_COLUMNS",
    "CaseBaseDetail",
    "CaseBaseInfo",
    "Conflict",
    "FileReport",
    "ImportFailed",
    "ImportInfo",
    "IssuedToken",
    "NotFound",
    "StoreError",
    "StoredCase",
    "TeamInfo",
    "TokenInfo",
    "WeightSetInfo",
    "weight_fields",
    "weight_values",
]

WEIGHT_COLUMNS = ("ball", "goal", "flag", "line", "teammate", "opponent", "unknown")
"""The weight columns, in ObjectType order."""
FEATURE_COUNT = 5
"""How many context feature weights follow the seven in a weight set's values, when it has them
(`understudy.retrieve.weights.FEATURES`; kept in the `features` column)."""


def weight_fields(values: tuple[float, ...] | list[float]) -> dict[str, Any]:
    """A weight set's values (seven, or twelve with the features) as its row's fields."""
    n = len(WEIGHT_COLUMNS)
    if len(values) not in (n, n + FEATURE_COUNT):
        raise ValueError(
            f"a weight set has {n} values, or {n + FEATURE_COUNT} with the context features, "
            f"not {len(values)}"
        )
    fields: dict[str, Any] = {c: float(v) for c, v in zip(WEIGHT_COLUMNS, values[:n], strict=True)}
    extra = [float(v) for v in values[n:]]
    fields["features"] = extra if any(extra) else None
    return fields


def weight_values(row: Any) -> tuple[float, ...]:
    """A weight set row's values: seven, and the features' when any weighs."""
    values = tuple(float(getattr(row, c)) for c in WEIGHT_COLUMNS)
    extra = row.features
    if isinstance(extra, list) and len(extra) == FEATURE_COUNT and any(extra):
        values += tuple(float(v) for v in extra)
    return values


class StoreError(Exception):
    """Base of the store's errors; each carries a message fit to show a user."""


class NotFound(StoreError):
    pass


class Conflict(StoreError):
    pass


@dataclass(frozen=True, slots=True)
class TeamInfo:
    id: int
    name: str


@dataclass(frozen=True, slots=True)
class TokenInfo:
    """A team's API token as it is kept: never the token itself."""

    id: int
    team: str
    label: str
    created_at: datetime
    expires_at: datetime | None
    revoked_at: datetime | None


@dataclass(frozen=True, slots=True)
class IssuedToken:
    """A token just issued: the secret, shown once, and what is kept of it."""

    token: str
    info: TokenInfo


@dataclass(frozen=True, slots=True)
class CaseBaseInfo:
    id: int
    team_id: int
    name: str
    version: int
    cases: int
    created_at: datetime
    updated_at: datetime


@dataclass(frozen=True, slots=True)
class ImportInfo:
    id: int
    file_name: str
    sha256: str
    size: int
    player: str | None
    cases: int
    sees: int
    commands: int
    malformed: int
    errors: tuple[str, ...]
    created_at: datetime


@dataclass(frozen=True, slots=True)
class CaseBaseDetail:
    case_base: CaseBaseInfo
    kinds: dict[str, int]
    imports: tuple[ImportInfo, ...]
    adaptation: dict[str, Any] | None = None  # learned at `adaptation_version`
    adaptation_version: int | None = None
    pace: Pace = field(default_factory=Pace)  # the original's, from its imports' gaps


@dataclass(frozen=True, slots=True)
class StoredCase:
    """One stored case as text, and where it came from."""

    id: int
    see: str
    team: str | None  # the viewer's team (teammate vs opponent)
    side: str | None  # the viewer's side (names relative to it), None where not known
    action: str
    file_name: str
    line: int
    context: str | None = None  # the case's context as JSON text, None where not kept


@dataclass(frozen=True, slots=True)
class WeightSetInfo:
    name: str
    values: tuple[float, ...]  # seven, in ObjectType order; the features' five after, if any
    origin: str
    job_id: str | None
    metrics: dict[str, Any] | None
    updated_at: datetime


@dataclass(frozen=True, slots=True)
class FileReport:
    """What happened to one file of an import: imported, skipped (a duplicate) or failed."""

    file_name: str
    status: str
    sha256: str = ""
    size: int = 0
    player: str | None = None
    cases: int = 0
    sees: int = 0
    commands: int = 0
    malformed: int = 0
    errors: tuple[str, ...] = ()
    message: str = ""
    import_id: int | None = None

    def to_json(self) -> dict[str, Any]:
        return {f: getattr(self, f) for f in self.__slots__}


@dataclass
class ImportFailed(StoreError):
    """An import refused as a whole; nothing was written. `files` says what each file did."""

    message: str
    files: list[FileReport] = field(default_factory=list)

    def __str__(self) -> str:
        return self.message
