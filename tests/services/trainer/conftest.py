"""A trainer app on each database, an in-process client, and a team with a small case base."""

from __future__ import annotations

from collections.abc import AsyncIterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest
from fastapi import FastAPI

from services.trainer import Settings, create_app
from tests.services.asgi import asgi_client, started
from understudy.store.repository import LogFile, Store


@dataclass(frozen=True)
class Team:
    id: int
    headers: dict[str, str]
    cases: int  # in case base "k"


@pytest.fixture
def settings(database_url: str) -> Settings:
    return Settings(database_url=database_url, heartbeat_s=0.1, lease_s=3.0, poll_s=0.05)


@pytest.fixture
async def store(database_url: str) -> AsyncIterator[Store]:
    s = Store.from_url(database_url)
    yield s
    await s.close()


@pytest.fixture
async def team(store: Store, small_logs: list[Path]) -> Team:
    """Team `alpha`, its token, and case base `k` (two small real logs) plus `k2` (one)."""
    t = await store.create_team("alpha")
    token = await store.issue_token("alpha")
    cb = await store.create_case_base(t.id, "k")
    await store.import_logs(cb.id, [LogFile(p, p.name) for p in small_logs[:2]])
    cb2 = await store.create_case_base(t.id, "k2")
    await store.import_logs(cb2.id, [LogFile(small_logs[2], "c.lsf.gz")])
    n = (await store.case_base(t.id, "k")).cases
    return Team(t.id, {"Authorization": f"Bearer {token}"}, n)


@pytest.fixture
async def app(settings: Settings) -> AsyncIterator[FastAPI]:
    async with started(create_app(settings)) as app:
        yield app


@pytest.fixture
async def client(app: FastAPI) -> AsyncIterator[httpx.AsyncClient]:
    async with asgi_client(app) as c:
        yield c


SMALL = {"base": 40, "validation": 60, "test": 50}
QUICK_GA = {"population": 8, "generations": 5}


def job_body(**over: object) -> dict[str, object]:
    body: dict[str, object] = {
        "case_base": "k", "split": SMALL, "ga": QUICK_GA, "seed": 3, "weight_set": "learned",
    }  # fmt: skip
    body.update(over)
    return body
