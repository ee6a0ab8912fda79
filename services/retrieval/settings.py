"""The retrieval service's settings, from `UNDERSTUDY_*` environment variables."""

from __future__ import annotations

from pydantic import Field, SecretStr
from pydantic_settings import BaseSettings, SettingsConfigDict

from understudy.cases.limits import DEFAULT_LIMITS, LogLimits
from understudy.retrieve.similarity import Form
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
    preload: bool = Field(
        default=False,
        description="build every case base's index at start-up, before "
        "serving (within the memory budget)",
    )
    lookup_ttl_s: float = Field(
        default=1.0,
        ge=0,
        description="how long token, case-base and weight-set lookups"
        " are reused (refreshed beside the requests after half of it)",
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
