"""The trainer's job lifecycle on SQLite and Postgres: submit, run, cancel, refuse, reap."""

from __future__ import annotations

import asyncio
import itertools
from datetime import UTC, datetime, timedelta

import httpx
import pytest
from sqlalchemy import update

from services.trainer.worker import Worker, plan_of
from tests.services.trainer.conftest import QUICK_GA, Team, job_body
from understudy.retrieve.similarity import Form, PairCost, Similarity
from understudy.store.jobs import Jobs
from understudy.store.models import TrainingJob
from understudy.store.repository import Store


async def _submit(client: httpx.AsyncClient, team: Team, **over: object) -> dict[str, object]:
    r = await client.post("/jobs", json=job_body(**over), headers=team.headers)
    assert r.status_code == 202, r.text
    j: dict[str, object] = r.json()
    return j


async def test_lifecycle_writes_the_weight_set(
    client: httpx.AsyncClient, team: Team, store: Store
) -> None:
    job = await _submit(client, team)
    assert job["status"] == "queued" and job["generations"] == 5
    worker = Worker(store, heartbeat_s=0.05, lease_s=5, name="w1")
    assert await worker.run_one()
    r = await client.get(f"/jobs/{job['id']}", headers=team.headers)
    done = r.json()
    assert done["status"] == "succeeded", done
    assert done["attempts"] == 1 and done["eta_s"] == 0.0
    res = done["result"]
    assert len(res["best_per_generation"]) == 5
    assert set(res["test_metrics"]) == {"equal", "learned"}
    ws = await store.weight_set(team.id, "learned")
    assert ws.origin == "trainer" and ws.job_id == job["id"]
    assert ws.values == pytest.approx(tuple(res["weights"].values()))
    assert ws.metrics is not None
    assert ws.metrics["provenance"]["case_base"] == "k"
    assert ws.metrics["test"] == res["test_metrics"]["learned"]
    listed = (await client.get("/jobs", headers=team.headers)).json()
    assert [j["id"] for j in listed] == [job["id"]]
    assert not await worker.run_one()  # nothing left


async def test_same_seed_same_weights(client: httpx.AsyncClient, team: Team, store: Store) -> None:
    a = await _submit(client, team, weight_set="a")
    b = await _submit(client, team, weight_set="b")
    worker = Worker(store, name="w")
    assert await worker.run_one() and await worker.run_one()
    wa, wb = await store.weight_set(team.id, "a"), await store.weight_set(team.id, "b")
    assert wa.values == wb.values and a["id"] != b["id"]


async def test_test_case_base_and_progress(
    client: httpx.AsyncClient, team: Team, store: Store
) -> None:
    job = await _submit(
        client, team, test_case_base="k2", ga={"population": 10, "generations": 400}
    )
    worker = Worker(store, heartbeat_s=0.05, lease_s=5, name="w")
    task = asyncio.create_task(worker.run_one())
    seen = None
    for _ in range(400):
        seen = (await client.get(f"/jobs/{job['id']}", headers=team.headers)).json()
        if seen["status"] == "running" and seen["generation"] > 0:
            break
        await asyncio.sleep(0.02)
    assert seen is not None and seen["generation"] > 0 and seen["best_fitness"] is not None
    assert seen["eta_s"] is not None
    # the fitness curve so far: one best-so-far value per generation, never falling
    history = seen["history"]
    assert len(history) == seen["generation"] and history[-1] == seen["best_fitness"]
    assert all(a <= b for a, b in itertools.pairwise(history))
    await task
    done = (await client.get(f"/jobs/{job['id']}", headers=team.headers)).json()
    assert done["status"] == "succeeded" and done["test_case_base"] == "k2"


async def test_cancel_queued_and_running(
    client: httpx.AsyncClient, team: Team, store: Store
) -> None:
    queued = await _submit(client, team)
    r = await client.delete(f"/jobs/{queued['id']}", headers=team.headers)
    assert r.status_code == 200 and r.json()["status"] == "cancelled"
    long = await _submit(client, team, ga={"population": 10, "generations": 10_000})
    worker = Worker(store, heartbeat_s=0.05, lease_s=5, name="w")
    task = asyncio.create_task(worker.run_one())
    for _ in range(500):
        s = (await client.get(f"/jobs/{long['id']}", headers=team.headers)).json()
        if s["generation"] > 0:
            break
        await asyncio.sleep(0.02)
    r = await client.delete(f"/jobs/{long['id']}", headers=team.headers)
    assert r.status_code == 200
    await asyncio.wait_for(task, 60)
    s = (await client.get(f"/jobs/{long['id']}", headers=team.headers)).json()
    assert s["status"] == "cancelled" and s["generation"] < 10_000
    with pytest.raises(Exception, match="no weight set"):
        await store.weight_set(team.id, "learned")


async def test_cancel_finished_is_a_conflict(
    client: httpx.AsyncClient, team: Team, store: Store
) -> None:
    job = await _submit(client, team)
    await Worker(store, name="w").run_one()
    r = await client.delete(f"/jobs/{job['id']}", headers=team.headers)
    assert r.status_code == 409 and "already succeeded" in r.json()["detail"]


