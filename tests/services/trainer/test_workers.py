"""Worker processes: a killed worker's job is requeued and finished by another; two workers on
Postgres never run the same job."""

from __future__ import annotations

import asyncio
import os
import signal
import subprocess
import sys

import httpx
import pytest

from services.processes import stop
from services.trainer.serve import check_workers
from services.trainer.settings import Settings
from tests.conftest import ROOT
from tests.services.trainer.conftest import Team, job_body
from tests.waiting import until_awaited
from understudy.store.jobs import Jobs
from understudy.store.repository import Store


def _worker(url: str, lease_s: float = 1.5) -> subprocess.Popen[bytes]:
    env = {
        **os.environ,
        "UNDERSTUDY_DATABASE_URL": url,
        "UNDERSTUDY_HEARTBEAT_S": "0.1",
        "UNDERSTUDY_LEASE_S": str(lease_s),
        "UNDERSTUDY_POLL_S": "0.05",
    }
    return subprocess.Popen(
        [sys.executable, "-m", "services.trainer.worker"], cwd=ROOT, env=env,
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
    )  # fmt: skip


def _stop(p: subprocess.Popen[bytes]) -> None:
    stop(p, 10)
    if p.stderr is not None:
        p.stderr.close()


@pytest.mark.slow  # real worker processes: ~10 s each database
async def test_killed_worker_job_is_requeued_and_finished_by_another(
    client: httpx.AsyncClient, team: Team, store: Store, database_url: str
) -> None:
    r = await client.post(
        "/jobs", json=job_body(ga={"population": 10, "generations": 1500}), headers=team.headers
    )
    job_id = r.json()["id"]
    jobs = Jobs(store.engine)
    first = _worker(database_url)
    try:

        async def progressing():  # type: ignore[no-untyped-def]
            j = await jobs.get(job_id)
            return j if j.status == "running" and j.generation > 0 else None

        running = await until_awaited(progressing, 90)
        first.send_signal(signal.SIGKILL)
        first.wait(10)
        second = _worker(database_url)
        try:

            async def finished():  # type: ignore[no-untyped-def]
                j = await jobs.get(job_id)
                return j if j.status in ("succeeded", "failed", "cancelled") else None

            done = await until_awaited(finished, 180)
        finally:
            _stop(second)
    finally:
        _stop(first)
    assert done.status == "succeeded", done.error
    assert done.attempts == 2 and done.worker != running.worker
    ws = await store.weight_set(team.id, "learned")
    assert ws.job_id == job_id
    assert ws.metrics is not None and ws.metrics["provenance"]["worker"] == done.worker


@pytest.mark.postgres
@pytest.mark.slow  # real worker processes
# several workers need Postgres: SQLite runs one worker by design
@pytest.mark.parametrize("database_url", ["postgres"], indirect=True)
async def test_two_workers_never_run_the_same_job(
    client: httpx.AsyncClient, team: Team, store: Store, database_url: str
) -> None:
    ids = []
    for i in range(6):
        r = await client.post(
            "/jobs", json=job_body(weight_set=f"w{i}", seed=i), headers=team.headers
        )
        ids.append(r.json()["id"])
    # many claimers at once, straight at the database: every job exactly once
    jobs = Jobs(store.engine)
    claims = await asyncio.gather(*(jobs.claim(f"c{i}") for i in range(12)))
    got = [c.id for c in claims if c is not None]
    assert sorted(got) == sorted(ids)
    async with store.engine.begin() as conn:  # put them back for the real workers
        from sqlalchemy import update

        from understudy.store.models import TrainingJob

        await conn.execute(update(TrainingJob).values(status="queued", worker=None, attempts=0))
    procs = [_worker(database_url, lease_s=30), _worker(database_url, lease_s=30)]
    try:

        async def all_done():  # type: ignore[no-untyped-def]
            js = [await jobs.get(i) for i in ids]
            return js if all(j.status == "succeeded" for j in js) else None

        done = await until_awaited(all_done, 180)
    finally:
        for p in procs:
            _stop(p)
    assert all(j.attempts == 1 for j in done)  # nobody ran a job twice


def test_sqlite_runs_one_worker() -> None:
    with pytest.raises(ValueError, match="one trainer worker"):
        check_workers(Settings(database_url="sqlite+aiosqlite:///x.db", workers=2))
    check_workers(Settings(database_url="postgresql+asyncpg://u@h/db", workers=4))
