"""Running the trainer: the API under uvicorn, and `workers` worker processes beside it."""

from __future__ import annotations

import uvicorn
from sqlalchemy.engine import make_url

from services.trainer.app import create_app
from services.trainer.settings import Settings
from services.trainer.supervisor import Supervisor

__all__ = ["check_workers", "serve"]


def check_workers(settings: Settings) -> None:
    """SQLite serialises writers: one worker there (Postgres takes any number)."""
    if settings.workers > 1 and make_url(settings.database_url).get_backend_name() == "sqlite":
        raise ValueError("SQLite runs one trainer worker; use Postgres for more")


def serve(settings: Settings) -> None:
    """Serve until SIGINT or SIGTERM; the workers start and stop with the API (see
    `services.trainer.supervisor`), and die with it however it dies."""
    check_workers(settings)
    uvicorn.run(
        create_app(settings, Supervisor(settings)), host=settings.host, port=settings.port,
        log_level="warning", access_log=False,
    )  # fmt: skip
