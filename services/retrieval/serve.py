"""Running the service under uvicorn (the CLI and `python -m services.retrieval` share it)."""

from __future__ import annotations

import uvicorn

from services.retrieval.app import create_app
from services.retrieval.settings import Settings

__all__ = ["serve"]


def serve(settings: Settings) -> None:
    """Serve until interrupted; one process, one event loop (the index is shared in memory)."""
    uvicorn.run(create_app(settings), host=settings.host, port=settings.port,
                log_level="warning", access_log=False)