@pytest.mark.parametrize(
    ("over", "status", "message"),
    [
        ({"case_base": "nope"}, 404, "no case base"),
        ({"test_case_base": "nope"}, 404, "no case base"),
        ({"split": {"base": 10_000, "validation": 10, "test": 10}}, 422, "more than the"),
        ({"split": {"base": 10, "validation": 10, "test": 100_000}, "test_case_base": "k2"},
         422, "more than the"),
        ({"ga": {"population": 1}}, 422, "greater than or equal to 2"),
        ({"ga": {"mutation_rate": 7}}, 422, "mutation_rate"),
        ({"ga": {"colour": "blue"}}, 422, "Extra inputs are not permitted"),
        ({"ga": {"generations": "many"}}, 422, "valid integer"),
        ({"ga": {"population": 4, "elitism": 4}}, 422, "elitism must be"),
        ({"split": {"base": 0}}, 422, ""),
        ({"weight_set": "no spaces"}, 422, ""),
        ({"similarity": {"matching": "psychic"}}, 422, ""),
        ({"similarity": {"pair": "huge"}}, 422, ""),
    ],
)  # fmt: skip
async def test_bad_requests_are_refused(
    client: httpx.AsyncClient, team: Team, over: dict[str, object], status: int, message: str
) -> None:
    r = await client.post("/jobs", json=job_body(**over), headers=team.headers)
    assert r.status_code == status, r.text
    assert message in r.text
    assert (await client.get("/jobs", headers=team.headers)).json() == []


async def test_tokens_and_isolation(client: httpx.AsyncClient, team: Team, store: Store) -> None:
    job = await _submit(client, team)
    assert (await client.get("/jobs")).status_code == 401
    assert (await client.get("/jobs", headers={"Authorization": "Bearer x"})).status_code == 401
    await store.create_team("beta")
    other = {"Authorization": f"Bearer {await store.issue_token('beta')}"}
    assert (await client.get(f"/jobs/{job['id']}", headers=other)).status_code == 404
    assert (await client.delete(f"/jobs/{job['id']}", headers=other)).status_code == 404
    assert (await client.get("/jobs", headers=other)).json() == []
    # beta cannot train on alpha's case base
    r = await client.post("/jobs", json=job_body(), headers=other)
    assert r.status_code == 404


async def test_failing_job_is_failed_with_its_reason(
    client: httpx.AsyncClient, team: Team, store: Store
) -> None:
    job = await _submit(client, team)
    # the case base shrinks after submission: the sizes no longer fit when the job runs
    async with store.engine.begin() as conn:
        await conn.execute(
            update(TrainingJob)
            .where(TrainingJob.id == job["id"])
            .values(request={**job["request"], "split": {"base": 9999, "validation": 1, "test": 1}})  # type: ignore[dict-item]
        )
    await Worker(store, name="w").run_one()
    s = (await client.get(f"/jobs/{job['id']}", headers=team.headers)).json()
    assert s["status"] == "failed" and "more than the" in s["error"]


async def test_lost_worker_requeued_once_then_failed(
    client: httpx.AsyncClient, team: Team, store: Store
) -> None:
    job = await _submit(client, team)
    jobs = Jobs(store.engine)
    old = datetime.now(UTC) - timedelta(seconds=60)
    for attempt in (1, 2):
        claimed = await jobs.claim(f"dead{attempt}")
        assert claimed is not None and claimed.attempts == attempt
        async with store.engine.begin() as conn:  # the worker dies: its heartbeat ages
            await conn.execute(
                update(TrainingJob).where(TrainingJob.id == job["id"]).values(heartbeat_at=old)
            )
        # a lost worker's late writes are ignored
        await jobs.reap(lease_s=10)
        assert await jobs.heartbeat(str(job["id"]), f"dead{attempt}") == (False, False)
        s = await jobs.get(str(job["id"]))
        if attempt == 1:
            assert s.status == "queued" and "requeued" in (s.error or "")
    assert s.status == "failed" and "stopped heartbeating" in (s.error or "")
    assert s.attempts == 2


async def test_quick_ga_defaults_are_recorded(client: httpx.AsyncClient, team: Team) -> None:
    job = await _submit(client, team)
    ga = job["request"]["ga"]  # type: ignore[index]
    assert ga["population"] == QUICK_GA["population"] and ga["tournament"] == 3


async def test_the_similarity_asked_for_is_the_one_trained_with(
    client: httpx.AsyncClient, team: Team
) -> None:
    sim = {"form": "summed", "pair": "plain", "presence": False}
    job = await _submit(client, team, similarity=sim)
    plan = plan_of(job["request"])  # type: ignore[arg-type]
    assert plan.similarity == Similarity(
        form=Form.SUMMED, falloff=1.0, pair=PairCost.PLAIN, presence=False
    )
    assert plan.similarity.form is Form.SUMMED  # an enum again, not the stored string
    default = plan_of((await _submit(client, team))["request"])  # type: ignore[arg-type]
    assert default.similarity.pair is Similarity().pair
    assert default.similarity.presence is Similarity().presence
