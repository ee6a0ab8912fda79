"""`understudy serve ...`: run a service."""

from __future__ import annotations

import typer

from understudy.cli.store import DatabaseUrl, database_url
from understudy.store.engine import migrate

app = typer.Typer(help="Run a service.", no_args_is_help=True)


@app.command("retrieval")
def retrieval(
    host: str = typer.Option("127.0.0.1", "--host"),
    port: int = typer.Option(8000, "--port"),
    url: str | None = DatabaseUrl,
    workers: int = typer.Option(
        1, "--workers", min=1, max=64, help="server processes on the port (one per core)"
    ),
    preload: bool = typer.Option(
        False, "--preload", help="build every case base's index before serving"
    ),
) -> None:
    """The retrieval service (admin token from UNDERSTUDY_ADMIN_TOKEN)."""
    from services.retrieval import Settings
    from services.retrieval.serve import serve

    db = database_url(url)
    migrate(db)
    serve(Settings(host=host, port=port, database_url=db, workers=workers, preload=preload))
