"""Issue 16, item 2: one team's `/retrieve/batch` must not stall every team.

Reproduced on main: a batch of 1,024 sees at k=64 under optimal matching ran on the event loop,
16 s a batch on 20,000 cases, and another team's single query waited for it (p50 3.6 ms alone,
16 s beside two flooding clients: `understudy.benchmarks.flood.run_flood`). Here the same on a
small case base and a small budget: the flood's batches last a fraction of a second, and what is
asserted is who finishes first and what is refused, never how long anything took.

Nothing here is about storage (the store only holds the case bases), so SQLite only. The last
two tests are of the pool itself, on work held by an event: what happens to a team's place
when its request goes.
"""

from __future__ import annotations

import asyncio
import threading
from collections.abc import AsyncIterator, Awaitable, Callable
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

import httpx
import pytest

from services.retrieval import Settings, create_app
from services.retrieval.fairness import Busy, FairPool
from tests.services.asgi import asgi_client, started
from tests.services.retrieval.conftest import ADMIN, Headers, app, client, make_team, upload
from tests.waiting import until
from understudy.cases.pairing import read_cases
from understudy.retrieve import cost
from understudy.retrieve.similarity import Matching

# not about storage: the store only holds the case bases
sqlite_only = pytest.mark.parametrize("database_url", ["sqlite"], indirect=True)
__all__ = ["app", "client", "make_team"]  # the service tests' fixtures, on these settings

CASES = 354  # in each team's case base: two small logs
FLOOD_BATCH = 160  # queries: a tenth of a second or so at k=64, optimal, on those cases
# a flood batch fits, exactly; a batch of 1,024 does not
BUDGET = cost.work(cases=CASES, queries=FLOOD_BATCH, matching=Matching.OPTIMAL, k=64)


@pytest.fixture
def settings(database_url: str) -> Settings:
    return Settings(
        database_url=database_url,
        admin_token=ADMIN,
        max_body_bytes=1 << 20,
        retrieve_budget=BUDGET,
        team_concurrency=2,
        work_threads=1,
        refusal_delay_s=0.05,
        lookup_ttl_s=60,  # the lookups answer from memory: no request waits on the database
    )


@asynccontextmanager
async def _another_app(settings: Settings, **changes: Any) -> AsyncIterator[httpx.AsyncClient]:
    """A second app on the same database (the teams' tokens and case bases) with other
    settings: a client to it."""
    other = create_app(settings.model_copy(update=changes))
    async with started(other), asgi_client(other) as c:
        yield c


@pytest.fixture(scope="module")
def sees(small_logs: list[Path]) -> list[dict[str, Any]]:
    cases, summary = read_cases(small_logs[2])
    assert summary.player is not None
    return [{"see": c.see_text, "team": summary.player.team} for c in cases]


Teams = dict[str, Headers]


@pytest.fixture
async def teams(
    client: httpx.AsyncClient,
    make_team: Callable[[str], Awaitable[Headers]],
    small_logs: list[Path],
    sees: list[dict[str, Any]],
) -> Teams:
    """Teams `flood` and `single`, each with a case base `k` of two small logs, each index
    built and each kernel compiled before the test measures anything."""
    out = {}
    for name in ("flood", "single"):
        h = await make_team(name)
        assert (await client.post("/case-bases", json={"name": "k"}, headers=h)).status_code == 201
        r = await upload(client, h, "k", small_logs[:2])
        assert r.status_code == 200, r.text[:300]
        assert r.json()["case_base"]["cases"] == CASES
        for matching in ("greedy", "optimal"):
            r = await client.post("/retrieve/batch", headers=h, json=_batch(sees, 2, matching))
            assert r.status_code == 200, r.text[:300]
        out[name] = h
    return out


def _batch(sees: list[dict[str, Any]], n: int, matching: str = "optimal") -> dict[str, Any]:
    return {
        "case_base": "k",
        "k": 64,
        "matching": matching,
        "queries": [sees[i % len(sees)] for i in range(n)],
    }


async def _timeline(
    client: httpx.AsyncClient, requests: list[tuple[str, Headers, str, dict[str, Any]]]
) -> list[tuple[str, httpx.Response]]:
    """The requests sent at once, in the order given: (label, response) in the order they were
    answered."""
    done: list[tuple[str, httpx.Response]] = []

    async def one(label: str, headers: Headers, path: str, body: dict[str, Any]) -> None:
        done.append((label, await client.post(path, headers=headers, json=body)))

    await asyncio.gather(*(one(*r) for r in requests))
    return done


@sqlite_only
async def test_a_batch_over_the_budget_is_refused_saying_how_to_split_it(
    client: httpx.AsyncClient, teams: Teams, sees: list[dict[str, Any]]
) -> None:
    r = await client.post("/retrieve/batch", headers=teams["flood"], json=_batch(sees, 1024))
    assert r.status_code == 413, r.text[:300]
    detail = r.json()["detail"]
    assert f"{BUDGET:,}" in detail and "UNDERSTUDY_RETRIEVE_BUDGET" in detail
    assert "1,024 queries" in detail and "split" in detail
    # what it says to send is answered
    most = int(detail.split("at most ")[1].split(" ")[0].replace(",", ""))
    r = await client.post("/retrieve/batch", headers=teams["flood"], json=_batch(sees, most))
    assert r.status_code == 200, r.text[:300]
    assert len(r.json()["results"]) == most


