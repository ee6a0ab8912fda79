"""The trainer's settings, from `UNDERSTUDY_*` environment variables."""

from __future__ import annotations

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from understudy.store.engine import DEFAULT_URL

__all__ = ["Settings"]


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="UNDERSTUDY_", extra="ignore")

    database_url: str = DEFAULT_URL
    host: str = "127.0.0.1"
    port: int = 8001
    workers: int = Field(default=1, ge=0, description="worker processes beside the API")
    heartbeat_s: float = Field(default=1.0, gt=0, description="how often a worker reports")
    lease_s: float = Field(
        default=30.0, gt=0, description="a running job without a heartbeat this long is requeued"
    )
    poll_s: float = Field(default=0.5, gt=0, description="how often an idle worker looks for jobs")
