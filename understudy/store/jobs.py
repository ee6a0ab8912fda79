"""Training jobs in the database: submit, list, cancel; claim, heartbeat, finish, release, reap.

Workers claim the oldest queued job in one statement: on Postgres the candidate row is locked
with `FOR UPDATE SKIP LOCKED`, so concurrent workers never take the same job; SQLite serialises
writers and runs one worker. Every write a worker makes after its claim is conditional on still
owning the job (`id`, `worker`, `status = running`): a worker that lost its lease (the reaper
requeued the job) cannot overwrite the new owner's progress or write a weight set.

A worker that is stopped puts its job back at once (`release`); one that dies leaves it to the
reaper, which requeues it a lease after its last heartbeat.
"""

from __future__ import annotations

import uuid
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from typing import Any

from sqlalchemy import insert, select, update
from sqlalchemy.ext.asyncio import AsyncEngine

from understudy.store.models import CaseBase, TrainingJob, WeightSetRow
from understudy.store.records import Conflict, NotFound, weight_fields

__all__ = ["FINISHED", "MAX_ATTEMPTS", "JobInfo", "JobProgress", "Jobs"]

MAX_ATTEMPTS = 2  # a job is claimed at most twice: requeued once after a lost worker
FINISHED = ("succeeded", "failed", "cancelled")


def _now() -> datetime:
    return datetime.now(UTC)


@dataclass(frozen=True, slots=True)
class JobInfo:
    id: str
    team_id: int
    case_base_id: int
    test_case_base_id: int | None
    weight_set: str
    request: dict[str, Any]
    status: str
    attempts: int
    worker: str | None
    cancel_requested: bool
    generation: int
    generations: int
    best_fitness: float | None
    eta_s: float | None
    result: dict[str, Any] | None
    error: str | None
    created_at: datetime
    started_at: datetime | None
    heartbeat_at: datetime | None
    finished_at: datetime | None
    history: tuple[float, ...] = ()  # the best fitness so far after each generation


@dataclass(frozen=True, slots=True)
class JobProgress:
    generation: int
    best_fitness: float
    eta_s: float
    history: tuple[float, ...] = ()


def _info(r: Any) -> JobInfo:
    return JobInfo(
        r.id, r.team_id, r.case_base_id, r.test_case_base_id, r.weight_set, r.request, r.status,
        r.attempts, r.worker, bool(r.cancel_requested), r.generation, r.generations,
        r.best_fitness, r.eta_s, r.result, r.error, r.created_at, r.started_at, r.heartbeat_at,
        r.finished_at, tuple(r.history or ()),
    )  # fmt: skip


def _owned(job_id: str, worker: str) -> Any:
    return (
        (TrainingJob.id == job_id)
        & (TrainingJob.worker == worker)
        & (TrainingJob.status == "running")
    )


