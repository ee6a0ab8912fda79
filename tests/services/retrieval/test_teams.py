"""Multi-team hosting: tokens reach their own team's data only; admin routes need the admin."""

from __future__ import annotations

from pathlib import Path

import httpx
import pytest

from tests.services.retrieval.conftest import ADMIN, Headers, MakeTeam, upload
from understudy.cases.pace import log_pace

SEE = "(see 1 ((b) 5.5 -3) ((f c) 20 4))"


def _routes(name: str, log: Path) -> list[tuple[str, str, dict[str, object]]]:
    return [
        ("GET", f"/case-bases/{name}", {}),
        ("DELETE", f"/case-bases/{name}", {}),
        ("POST", f"/case-bases/{name}/logs", {"files": [("files", (log.name, log.read_bytes()))]}),
        ("GET", "/weight-sets/w", {}),
        ("DELETE", "/weight-sets/w", {}),
        ("POST", "/retrieve", {"json": {"case_base": name, "see": SEE}}),
        ("POST", "/retrieve/batch", {"json": {"case_base": name, "queries": [{"see": SEE}]}}),
    ]


async def test_another_teams_case_base_is_a_404(
    client: httpx.AsyncClient, loaded: Headers, make_team: MakeTeam, small_logs: list[Path]
) -> None:
    r = await client.put("/weight-sets/w", headers=loaded, json={"weights": [1] * 7})
    assert r.status_code == 200
    beta = await make_team("beta")
    for method, url, kw in _routes("k", small_logs[2]):
        r = await client.request(method, url, headers=beta, **kw)  # type: ignore[arg-type]
        assert r.status_code == 404, (method, url, r.text)
        assert "alpha" not in r.text and "dash" not in r.text
    assert (await client.get("/case-bases", headers=beta)).json() == []
    assert (await client.get("/weight-sets", headers=beta)).json() == []
    # and alpha's data is untouched
    r = await client.get("/case-bases/k", headers=loaded)
    assert r.status_code == 200 and r.json()["version"] == 1
    assert (await client.get("/weight-sets/w", headers=loaded)).status_code == 200


async def test_routes_need_a_valid_token(
    client: httpx.AsyncClient, loaded: Headers, small_logs: list[Path]
) -> None:
    routes = [
        *_routes("k", small_logs[2]),
        ("GET", "/case-bases", {}),
        ("POST", "/case-bases", {"json": {"name": "x"}}),
        ("GET", "/weight-sets", {}),
        ("PUT", "/weight-sets/w", {"json": {"weights": [1] * 7}}),
    ]
    for headers in ({}, {"Authorization": "Bearer nope"}, {"Authorization": f"Bearer {ADMIN}"}):
        for method, url, kw in routes:
            r = await client.request(method, url, headers=headers, **kw)  # type: ignore[arg-type]
            assert r.status_code == 401, (method, url, headers, r.text)
    assert (await client.get("/case-bases/k", headers=loaded)).status_code == 200


@pytest.mark.parametrize("headers", [{}, {"Authorization": "Bearer wrong"}])
async def test_admin_routes_need_the_admin_token(
    client: httpx.AsyncClient, loaded: Headers, headers: Headers
) -> None:
    for h in (headers, loaded):
        assert (await client.post("/admin/teams", json={"name": "x"}, headers=h)).status_code == 401
        assert (
            await client.post("/admin/teams/alpha/tokens", json={}, headers=h)
        ).status_code == 401
        assert (await client.get("/admin/teams", headers=h)).status_code == 401


async def test_admin_manages_teams(client: httpx.AsyncClient) -> None:
    admin = {"Authorization": f"Bearer {ADMIN}"}
    assert (await client.post("/admin/teams", json={"name": "a"}, headers=admin)).status_code == 201
    r = await client.post("/admin/teams", json={"name": "a"}, headers=admin)
    assert r.status_code == 409 and "already exists" in r.json()["detail"]
    assert [t["name"] for t in (await client.get("/admin/teams", headers=admin)).json()] == ["a"]
    r = await client.post("/admin/teams/zzz/tokens", json={}, headers=admin)
    assert r.status_code == 404


async def test_case_base_lifecycle(
    client: httpx.AsyncClient, loaded: Headers, small_logs: list[Path]
) -> None:
    r = await client.get("/case-bases/k", headers=loaded)
    body = r.json()
    assert body["cases"] == sum(body["kinds"].values()) > 0
    assert [i["file_name"] for i in body["imports"]] == [p.name for p in small_logs[:2]]
    # the original's pace, from the uploaded logs: the built-in Krislet's 200 ms timer
    pace = log_pace(small_logs[:2])
    assert body["pace"] == {"every": 2, "steady": True, "gaps": {str(g): n for g, n in pace.gaps}}
    again = await upload(client, loaded, "k", small_logs[:1])
    assert again.status_code == 200
    assert again.json()["files"][0]["status"] == "skipped"
    assert again.json()["case_base"]["version"] == 1
    forced = await upload(client, loaded, "k", small_logs[:1], force="true")
    assert forced.json()["files"][0]["status"] == "imported"
    assert forced.json()["case_base"]["version"] == 2
    assert (await client.post("/case-bases", json={"name": "k"}, headers=loaded)).status_code == 409
    assert (await client.delete("/case-bases/k", headers=loaded)).status_code == 204
    assert (await client.get("/case-bases/k", headers=loaded)).status_code == 404


async def test_weight_set_routes(client: httpx.AsyncClient, loaded: Headers) -> None:
    r = await client.put(
        "/weight-sets/paper",
        headers=loaded,
        json={
            "weights": {"ball": 2, "teammate": 2},
            "origin": "trainer",
            "job_id": "7",
            "metrics": {"accuracy": 0.8},
        },
    )
    assert r.status_code == 200, r.text
    got = (await client.get("/weight-sets/paper", headers=loaded)).json()
    assert got["weights"]["ball"] == got["weights"]["teammate"] == 0.5
    assert (got["origin"], got["job_id"], got["metrics"]) == ("trainer", "7", {"accuracy": 0.8})
    assert [w["name"] for w in (await client.get("/weight-sets", headers=loaded)).json()] == [
        "paper"
    ]
    assert (await client.delete("/weight-sets/paper", headers=loaded)).status_code == 204
    assert (await client.get("/weight-sets/paper", headers=loaded)).status_code == 404
