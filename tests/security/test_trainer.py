"""Issue 16, items 4 and 5 (and the trainer's part of 7): the trainer's workers are supervised
and its jobs bounded.

Workers stop with `serve trainer` (SIGTERM or SIGKILL); a killed worker is restarted and its
job requeued by the lease and finished, on SQLite and Postgres, with the one default worker;
/health counts the live workers. Every numeric field of a job is bounded (422 naming it), a
whole job's cost is capped by the trainer's settings, a cancel lands inside a generation, a NUL
in a job id is a 4xx, and the OpenAPI document lists the 401 and 404 answers.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import signal
import subprocess
import sys
import tempfile
from collections.abc import AsyncIterator, Iterator
from pathlib import Path

import httpx
import pytest
from fastapi import FastAPI

from services.processes import child_pids, free_port, stop
from services.trainer import Settings, create_app
from services.trainer.supervisor import Supervisor
from services.trainer.worker import Worker
from tests.conftest import ROOT
from tests.processes import running, until_gone
from tests.services.asgi import asgi_client, started
from tests.services.trainer import conftest as trainer
from tests.services.trainer.conftest import Team, job_body
from tests.waiting import until_awaited, until_sync
from understudy.store.jobs import FINISHED, JobInfo, Jobs
from understudy.store.repository import Store

# the trainer service tests' fixtures, for these tests too (pytest finds a module's fixtures by
# its names)
settings, store, team, app, client = (
    trainer.settings, trainer.store, trainer.team, trainer.app, trainer.client
)  # fmt: skip


@contextlib.contextmanager
def served(
    database_url: str, lease_s: float = 1.0, workers: int = 1
) -> Iterator[tuple[str, subprocess.Popen[str]]]:
    """`understudy serve trainer` with `workers` workers (default: its one), short heartbeats
    and lease; its URL once /health answers 200."""
    port = free_port()
    env = {**os.environ, "UNDERSTUDY_HEARTBEAT_S": "0.1", "UNDERSTUDY_POLL_S": "0.05"}
    with tempfile.TemporaryFile("w+") as err:  # a file: a full pipe would block the server
        proc = subprocess.Popen(
            [sys.executable, "-m", "understudy.cli.main", "serve", "trainer", "--port",
             str(port), "--workers", str(workers), "--database-url", database_url, "--lease-s",
             str(lease_s)],
            cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=err, text=True,
        )  # fmt: skip
        url = f"http://127.0.0.1:{port}"

        def answers() -> bool:
            if proc.poll() is not None:
                err.seek(0)
                raise AssertionError(f"serve trainer exited {proc.returncode}: {err.read()}")
            try:
                return httpx.get(url + "/health", timeout=1).status_code == 200
            except httpx.TransportError:
                return False

        try:
            until_sync(answers, timeout=60, message="serve trainer did not answer /health")
            yield url, proc
        finally:
            stop(proc)


def _kill(pids: list[int]) -> None:
    for pid in pids:  # only what this test started, by pid
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)


@pytest.mark.slow  # a served trainer: ~3 s each
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_workers_stop_with_serve(tmp_path: Path, sig: signal.Signals) -> None:
    with served(f"sqlite+aiosqlite:///{tmp_path / 'u.db'}") as (_, proc):
        workers = child_pids(proc.pid)
        assert workers, "serve trainer started no worker"
        try:
            proc.send_signal(sig)
            proc.wait(30)
            until_gone(workers, f"workers {workers} outlived serve trainer's {sig.name}")
        finally:
            _kill(workers)


async def _job_in(jobs: Jobs, job_id: str, statuses: tuple[str, ...], timeout: float) -> JobInfo:
    async def check() -> JobInfo | None:
        j = await jobs.get(job_id)
        return j if j.status in statuses else None

    return await until_awaited(check, timeout, f"job {job_id} never {'/'.join(statuses)}")


@pytest.mark.slow  # a served trainer, a worker killed, restarted and running the job again
# SQLite: the default, with its one worker (the reaping on Postgres: tests/services/trainer)
@pytest.mark.parametrize("database_url", ["sqlite"], indirect=True)
async def test_killed_worker_is_restarted_and_its_job_requeued_and_finished(
    database_url: str, team: Team, store: Store
) -> None:
    jobs = Jobs(store.engine)
    with served(database_url) as (url, proc):
        (first,) = child_pids(proc.pid)
        body = job_body(ga={"population": 8, "generations": 1500})
        r = httpx.post(f"{url}/jobs", json=body, headers=team.headers)
        assert r.status_code == 202, r.text
        job_id = r.json()["id"]
        await _job_in(jobs, job_id, ("running",), 60)
        os.kill(first, signal.SIGKILL)
        # a bound, not a timing: the lease runs out, the restarted worker runs all 1,500
        # generations again, on a machine that may be busy with the rest of the suite
        done = await _job_in(jobs, job_id, FINISHED, 240)
        assert done.status == "succeeded", done.error
        assert done.attempts == 2, "the job was not requeued by its lease"
        health = httpx.get(f"{url}/health").json()
        assert health["workers"]["alive"] == 1 and health["workers"]["restarts"] >= 1, health
        (second,) = child_pids(proc.pid)
        assert second != first


async def test_health_counts_live_workers(settings: Settings) -> None:
    supervisor = Supervisor(settings)
    async with started(create_app(settings, supervisor)) as app, asgi_client(app) as c:
        r = await c.get("/health")
        assert r.status_code == 200, r.text
        assert r.json()["workers"] == {"alive": 1, "wanted": 1, "restarts": 0}
        (pid,) = supervisor.pids()
    assert not running(pid)  # stopped with the app


# the workers' database is the one in question here, not the API's
@pytest.mark.parametrize("database_url", ["sqlite"], indirect=True)
async def test_health_is_503_without_a_live_worker(settings: Settings, tmp_path: Path) -> None:
    # the workers' database cannot be opened: each dies at once and is restarted, later each time
    nowhere = settings.model_copy(
        update={"database_url": f"sqlite+aiosqlite:///{tmp_path / 'no' / 'such.db'}"}
    )
    supervisor = Supervisor(nowhere)
    async with started(create_app(settings, supervisor)) as app, asgi_client(app) as c:

        async def unavailable() -> httpx.Response | None:
            r = await c.get("/health")
            return r if r.status_code == 503 else None

        r = await until_awaited(unavailable, 30, "/health kept answering 200 with no worker")
        assert r.json()["workers"]["alive"] == 0 and r.json()["workers"]["wanted"] == 1
        assert "no live worker" in r.json()["detail"]


# -- item 5: bounded jobs ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("over", "field"),
    [
        ({"ga": {"population": 10**12}}, "population"),
        ({"ga": {"generations": 2**31}}, "generations"),
        ({"ga": {"generations": 100_000}}, "generations"),
        ({"seed": -1}, "seed"),
        ({"seed": 2**32}, "seed"),
        ({"ga": {"tournament": 10**6}}, "tournament"),
        ({"ga": {"elitism": 10**6}}, "elitism"),
        ({"ga": {"k": 10**6}}, "k"),
        ({"ga": {"patience": 10**9}}, "patience"),
        ({"ga": {"mutation_scale": 1e300}}, "mutation_scale"),
        ({"ga": {"seed": 5}}, "seed"),  # the seed is the job's, not the GA's
        ({"split": {"base": 10**9, "validation": 1, "test": 1}}, "base"),
        ({"split": {"base": 1, "validation": 2**40, "test": 1}}, "validation"),
        ({"similarity": {"penalty": 1e308}}, "penalty"),
        ({"similarity": {"falloff": 1e308}}, "falloff"),
    ],
)
async def test_every_numeric_field_is_bounded(
    client: httpx.AsyncClient, team: Team, over: dict[str, object], field: str
) -> None:
    r = await client.post("/jobs", json=job_body(**over), headers=team.headers)
    assert r.status_code == 422, r.text
    assert [e for e in r.json()["detail"] if field in e["loc"]], r.text
    assert (await client.get("/jobs", headers=team.headers)).json() == []


@pytest.fixture
async def capped(settings: Settings) -> AsyncIterator[FastAPI]:
    small = settings.model_copy(update={"max_job_cost": 10_000_000, "max_job_pairs": 5_000})
    async with started(create_app(small)) as app:
        yield app


@pytest.mark.parametrize(
    ("over", "cap"),
    [
        # 100 × 50 × 60 validation × 40 base = 12,000,000 distance evaluations
        ({"ga": {"population": 100, "generations": 50}}, "max_job_cost"),
        ({"split": {"base": 40, "validation": 60, "test": 90}}, "max_job_pairs"),  # 6,000
    ],
)
async def test_a_job_costlier_than_the_caps_is_refused(
    capped: FastAPI, team: Team, over: dict[str, object], cap: str
) -> None:
    async with asgi_client(capped) as c:
        r = await c.post("/jobs", json=job_body(**over), headers=team.headers)
        assert r.status_code == 422, r.text
        (error,) = r.json()["detail"]
        assert cap in error["msg"] and f"UNDERSTUDY_{cap.upper()}" in error["msg"], error
        r = await c.post("/jobs", json=job_body(), headers=team.headers)  # within both
        assert r.status_code == 202, r.text


async def test_cancel_lands_inside_a_generation(
    client: httpx.AsyncClient, team: Team, store: Store
) -> None:
    # one generation of 100,000 individuals with k=32: about a minute of scoring here
    body = job_body(
        split={"base": 100, "validation": 190, "test": 10},
        ga={"population": 100_000, "generations": 2, "k": 32},
    )
    r = await client.post("/jobs", json=body, headers=team.headers)
    assert r.status_code == 202, r.text
    job_id = r.json()["id"]
    worker = Worker(store, heartbeat_s=0.05, lease_s=30, name="w")
    task = asyncio.create_task(worker.run_one())
    try:
        jobs = Jobs(store.engine)
        await _job_in(jobs, job_id, ("running",), 30)
        assert (await client.delete(f"/jobs/{job_id}", headers=team.headers)).status_code == 200
        done = await _job_in(jobs, job_id, FINISHED, 15)
        assert done.status == "cancelled" and done.generation == 0, done
        await asyncio.wait_for(task, 15)
    finally:
        worker.stop()
        task.cancel()


# -- item 7, the trainer's part ---------------------------------------------------------------


@pytest.mark.parametrize("method", ["GET", "DELETE"])
async def test_nul_in_a_job_id_is_a_client_error(
    client: httpx.AsyncClient, team: Team, method: str
) -> None:
    r = await client.request(method, "/jobs/ab%00cd", headers=team.headers)
    assert 400 <= r.status_code < 500, r.text


@pytest.mark.parametrize("name", ["case_base", "test_case_base", "weight_set"])
async def test_nul_in_a_name_is_a_client_error(
    client: httpx.AsyncClient, team: Team, name: str
) -> None:
    r = await client.post("/jobs", json=job_body(**{name: "k\x00"}), headers=team.headers)
    assert r.status_code == 422, r.text


def test_openapi_documents_401_and_404(settings: Settings) -> None:
    paths = create_app(settings).openapi()["paths"]
    for path, method, codes in [
        ("/jobs", "get", {"401"}),
        ("/jobs", "post", {"400", "401", "404", "422"}),
        ("/jobs/{job_id}", "get", {"401", "404"}),
        ("/jobs/{job_id}", "delete", {"401", "404", "409"}),
        ("/health", "get", {"503"}),
    ]:
        assert codes <= set(paths[path][method]["responses"]), (path, method)
