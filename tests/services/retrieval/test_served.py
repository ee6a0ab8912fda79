"""The service as it runs: a real uvicorn process on a free port, and a schemathesis run over
its OpenAPI document that finds no 5xx."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings

from services.retrieval.loadtest import running_server
from understudy.pairing import read_cases

ADMIN = "served-admin"


@dataclass(frozen=True)
class Served:
    url: str
    headers: dict[str, str]


@pytest.fixture
def served(database_url: str, small_krislet_logs: list[Path]) -> Iterator[Served]:
    with running_server(database_url, ADMIN) as url:
        admin = {"Authorization": f"Bearer {ADMIN}"}
        assert httpx.post(url + "/admin/teams", json={"name": "alpha"}, headers=admin
                          ).status_code == 201
        token = httpx.post(url + "/admin/teams/alpha/tokens", json={}, headers=admin
                           ).json()["token"]
        headers = {"Authorization": f"Bearer {token}"}
        assert httpx.post(url + "/case-bases", json={"name": "krislet"}, headers=headers
                          ).status_code == 201
        log = small_krislet_logs[0]
        r = httpx.post(url + "/case-bases/krislet/logs", headers=headers,
                       files=[("files", (log.name, log.read_bytes()))])
        assert r.status_code == 200, r.text
        yield Served(url, headers)


@pytest.mark.slow  # starts a uvicorn process
def test_real_server(served: Served, small_krislet_logs: list[Path]) -> None:
    cases, summary = read_cases(small_krislet_logs[1])
    assert summary.player is not None
    with httpx.Client(base_url=served.url, headers=served.headers) as http:  # keep-alive
        for c in cases[:20]:
            r = http.post("/retrieve", json={"case_base": "krislet", "see": c.see_text,
                                             "team": summary.player.team, "k": 3})
            assert r.status_code == 200, r.text
            body = r.json()
            assert body["action"]["command"].startswith("(")
            assert len(body["neighbours"]) == 3
        assert http.get("/readyz").json() == {"status": "ready"}
        assert "understudy_retrievals_total 20.0" in http.get("/metrics").text
        doc = http.get("/openapi.json").json()
        assert "/retrieve" in doc["paths"]


@pytest.mark.slow  # starts a uvicorn process
def test_no_server_errors(served: Served) -> None:
    """Every operation, a bounded number of generated requests each: none gets a 5xx."""
    schema = schemathesis.openapi.from_url(served.url + "/openapi.json")
    checked = 0
    statuses: list[int] = []
    for result in schema.get_all_operations():
        operation = result.ok()

        @given(operation.as_strategy())
        @settings(max_examples=6, deadline=None, database=None,
                  suppress_health_check=list(HealthCheck))
        def call(case: schemathesis.Case) -> None:
            response = case.call(headers=served.headers)
            statuses.append(response.status_code)
            assert response.status_code < 500, (case.method, case.path, response.text)

        call()
        checked += 1
    assert checked >= 14
    assert len(statuses) >= 3 * checked  # the run really sent requests
