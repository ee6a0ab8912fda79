"""The migrations build the whole schema from empty, match the models, and go back down."""

from __future__ import annotations

import asyncio

from alembic import command
from sqlalchemy import inspect

from understudy.store.engine import alembic_config, make_engine, migrate


async def _tables(url: str) -> set[str]:
    engine = make_engine(url)
    try:
        async with engine.connect() as conn:
            return set(await conn.run_sync(lambda c: inspect(c).get_table_names()))
    finally:
        await engine.dispose()


def test_upgrade_check_downgrade(empty_database_url: str) -> None:
    url = empty_database_url
    migrate(url)
    assert {"teams", "api_tokens", "case_bases", "cases", "weight_sets", "imports"} <= asyncio.run(
        _tables(url)
    )
    command.check(alembic_config(url))  # raises when the models and the migrations differ
    command.downgrade(alembic_config(url), "base")
    assert asyncio.run(_tables(url)) <= {"alembic_version"}
    migrate(url)
    command.check(alembic_config(url))
