"""Import speed: parsing logs into rows, and storing rows, measured apart.

The store's bulk path (COPY on Postgres, executemany on SQLite) is compared in the same run with
a plain reference: the same rows through SQLAlchemy's generic multi-row INSERT.
"""

from __future__ import annotations

import time
import uuid
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from sqlalchemy import insert

from understudy.store.logfiles import CaseTuple, parse_log
from understudy.store.models import CaseRow, ImportRecord
from understudy.store.repository import _BATCH, Store

__all__ = ["bench_import"]


async def _timed_insert(store: Store, rows: Sequence[CaseTuple], *, reference: bool) -> float:
    team = await store.ensure_team("bench")
    cb = await store.create_case_base(team.id, f"bench-{uuid.uuid4().hex[:8]}")
    async with store.engine.connect() as conn:
        await conn.begin()
        r = await conn.execute(
            insert(ImportRecord)
            .values(
                case_base_id=cb.id,
                file_name="bench",
                sha256="-",
                size=0,
                cases=len(rows),
                sees=0,
                commands=0,
                malformed=0,
                errors=[],
            )
            .returning(ImportRecord.id)
        )
        import_id = r.scalar_one()
        start = time.perf_counter()
        if reference:
            for i in range(0, len(rows), _BATCH):
                await conn.execute(
                    insert(CaseRow),
                    [
                        {
                            "case_base_id": cb.id,
                            "import_id": import_id,
                            "kind": k,
                            "action": a,
                            "team": t,
                            "side": side,
                            "see": s,
                            "line": n,
                            "context": ctx,
                            "extras": list(extras) if extras else None,
                        }
                        for k, a, t, side, s, n, ctx, extras in rows[i : i + _BATCH]
                    ],
                )
        else:
            await store._insert_cases(conn, cb.id, import_id, rows)
        await conn.commit()
        elapsed = time.perf_counter() - start
    await store.delete_case_base(team.id, cb.name)
    return len(rows) / elapsed


async def bench_import(url: str, logs: Sequence[Path]) -> dict[str, Any]:
    """Cases per second: parsing (one core), the store's bulk insert, the reference insert."""
    start = time.perf_counter()
    rows = [r for p in logs for r in parse_log(p).rows]
    parse_rate = len(rows) / (time.perf_counter() - start)
    store = Store.from_url(url)
    try:
        bulk = await _timed_insert(store, rows, reference=False)
        reference = await _timed_insert(store, rows, reference=True)
    finally:
        await store.close()
    return {
        "database": store.engine.dialect.name,
        "cases": len(rows),
        "parse_cases_per_s": parse_rate,
        "insert_cases_per_s": bulk,
        "reference_insert_cases_per_s": reference,
    }
