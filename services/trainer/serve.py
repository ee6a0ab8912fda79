"""Running the trainer: the API under uvicorn, and `workers` worker processes beside it."""

from __future__ import annotations

import asyncio
import multiprocessing as mp

import uvicorn
from sqlalchemy.engine import make_url

from services.trainer.app import create_app
from services.trainer.settings import Settings
from services.trainer.worker import serve_worker

__all__ = ["check_workers", "serve"]


def check_workers(settings: Settings) -> None:
    """SQLite serialises writers: one worker there (Postgres takes any number)."""
    if settings.workers > 1 and make_url(settings.database_url).get_backend_name() == "sqlite":
        raise ValueError("SQLite runs one trainer worker; use Postgres for more")


def _worker(settings: Settings) -> None:
    asyncio.run(
        serve_worker(
            settings.database_url,
            heartbeat_s=settings.heartbeat_s,
            lease_s=settings.lease_s,
            poll_s=settings.poll_s,
        )
    )


def serve(settings: Settings) -> None:
    """Serve until interrupted; a worker that dies is not restarted here (its job is requeued
    by the others' reaper, or by this process's next start)."""
    check_workers(settings)
    ctx = mp.get_context("spawn")
    procs = [
        ctx.Process(target=_worker, args=(settings,), daemon=True) for _ in range(settings.workers)
    ]
    for p in procs:
        p.start()
    try:
        uvicorn.run(
            create_app(settings), host=settings.host, port=settings.port, log_level="warning",
            access_log=False,
        )  # fmt: skip
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            p.join(5)
