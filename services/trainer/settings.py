"""The trainer's settings, from `UNDERSTUDY_*` environment variables."""

from __future__ import annotations

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from understudy.store.engine import DEFAULT_URL

__all__ = ["ENV_PREFIX", "Settings"]

ENV_PREFIX = "UNDERSTUDY_"


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix=ENV_PREFIX, extra="ignore")

    database_url: str = DEFAULT_URL
    host: str = "127.0.0.1"
    port: int = 8001
    workers: int = Field(default=1, ge=0, description="worker processes beside the API")
    heartbeat_s: float = Field(default=1.0, gt=0, description="how often a worker reports")
    lease_s: float = Field(
        default=30.0, gt=0, description="a running job without a heartbeat this long is requeued"
    )
    poll_s: float = Field(default=0.5, gt=0, description="how often an idle worker looks for jobs")
    # The paper's run (population 50, 1,000 generations, 3,000 validation and 350 base cases)
    # is 5.25e10 and its GA takes about 30 s on one core; the cap allows some 190 of those.
    max_job_cost: float = Field(
        default=1e13,
        gt=0,
        description="the most distance evaluations a job's GA may ask for: population × "
        "generations × validation cases × base cases",
    )
    # Each pair costs 56 bytes of the tensors (7 float64 terms) and is computed before the GA
    # starts; the paper's split (350 × (3,000 + 3,000)) is 2.1e6 pairs.
    max_job_pairs: int = Field(
        default=10_000_000,
        gt=0,
        description="the most case pairs whose distances a job holds: base × (validation + test)",
    )

    def environment(self) -> dict[str, str]:
        """These settings as the environment variables that give them (for a worker process)."""
        return {f"{ENV_PREFIX}{k.upper()}": str(v) for k, v in self.model_dump().items()}
