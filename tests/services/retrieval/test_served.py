"""The service as it runs: a real uvicorn process on a free port (schemathesis runs over it in
tests/security/test_schemathesis.py)."""

from __future__ import annotations

import asyncio
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

from services.processes import child_pids, running_server
from tests.processes import running
from tests.waiting import until_sync
from understudy.benchmarks.serve import load
from understudy.cases.pairing import read_cases

ADMIN = "served-admin"


@dataclass(frozen=True)
class Served:
    url: str
    headers: dict[str, str]


@pytest.fixture
def served(database_url: str, small_logs: list[Path]) -> Iterator[Served]:
    with running_server(database_url, ADMIN) as url:
        token = _team_with_case_base(url, "alpha", "krislet", small_logs[0])
        yield Served(url, {"Authorization": f"Bearer {token}"})


def _team_with_case_base(url: str, team: str, case_base: str, *logs: Path) -> str:
    """A new team (its token returned) with one case base holding the logs, via the routes."""
    admin = {"Authorization": f"Bearer {ADMIN}"}
    assert httpx.post(url + "/admin/teams", json={"name": team}, headers=admin).status_code == 201
    token: str = httpx.post(url + f"/admin/teams/{team}/tokens", json={}, headers=admin).json()[
        "token"
    ]
    headers = {"Authorization": f"Bearer {token}"}
    assert (
        httpx.post(url + "/case-bases", json={"name": case_base}, headers=headers).status_code
        == 201
    )
    r = httpx.post(
        url + f"/case-bases/{case_base}/logs",
        headers=headers,
        files=[("files", (log.name, log.read_bytes())) for log in logs],
    )
    assert r.status_code == 200, r.text
    return token


@pytest.mark.slow  # starts a uvicorn process
def test_real_server(served: Served, small_logs: list[Path]) -> None:
    cases, summary = read_cases(small_logs[1])
    assert summary.player is not None
    with httpx.Client(base_url=served.url, headers=served.headers) as http:  # keep-alive
        for c in cases[:20]:
            r = http.post(
                "/retrieve",
                json={
                    "case_base": "krislet",
                    "see": c.see_text,
                    "team": summary.player.team,
                    "k": 3,
                },
            )
            assert r.status_code == 200, r.text
            body = r.json()
            assert body["action"]["command"].startswith("(")
            assert len(body["neighbours"]) == 3
        assert http.get("/readyz").json() == {"status": "ready"}
        assert "understudy_retrievals_total 20.0" in http.get("/metrics").text
        doc = http.get("/openapi.json").json()
        assert "/retrieve" in doc["paths"]


def _queries(log: Path, n: int) -> list[dict[str, str | None]]:
    cases, summary = read_cases(log)
    team = summary.player.team if summary.player else None
    return [{"see": c.see_text, "team": team} for c in cases[:n]]


@pytest.mark.slow  # starts a uvicorn process
def test_the_load_generator_counts_answers_and_failures(
    served: Served, small_logs: list[Path]
) -> None:
    queries = _queries(small_logs[1], 30)
    token = served.headers["Authorization"].removeprefix("Bearer ")
    first = httpx.post(
        served.url + "/retrieve",
        headers=served.headers,
        timeout=60,
        json={"case_base": "krislet", **queries[0]},
    )
    assert first.status_code == 200  # the index is built: what follows measures answers
    good = asyncio.run(load(served.url, token, queries, 3, 0.5, None, case_base="krislet"))
    assert good["requests"] >= 3 and good["errors"] == 0
    assert 0 < good["p50_ms"] <= good["p99_ms"] <= good["max_ms"]
    paced = asyncio.run(load(served.url, token, queries, 2, 0.5, 20.0, case_base="krislet"))
    assert 0 < paced["requests"] <= 2 * 20 * 0.5 + 2 and paced["errors"] == 0
    wrong = asyncio.run(load(served.url, "not-a-token", queries, 2, 0.3, None, case_base="krislet"))
    assert wrong["requests"] > 0 and wrong["errors"] == wrong["requests"]  # 401s


@pytest.mark.slow  # starts uvicorn with two worker processes
def test_several_workers_serve_one_port(database_url: str, small_logs: list[Path]) -> None:
    children: list[int] = []
    with running_server(database_url, ADMIN, workers=2, on_start=children.append) as url:
        token = _team_with_case_base(url, "beta", "k", small_logs[0])
        # many connections, so that both workers answer: each builds its own index, and the
        # one that did not take the upload learns of the new version within the lookup TTL
        result = asyncio.run(
            load(url, token, _queries(small_logs[1], 30), 8, 2.0, None, case_base="k")
        )
        # every client answered (how many more in the window depends on the machine's load)
        assert result["errors"] == 0 and result["requests"] >= 8
        workers = child_pids(children[0])
        assert len(workers) >= 2
    # none left behind (multiprocessing's resource tracker exits once it sees its parent gone)
    until_sync(lambda: not any(running(pid) for pid in workers), 10, "a worker was left running")
