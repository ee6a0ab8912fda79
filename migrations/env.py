"""Alembic environment: async engines, batch mode for SQLite."""

from __future__ import annotations

import asyncio
import os

from alembic import context
from sqlalchemy.engine import Connection

from understudy.store.engine import DEFAULT_URL, make_engine, normalise_url
from understudy.store.models import Base

config = context.config
target_metadata = Base.metadata


def _url() -> str:
    return normalise_url(
        config.get_main_option("sqlalchemy.url")
        or os.environ.get("UNDERSTUDY_DATABASE_URL", DEFAULT_URL)
    )


def _configure(connection: Connection | None = None, url: str | None = None) -> None:
    context.configure(
        connection=connection,
        url=url,
        target_metadata=target_metadata,
        render_as_batch=True,
        compare_type=True,
        literal_binds=connection is None,
    )


def _run_sync(connection: Connection) -> None:
    _configure(connection)
    with context.begin_transaction():
        context.run_migrations()


async def _run_async() -> None:
    engine = make_engine(_url())
    async with engine.connect() as connection:
        await connection.run_sync(_run_sync)
        await connection.commit()
    await engine.dispose()


if context.is_offline_mode():
    _configure(url=_url())
    with context.begin_transaction():
        context.run_migrations()
else:
    asyncio.run(_run_async())