class Jobs:
    """The jobs table over one database (the engine the store uses)."""

    def __init__(self, engine: AsyncEngine) -> None:
        self.engine = engine

    # -- the API side ---------------------------------------------------------------------

    async def submit(
        self,
        team_id: int,
        case_base_id: int,
        test_case_base_id: int | None,
        weight_set: str,
        request: dict[str, Any],
        generations: int,
    ) -> JobInfo:
        job_id = uuid.uuid4().hex
        async with self.engine.begin() as conn:
            await conn.execute(
                insert(TrainingJob).values(
                    id=job_id, team_id=team_id, case_base_id=case_base_id,
                    test_case_base_id=test_case_base_id, weight_set=weight_set, request=request,
                    status="queued", attempts=0, cancel_requested=False, generation=0,
                    generations=generations, created_at=_now(),
                )
            )  # fmt: skip
        return await self.job(team_id, job_id)

    async def job(self, team_id: int, job_id: str) -> JobInfo:
        """A team's job; another team's is as absent as a missing one."""
        async with self.engine.connect() as conn:
            r = (
                await conn.execute(
                    select(TrainingJob).where(
                        TrainingJob.id == job_id, TrainingJob.team_id == team_id
                    )
                )
            ).first()
        if r is None:
            raise NotFound(f"no job {job_id!r}")
        return _info(r)

    async def get(self, job_id: str) -> JobInfo:
        async with self.engine.connect() as conn:
            r = (await conn.execute(select(TrainingJob).where(TrainingJob.id == job_id))).first()
        if r is None:
            raise NotFound(f"no job {job_id!r}")
        return _info(r)

    async def jobs(self, team_id: int, limit: int = 100) -> list[JobInfo]:
        async with self.engine.connect() as conn:
            rows = await conn.execute(
                select(TrainingJob)
                .where(TrainingJob.team_id == team_id)
                .order_by(TrainingJob.created_at.desc(), TrainingJob.id)
                .limit(limit)
            )
            return [_info(r) for r in rows]

    async def cancel(self, team_id: int, job_id: str) -> JobInfo:
        """Cancel a queued job at once; ask a running one's worker to stop."""
        now = _now()
        async with self.engine.begin() as conn:
            mine = (TrainingJob.id == job_id) & (TrainingJob.team_id == team_id)
            await conn.execute(
                update(TrainingJob)
                .where(mine & (TrainingJob.status == "queued"))
                .values(status="cancelled", cancel_requested=True, finished_at=now,
                        error="cancelled before it started")
            )  # fmt: skip
            await conn.execute(
                update(TrainingJob)
                .where(mine & (TrainingJob.status == "running"))
                .values(cancel_requested=True)
            )
        job = await self.job(team_id, job_id)
        if job.status in ("succeeded", "failed"):
            raise Conflict(f"job {job_id} has already {job.status}")
        return job

    # -- the worker side ------------------------------------------------------------------

    async def claim(self, worker: str) -> JobInfo | None:
        """Take the oldest queued job, or None."""
        now = _now()
        async with self.engine.begin() as conn:
            pick = (
                select(TrainingJob.id)
                .where(TrainingJob.status == "queued")
                .order_by(TrainingJob.created_at, TrainingJob.id)
                .limit(1)
            )
            if conn.dialect.name == "postgresql":
                pick = pick.with_for_update(skip_locked=True)
            r = await conn.execute(
                update(TrainingJob)
                .where(TrainingJob.id == pick.scalar_subquery(), TrainingJob.status == "queued")
                .values(status="running", worker=worker, attempts=TrainingJob.attempts + 1,
                        started_at=now, heartbeat_at=now)
                .returning(TrainingJob.id)
            )  # fmt: skip
            job_id = r.scalar()
        return None if job_id is None else await self.get(job_id)

    async def heartbeat(
        self, job_id: str, worker: str, progress: JobProgress | None = None
    ) -> tuple[bool, bool]:
        """(still mine, cancel asked): refresh the lease and report progress."""
        values: dict[str, Any] = {"heartbeat_at": _now()}
        if progress is not None:
            values.update(
                generation=progress.generation,
                best_fitness=progress.best_fitness,
                eta_s=progress.eta_s,
                history=list(progress.history),
            )
        async with self.engine.begin() as conn:
            r = await conn.execute(
                update(TrainingJob)
                .where(_owned(job_id, worker))
                .values(**values)
                .returning(TrainingJob.cancel_requested)
            )
            row = r.first()
        return (row is not None, bool(row[0]) if row is not None else False)

    async def succeed(
        self,
        job: JobInfo,
        worker: str,
        weights: tuple[float, ...],
        metrics: dict[str, Any],
        result: dict[str, Any],
    ) -> bool:
        """Write the weight set and finish the job, in one transaction; False (and nothing
        written) when the worker no longer owns the job."""
        now = _now()
        cols = weight_fields(weights)
        fields = dict(origin="trainer", job_id=job.id, metrics=metrics, updated_at=now, **cols)
        async with self.engine.begin() as conn:
            r = await conn.execute(
                update(TrainingJob)
                .where(_owned(job.id, worker))
                .values(status="succeeded", result=result, finished_at=now, heartbeat_at=now,
                        eta_s=0.0)
            )  # fmt: skip
            if r.rowcount != 1:
                return False  # nothing written
            # the same upsert as Store.put_weight_set, inside this transaction
            w = await conn.execute(
                update(WeightSetRow)
                .where(WeightSetRow.team_id == job.team_id, WeightSetRow.name == job.weight_set)
                .values(**fields)
            )
            if w.rowcount == 0:
                await conn.execute(
                    insert(WeightSetRow).values(
                        team_id=job.team_id, name=job.weight_set, created_at=now, **fields
                    )
                )
        return True

    async def end(self, job_id: str, worker: str, status: str, error: str | None) -> bool:
        """Finish an owned job as failed or cancelled, with the reason."""
        if status not in ("failed", "cancelled"):
            raise ValueError(f"a job ends failed or cancelled, not {status!r}")
        async with self.engine.begin() as conn:
            r = await conn.execute(
                update(TrainingJob)
                .where(_owned(job_id, worker))
                .values(status=status, error=error, finished_at=_now())
            )
            return r.rowcount == 1

    async def release(self, job_id: str, worker: str) -> bool:
        """Queue an owned running job again because its worker is stopping (the service
        shuts down): at once, not a lease later, and the interrupted attempt is not counted."""
        async with self.engine.begin() as conn:
            r = await conn.execute(
                update(TrainingJob)
                .where(_owned(job_id, worker))
                .values(status="queued", worker=None, attempts=TrainingJob.attempts - 1,
                        error="requeued: its worker was stopped")
            )  # fmt: skip
            return r.rowcount == 1

    async def reap(self, lease_s: float) -> tuple[int, int]:
        """Requeue (once) or fail the running jobs whose worker stopped heartbeating for
        longer than the lease; cancel them when a cancel was asked. (requeued, ended)."""
        now = _now()
        stale = (TrainingJob.status == "running") & (
            TrainingJob.heartbeat_at < now - timedelta(seconds=lease_s)
        )
        lost = f"its worker stopped heartbeating for over {lease_s:g} s"
        async with self.engine.begin() as conn:
            c = await conn.execute(
                update(TrainingJob)
                .where(stale & TrainingJob.cancel_requested)
                .values(status="cancelled", finished_at=now, error=f"cancelled; {lost}")
            )
            f = await conn.execute(
                update(TrainingJob)
                .where(stale & (TrainingJob.attempts >= MAX_ATTEMPTS))
                .values(status="failed", finished_at=now,
                        error=f"failed after {MAX_ATTEMPTS} attempts: {lost}")
            )  # fmt: skip
            q = await conn.execute(
                update(TrainingJob)
                .where(stale & (TrainingJob.attempts < MAX_ATTEMPTS))
                .values(status="queued", worker=None, error=f"requeued: {lost}")
            )
        return q.rowcount, c.rowcount + f.rowcount

    async def case_base_name(self, case_base_id: int) -> str:
        async with self.engine.connect() as conn:
            name = (
                await conn.execute(select(CaseBase.name).where(CaseBase.id == case_base_id))
            ).scalar()
        if name is None:
            raise NotFound(f"no case base with id {case_base_id}")
        return str(name)
