"""Health, readiness, metrics, the OpenAPI document, and the index cache's memory budget."""

from __future__ import annotations

from pathlib import Path

import httpx
from fastapi import FastAPI

from services.retrieval import Settings, create_app
from tests.services.asgi import asgi_client, started
from tests.services.retrieval.conftest import Headers

SEE = "(see 1 ((b) 5.5 -3) ((f c) 20 4))"


async def test_health_ready_metrics(client: httpx.AsyncClient, loaded: Headers) -> None:
    assert (await client.get("/healthz")).json() == {"status": "ok"}
    assert (await client.get("/readyz")).json() == {"status": "ready"}
    r = await client.post("/retrieve", headers=loaded, json={"case_base": "k", "see": SEE})
    assert r.status_code == 200
    text = (await client.get("/metrics")).text
    assert (
        'understudy_http_request_duration_seconds_bucket{le="0.01",method="POST"'
        ',route="/retrieve",status="200"}' in text
    )
    assert "understudy_retrievals_total 1.0" in text
    assert "understudy_index_cases{" in text and "understudy_index_build_seconds_count 1.0" in text


async def test_not_ready_without_a_database() -> None:
    # A server nobody listens on. (A SQLite file in a missing folder fails too, but aiosqlite's
    # worker thread then answers into the test's event loop after it has closed.)
    settings = Settings(database_url="postgresql+asyncpg://postgres@127.0.0.1:9/none")
    app = create_app(settings)
    transport = httpx.ASGITransport(app=app)
    async with (
        app.router.lifespan_context(app),
        httpx.AsyncClient(transport=transport, base_url="http://t") as c,
    ):
        r = await c.get("/readyz")
    assert r.status_code == 503 and "database" in r.json()["detail"]


async def test_openapi_document(client: httpx.AsyncClient) -> None:
    doc = (await client.get("/openapi.json")).json()
    paths = doc["paths"]
    for p in (
        "/retrieve",
        "/retrieve/batch",
        "/case-bases",
        "/case-bases/{name}",
        "/case-bases/{name}/logs",
        "/weight-sets",
        "/weight-sets/{name}",
        "/matches",
        "/matches/{match_id}",
        "/matches/{match_id}/replay",
        "/admin/teams",
        "/admin/teams/{team}/tokens",
        "/healthz",
        "/readyz",
        "/metrics",
    ):
        assert p in paths, p
    for variant in ("RetrieveSceneRequest", "RetrieveSeeRequest"):  # the body is one of them
        assert doc["components"]["schemas"][variant]["examples"]
    assert doc["components"]["securitySchemes"]["HTTPBearer"]["scheme"] == "bearer"


async def test_indexes_evicted_under_the_budget(
    app: FastAPI, client: httpx.AsyncClient, loaded: Headers, small_logs: list[Path]
) -> None:
    from tests.services.retrieval.conftest import upload

    await client.post("/case-bases", json={"name": "k2"}, headers=loaded)
    await upload(client, loaded, "k2", small_logs[2:])
    cache = app.state.indexes
    for name in ("k", "k2"):
        r = await client.post("/retrieve", headers=loaded, json={"case_base": name, "see": SEE})
        assert r.status_code == 200
    assert len(cache._ready) == 2
    one = max(e.index.nbytes for e in cache._ready.values())
    cache.budget_bytes = one  # room for one index: the least recently used goes
    r = await client.post("/retrieve", headers=loaded, json={"case_base": "k", "see": SEE})
    await client.post("/case-bases", json={"name": "k3"}, headers=loaded)
    await upload(client, loaded, "k3", small_logs[:1])
    r = await client.post("/retrieve", headers=loaded, json={"case_base": "k3", "see": SEE})
    assert r.status_code == 200
    assert list(cache._ready) == [cache._ready[next(reversed(cache._ready))].case_base_id]
    assert "understudy_index_evictions_total 2.0" in (await client.get("/metrics")).text
    # an evicted index comes back on demand
    r = await client.post("/retrieve", headers=loaded, json={"case_base": "k2", "see": SEE})
    assert r.status_code == 200


async def test_preload_builds_every_index_before_serving(
    settings: Settings,
    client: httpx.AsyncClient,
    loaded: Headers,
    small_logs: list[Path],
) -> None:
    from tests.services.retrieval.conftest import upload

    await client.post("/case-bases", json={"name": "k2"}, headers=loaded)
    await upload(client, loaded, "k2", small_logs[2:3])
    await client.post("/case-bases", json={"name": "empty"}, headers=loaded)
    # a second app on the same database, preloading: both indexes built (not the empty one's)
    # by the time it starts answering, and the first query builds nothing
    async with started(create_app(settings.model_copy(update={"preload": True}))) as other:
        cache = other.state.indexes
        assert len(cache._ready) == 2 and not cache._building
        async with asgi_client(other) as c:
            r = await c.post("/retrieve", headers=loaded, json={"case_base": "k2", "see": SEE})
            assert r.status_code == 200
        assert len(cache._ready) == 2 and not cache._building
