"""The retrieval service's settings, from `UNDERSTUDY_*` environment variables."""

from __future__ import annotations

from pydantic import Field, SecretStr, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from services.conformance import PresenceRule
from understudy.cases.limits import DEFAULT_LIMITS, LogLimits
from understudy.report.replay import MAX_FRAMES
from understudy.retrieve.similarity import Form, PairCost, Similarity
from understudy.store.engine import DEFAULT_URL

__all__ = ["Settings"]

MiB = 1 << 20


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="UNDERSTUDY_", extra="ignore")

    database_url: str = DEFAULT_URL
    admin_token: SecretStr | None = Field(
        default=None,
        description="creates teams and issues their tokens; admin routes are off without it",
    )
    host: str = "127.0.0.1"
    port: int = 8000
    workers: int = Field(
        default=1,
        ge=1,
        le=64,
        description="server processes on the port (one per core for throughput)",
    )
    index_memory_mb: float = Field(
        default=2048, gt=0, description="budget for in-memory indexes (LRU)"
    )
    max_body_bytes: int = Field(default=1 * MiB, gt=0, description="largest JSON request body")
    max_upload_bytes: int = Field(
        default=512 * MiB, gt=0, description="largest log upload, all files"
    )
    max_file_bytes: int = Field(default=128 * MiB, gt=0, description="largest single uploaded log")
    max_log_bytes: int = Field(
        default=DEFAULT_LIMITS.max_bytes,
        gt=0,
        description="largest log once decompressed (checked while it streams)",
    )
    max_line_bytes: int = Field(
        default=DEFAULT_LIMITS.max_line, gt=0, description="longest line in a log"
    )
    max_log_lines: int = Field(default=DEFAULT_LIMITS.max_lines, gt=0, description="most lines")
    similarity_form: Form = Form.BOUNDED
    similarity_pair: PairCost = Field(
        default=Similarity().pair,
        description="a matched pair's cost: unranked (capped, but not the ball's where presence"
        " ranks by it), sensor (unranked, the ball's gap weighed at the server's resolution),"
        " capped or plain",
    )
    similarity_presence: PresenceRule = Field(
        default=Similarity().presence,
        description="cases that differ from the query in seeing the ball or a goal rank last:"
        " all, at_ball (the goals count only with the ball within kicking reach) or none;"
        " true and false, as before, are all and none",
    )
    preload: bool = Field(
        default=False,
        description="build every case base's index at start-up, before "
        "serving (within the memory budget)",
    )
    retrieve_budget: int = Field(
        default=50_000_000,
        gt=0,
        description="the most estimated work one /retrieve or /retrieve/batch may ask for, in"
        " case comparisons (queries × cases × the matching's cost, understudy.retrieve.cost;"
        " about a second of one core); past it 413, saying how to split the batch",
    )
    inline_work: int = Field(
        default=250_000,
        ge=0,
        description="a single query estimated at no more than this is answered on the event"
        " loop (a thread's hand-off costs more); batches and longer queries run in the pool",
    )
    work_threads: int = Field(
        default=1,
        ge=1,
        le=64,
        description="threads running batches and long queries, per server process (the event"
        " loop keeps a core of its own for the short queries meanwhile)",
    )
    team_concurrency: int = Field(
        default=2,
        ge=1,
        le=1024,
        description="batches and long queries of one team in a server process at once,"
        " running or waiting; past it 429 with Retry-After",
    )
    refusal_delay_s: float = Field(
        default=1.0,
        ge=0,
        le=60,
        description="how long a request over the budget (413) or past its team's limit (429)"
        " waits for its answer: a client that sends again at once then costs one refusal per"
        " connection per delay",
    )
    lookup_ttl_s: float = Field(
        default=1.0,
        ge=0,
        description="how long token, case-base and weight-set lookups"
        " are reused (refreshed beside the requests after half of it)",
    )

    max_match_bytes: int = Field(
        default=256 * MiB,
        gt=0,
        description="largest uploaded game or command log once decompressed (a 6,000-cycle"
        " match of 22 players is ~40 MB of .rcg); checked while it streams",
    )
    max_match_lines: int = Field(
        default=1_000_000,
        gt=0,
        description="most lines in an uploaded game or command log (a 6,000-cycle match's"
        " .rcl holds ~300,000)",
    )
    max_match_cycles: int = Field(
        default=MAX_FRAMES, gt=0, le=100_000, description="most cycles in an uploaded match"
    )
    max_matches: int = Field(
        default=1000, gt=0, description="most matches one team may hold (409 past it)"
    )

    @field_validator("similarity_presence", mode="before")
    @classmethod
    def _presence_flag(cls, v: object) -> object:
        # presence was a flag: UNDERSTUDY_SIMILARITY_PRESENCE=false must still turn it off
        if isinstance(v, str) and v.strip().lower() in ("true", "false"):
            return v.strip().lower() == "true"
        return v

    @property
    def match_limits(self) -> LogLimits:
        """The caps an uploaded match's game and command logs are read under."""
        return LogLimits(
            max_bytes=self.max_match_bytes,
            max_line=self.max_line_bytes,
            max_lines=self.max_match_lines,
            max_malformed=1,
        )

    @property
    def log_limits(self) -> LogLimits:
        """The caps an uploaded log is read under."""
        return LogLimits(
            max_bytes=self.max_log_bytes,
            max_line=self.max_line_bytes,
            max_lines=self.max_log_lines,
            max_malformed=DEFAULT_LIMITS.max_malformed,
        )
