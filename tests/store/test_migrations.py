"""The migrations build the whole schema from empty, match the models, go back down, and carry
stored rows over (0006: each import's side; 0009: no extras for the cases stored before)."""

from __future__ import annotations

import asyncio
import gzip
from datetime import UTC, datetime
from pathlib import Path

from alembic import command
from sqlalchemy import inspect, text

from understudy.cases.pace import Pace, log_pace
from understudy.store.engine import alembic_config, make_engine, migrate
from understudy.store.loader import LoadedCases, load_cases
from understudy.store.logfiles import parse_log
from understudy.store.repository import LogFile, Store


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
    tables = {"teams", "api_tokens", "case_bases", "cases", "weight_sets", "imports", "matches"}
    assert tables <= asyncio.run(_tables(url))
    command.check(alembic_config(url))  # raises when the models and the migrations differ
    command.downgrade(alembic_config(url), "base")
    assert asyncio.run(_tables(url)) <= {"alembic_version"}
    migrate(url)
    command.check(alembic_config(url))


async def _store_as_0005(url: str, logs: list[Path]) -> int:
    """A case base with one import per log, stored as revision 0005 stored them (no side)."""
    engine = make_engine(url)
    now = datetime.now(UTC)
    try:
        async with engine.begin() as conn:
            team = (
                await conn.execute(
                    text("INSERT INTO teams (name, created_at) VALUES ('t', :now) RETURNING id"),
                    {"now": now},
                )
            ).scalar_one()
            base = (
                await conn.execute(
                    text(
                        "INSERT INTO case_bases (team_id, name, version, created_at, updated_at)"
                        " VALUES (:team, 'k', 3, :now, :now) RETURNING id"
                    ),
                    {"team": team, "now": now},
                )
            ).scalar_one()
            for log in logs:
                rows = parse_log(log).rows
                if log.name.endswith(".late.lsf"):  # a log begun after kick-off
                    rows = [r for r in rows if not r[4].startswith("(see 0 ")]
                imp = (
                    await conn.execute(
                        text(
                            "INSERT INTO imports (case_base_id, file_name, sha256, size, cases,"
                            " sees, commands, malformed, errors, created_at) VALUES (:base,"
                            " :name, 'x', 1, :n, :n, :n, 0, '[]', :now) RETURNING id"
                        ),
                        {"base": base, "name": log.name, "n": len(rows), "now": now},
                    )
                ).scalar_one()
                await conn.execute(
                    text(
                        "INSERT INTO cases (case_base_id, import_id, kind, action, team, see,"
                        " line) VALUES (:base, :imp, :kind, :action, :team, :see, :line)"
                    ),
                    [
                        {
                            "base": base,
                            "imp": imp,
                            "kind": k,
                            "action": a,
                            "team": t,
                            "see": s,
                            "line": n,
                        }
                        for k, a, t, _side, s, n, _context, _extras in rows
                    ],
                )
        return int(base)
    finally:
        await engine.dispose()


async def _sides_and_version(url: str, base: int) -> tuple[dict[str, set[str | None]], int]:
    engine = make_engine(url)
    try:
        async with engine.connect() as conn:
            rows = await conn.execute(
                text(
                    "SELECT imports.file_name, cases.side FROM cases JOIN imports"
                    " ON imports.id = cases.import_id"
                )
            )
            sides: dict[str, set[str | None]] = {}
            for name, side in rows:
                sides.setdefault(name, set()).add(side)
            version = (
                await conn.execute(
                    text("SELECT version FROM case_bases WHERE id = :b"), {"b": base}
                )
            ).scalar_one()
            return sides, int(version)
    finally:
        await engine.dispose()


def test_0006_reads_each_imports_side_off_where_its_kick_off_sees_place_it(
    empty_database_url: str, pitch_logs: list[Path], tmp_path: Path
) -> None:
    url = empty_database_url
    late = tmp_path / "TeamB_3.late.lsf"
    late.write_bytes(gzip.decompress(pitch_logs[7].read_bytes()))
    logs = [pitch_logs[0], pitch_logs[6], late]
    command.upgrade(alembic_config(url), "0005")
    base = asyncio.run(_store_as_0005(url, logs))
    migrate(url)
    sides, version = asyncio.run(_sides_and_version(url, base))
    assert sides == {"TeamA_1.lsf.gz": {"l"}, "TeamB_2.lsf.gz": {"r"}, late.name: {None}}
    assert version == 4  # indexes and adaptation rules are rebuilt for the renamed scenes
    command.check(alembic_config(url))


def test_0009_leaves_the_cases_stored_before_it_without_extras(
    empty_database_url: str, small_logs: list[Path]
) -> None:
    url = empty_database_url
    command.upgrade(alembic_config(url), "0008")
    base = asyncio.run(_store_as_0005(url, small_logs[:1]))
    migrate(url)

    async def load() -> LoadedCases:
        store = Store.from_url(url)
        try:
            return await load_cases(store, base)
        finally:
            await store.close()

    loaded = asyncio.run(load())
    assert len(loaded) == len(parse_log(small_logs[0]).rows)
    assert set(loaded.extras) == {()}
    command.downgrade(alembic_config(url), "0008")  # and back down: the column goes
    command.upgrade(alembic_config(url), "head")
    command.check(alembic_config(url))


def test_0010_leaves_the_logs_imported_before_it_out_of_the_pace(
    empty_database_url: str, small_logs: list[Path]
) -> None:
    # a log imported before gaps were kept says nothing of the pace; one imported after does
    url = empty_database_url
    command.upgrade(alembic_config(url), "0009")
    asyncio.run(_store_as_0005(url, small_logs[:1]))
    migrate(url)

    async def pace_now(log: Path | None) -> Pace:
        store = Store.from_url(url)
        try:
            team = await store.team("t")
            if log is not None:
                base = await store.case_base(team.id, "k")
                await store.import_logs(base.id, [LogFile(log, log.name)])
            return (await store.case_base_detail(team.id, "k")).pace
        finally:
            await store.close()

    assert asyncio.run(pace_now(None)) == Pace()
    assert asyncio.run(pace_now(small_logs[1])) == log_pace(small_logs[1:2])
    command.downgrade(alembic_config(url), "0009")  # and back down: the column goes
    command.upgrade(alembic_config(url), "head")
    command.check(alembic_config(url))
