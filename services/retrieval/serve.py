"""Running the service under uvicorn (the CLI and `python -m services.retrieval` share it)."""

from __future__ import annotations

import os

import uvicorn
from fastapi import FastAPI
from pydantic import SecretStr

from services.retrieval.app import create_app
from services.retrieval.settings import Settings
from services.workers import serve_workers

__all__ = ["app_from_environment", "serve"]


def app_from_environment() -> FastAPI:
    """The app on settings from the environment (what each worker process builds)."""
    return create_app(Settings())


def serve(settings: Settings) -> None:
    """Serve until interrupted. One worker is one process and one event loop; more are that
    many processes on one port (`services.workers`: the kernel spreads the connections over
    their sockets), each with its own index cache: a change made through one worker is seen
    at once by it and by the others within `lookup_ttl_s`, as a change made by another process
    is."""
    workers = settings.workers
    if workers <= 1:
        uvicorn.run(
            create_app(settings),
            host=settings.host,
            port=settings.port,
            log_level="warning",
            access_log=False,
        )
        return
    # the workers are new interpreters: they read the same settings from the environment
    for name, value in settings.model_dump().items():
        if value is not None:  # enums are str enums: str() is their value
            raw = value.get_secret_value() if isinstance(value, SecretStr) else value
            os.environ[f"UNDERSTUDY_{name.upper()}"] = str(raw)
    config = uvicorn.Config(
        "services.retrieval.serve:app_from_environment",
        factory=True,
        host=settings.host,
        port=settings.port,
        log_level="warning",
        access_log=False,
    )
    status = serve_workers(config, workers)
    if status:
        raise SystemExit(status)