@sqlite_only
async def test_a_single_query_over_the_budget_is_refused_and_a_cheaper_one_answered(
    settings: Settings, teams: Teams, sees: list[dict[str, Any]]
) -> None:
    # one query at k=64 fits under greedy matching, not under optimal matching
    budget = cost.work(cases=CASES, queries=1, matching=Matching.GREEDY, k=64)
    async with _another_app(settings, retrieve_budget=budget) as c:
        costly = {"case_base": "k", "k": 64, "matching": "optimal", **sees[0]}
        r = await c.post("/retrieve", headers=teams["single"], json=costly)
        assert r.status_code == 413, r.text[:300]
        assert f"{budget:,}" in r.json()["detail"] and "greedy" in r.json()["detail"]
        cheap = {"case_base": "k", "k": 64, "matching": "greedy", **sees[0]}
        r = await c.post("/retrieve", headers=teams["single"], json=cheap)
        assert r.status_code == 200, r.text[:300]


@sqlite_only
async def test_a_single_query_is_answered_while_another_team_floods_batches(
    client: httpx.AsyncClient, teams: Teams, sees: list[dict[str, Any]]
) -> None:
    flood = ("flood", teams["flood"], "/retrieve/batch", _batch(sees, FLOOD_BATCH))
    single = ("single", teams["single"], "/retrieve", {"case_base": "k", "k": 5, **sees[7]})
    done = await _timeline(client, [flood, flood, single])
    order = [label for label, _ in done]
    assert order == ["single", "flood", "flood"], order
    assert all(r.status_code == 200 for _, r in done), [r.text[:300] for _, r in done]


@sqlite_only
async def test_past_its_limit_a_team_gets_429_and_the_other_team_is_served_first(
    settings: Settings, teams: Teams, sees: list[dict[str, Any]]
) -> None:
    flood = ("flood", teams["flood"], "/retrieve/batch", _batch(sees, FLOOD_BATCH))
    other = ("other", teams["single"], "/retrieve/batch", _batch(sees, FLOOD_BATCH))
    # refusals held longer than the three batches take (a few tenths of a second alone, over
    # 1.5 s with the rest of the suite beside it on 2 cores)
    async with _another_app(settings, refusal_delay_s=6.0) as c:
        for h in teams.values():  # each index built in this app before the flood
            r = await c.post("/retrieve/batch", headers=h, json=_batch(sees, 1))
            assert r.status_code == 200, r.text[:300]
        done = await _timeline(c, [flood] * 4 + [other])
    order = [(label, r.status_code) for label, r in done]
    # two of the flood's are taken (one runs, one waits), the next two refused; the other
    # team's batch waits for the flood's running one only, not for the one queued before it
    # (teams take turns); the refusals are held (refusal_delay_s), so a client that ignores
    # Retry-After cannot send thousands a second
    assert order == [
        ("flood", 200),
        ("other", 200),
        ("flood", 200),
        ("flood", 429),
        ("flood", 429),
    ], order
    for _, r in done[3:]:
        assert int(r.headers["Retry-After"]) >= 1
        detail = r.json()["detail"]
        assert "2 at once" in detail and "UNDERSTUDY_TEAM_CONCURRENCY" in detail, detail
    assert all(len(r.json()["results"]) == FLOOD_BATCH for _, r in done[:3])


async def test_a_request_gone_while_its_work_runs_keeps_its_teams_place_till_the_work_ends() -> (
    None
):
    pool = FairPool(threads=1, per_team=1)
    started_, release = threading.Event(), threading.Event()

    def work() -> str:
        started_.set()
        release.wait(10)
        return "done"

    async def request() -> str:
        with pool.admit(1) as admission:
            return await admission.run(1, work)

    try:
        task = asyncio.create_task(request())
        await until(started_.is_set)
        task.cancel()
        with pytest.raises(asyncio.CancelledError):
            await task
        # the thread still works for the team: its place is still taken
        assert pool.admitted(1) == 1
        with pytest.raises(Busy):
            pool.admit(1)
        release.set()
        await until(lambda: pool.admitted(1) == 0)
        with pool.admit(1) as admission:
            assert await admission.run(1, lambda: "again") == "again"
    finally:
        release.set()
        pool.close()


async def test_a_request_gone_before_its_turn_leaves_the_queue_and_its_work_never_runs() -> None:
    pool = FairPool(threads=1, per_team=1)
    started_, release = threading.Event(), threading.Event()
    ran: list[str] = []

    def work(name: str) -> str:
        ran.append(name)
        started_.set()
        release.wait(10)
        return name

    async def request(team: int, name: str) -> str:
        with pool.admit(team) as admission:
            return await admission.run(1, lambda: work(name))

    try:
        first = asyncio.create_task(request(1, "first"))
        await until(started_.is_set)
        waiting = asyncio.create_task(request(2, "waiting"))
        await until(lambda: pool.admitted(2) == 1)
        waiting.cancel()
        with pytest.raises(asyncio.CancelledError):
            await waiting
        assert pool.admitted(2) == 0
        release.set()
        assert await first == "first"
        assert ran == ["first"]
    finally:
        release.set()
        pool.close()
