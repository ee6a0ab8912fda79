"""A retrieval app on each database, an in-process client, and teams with tokens."""

from __future__ import annotations

from collections.abc import AsyncIterator, Awaitable, Callable
from pathlib import Path

import httpx
import pytest
from fastapi import FastAPI

from services.retrieval import Settings, create_app
from tests.services.asgi import asgi_client, started

ADMIN = "admin-secret"
Headers = dict[str, str]


@pytest.fixture
def settings(database_url: str) -> Settings:
    return Settings(
        database_url=database_url,
        admin_token=ADMIN,
        max_body_bytes=64 * 1024,
        max_file_bytes=2 * 1024 * 1024,
        max_upload_bytes=4 * 1024 * 1024,
    )


@pytest.fixture
async def app(settings: Settings) -> AsyncIterator[FastAPI]:
    async with started(create_app(settings)) as app:
        yield app


@pytest.fixture
async def client(app: FastAPI) -> AsyncIterator[httpx.AsyncClient]:
    async with asgi_client(app) as c:
        yield c


MakeTeam = Callable[[str], Awaitable[Headers]]


@pytest.fixture
def make_team(client: httpx.AsyncClient) -> MakeTeam:
    """Creates a team through the admin routes; the headers that carry its token."""

    async def make(name: str) -> Headers:
        admin = {"Authorization": f"Bearer {ADMIN}"}
        r = await client.post("/admin/teams", json={"name": name}, headers=admin)
        assert r.status_code == 201, r.text
        r = await client.post(f"/admin/teams/{name}/tokens", json={}, headers=admin)
        assert r.status_code == 201, r.text
        return {"Authorization": f"Bearer {r.json()['token']}"}

    return make


async def upload(
    client: httpx.AsyncClient, headers: Headers, case_base: str, paths: list[Path], **params: str
) -> httpx.Response:
    files = [("files", (p.name, p.read_bytes(), "application/octet-stream")) for p in paths]
    return await client.post(
        f"/case-bases/{case_base}/logs", files=files, headers=headers, params=params
    )


@pytest.fixture
async def loaded(client: httpx.AsyncClient, make_team: MakeTeam, small_logs: list[Path]) -> Headers:
    """Team `alpha` with case base `k` holding two small real logs."""
    h = await make_team("alpha")
    r = await client.post("/case-bases", json={"name": "k"}, headers=h)
    assert r.status_code == 201, r.text
    r = await upload(client, h, "k", small_logs[:2])
    assert r.status_code == 200, r.text
    return h
