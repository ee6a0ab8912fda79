"""The trainer's HTTP API: submit, list, show and cancel weight-learning jobs.

Every route but /health needs a team token (`Authorization: Bearer <token>`, the tokens the
retrieval service's admin issues); a team sees only its own jobs and case bases.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from datetime import datetime
from typing import Annotated, Any

from fastapi import Depends, FastAPI, HTTPException, Request
from fastapi.responses import JSONResponse
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from pydantic import BaseModel, ConfigDict, Field

from services.trainer.settings import Settings
from understudy.learn.ga import GASettings
from understudy.retrieve.similarity import Form, Matching, Similarity
from understudy.store.jobs import JobInfo, Jobs
from understudy.store.records import Conflict, NotFound, TeamInfo
from understudy.store.repository import Store

__all__ = ["JobRequest", "create_app"]

NAME = r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$"


class SplitIn(BaseModel):
    """Sizes: base and validation cases from the case base; test cases from the test case
    base when one is named, otherwise a third disjoint part of the case base."""

    model_config = ConfigDict(extra="forbid")
    base: int = Field(default=350, ge=1)
    validation: int = Field(default=3000, ge=1)
    test: int = Field(default=3000, ge=1)


class SimilarityIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    form: Form = Form.BOUNDED
    matching: Matching = Matching.GREEDY
    penalty: float = Field(default=10.0, ge=0)
    falloff: float = Field(default=1.0, ge=0)


class JobRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")
    case_base: str = Field(min_length=1, max_length=128, pattern=NAME)
    test_case_base: str | None = Field(default=None, min_length=1, max_length=128, pattern=NAME)
    split: SplitIn = Field(default_factory=lambda: SplitIn())
    ga: dict[str, Any] = Field(default_factory=dict, description="GA settings (paper defaults)")
    similarity: SimilarityIn = Field(default_factory=lambda: SimilarityIn())
    seed: int = 0
    weight_set: str = Field(min_length=1, max_length=128, pattern=NAME)


class JobOut(BaseModel):
    id: str
    status: str
    case_base: str
    test_case_base: str | None
    weight_set: str
    request: dict[str, Any]
    attempts: int
    generation: int
    generations: int
    best_fitness: float | None
    eta_s: float | None
    history: list[float] = Field(
        default_factory=list, description="the best fitness so far after each generation"
    )
    error: str | None
    result: dict[str, Any] | None
    created_at: datetime
    started_at: datetime | None
    heartbeat_at: datetime | None
    finished_at: datetime | None


_bearer = HTTPBearer(auto_error=False)
_UNAUTHORISED = {"WWW-Authenticate": "Bearer"}


def _store(request: Request) -> Store:
    store: Store = request.app.state.store
    return store


def _jobs(request: Request) -> Jobs:
    jobs: Jobs = request.app.state.jobs
    return jobs


StoreDep = Annotated[Store, Depends(_store)]
JobsDep = Annotated[Jobs, Depends(_jobs)]


async def _team(
    store: StoreDep, credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]
) -> TeamInfo:
    if credentials is None:
        raise HTTPException(
            401, "a team token is needed: Authorization: Bearer <token>", headers=_UNAUTHORISED
        )
    team = await store.team_for_token(credentials.credentials)
    if team is None:
        raise HTTPException(401, "unknown token", headers=_UNAUTHORISED)
    return team


TeamDep = Annotated[TeamInfo, Depends(_team)]


async def _out(jobs: Jobs, j: JobInfo) -> JobOut:
    return JobOut(
        id=j.id, status=j.status, case_base=await jobs.case_base_name(j.case_base_id),
        test_case_base=None if j.test_case_base_id is None
        else await jobs.case_base_name(j.test_case_base_id),
        weight_set=j.weight_set, request=j.request, attempts=j.attempts, generation=j.generation,
        generations=j.generations, best_fitness=j.best_fitness, eta_s=j.eta_s,
        history=list(j.history), error=j.error,
        result=j.result, created_at=j.created_at, started_at=j.started_at,
        heartbeat_at=j.heartbeat_at, finished_at=j.finished_at,
    )  # fmt: skip


def create_app(settings: Settings | None = None) -> FastAPI:
    """The trainer's API on the database `settings.database_url` names (already migrated)."""
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        store = Store.from_url(settings.database_url)
        app.state.store = store
        app.state.jobs = Jobs(store.engine)
        try:
            yield
        finally:
            await store.close()

    app = FastAPI(title="Understudy trainer", version="1", lifespan=lifespan)

    @app.get("/health")
    async def health(store: StoreDep) -> dict[str, str]:
        await store.ping()
        return {"status": "ok"}

    @app.post("/jobs", status_code=202, response_model=JobOut)
    async def submit(body: JobRequest, store: StoreDep, jobs: JobsDep, team: TeamDep) -> JobOut:
        """Queue a job; 202 and the job (its `id` to poll)."""
        try:
            ga = GASettings.from_mapping({**body.ga, "seed": body.seed})
            Similarity(**body.similarity.model_dump())
        except (TypeError, ValueError) as e:
            raise HTTPException(422, f"GA settings: {e}") from None
        cb = await store.case_base(team.id, body.case_base)
        test_cb = (
            None
            if body.test_case_base is None
            else await store.case_base(team.id, body.test_case_base)
        )
        s = body.split
        own = test_cb is None
        need = s.base + s.validation + (s.test if own else 0)
        if need > cb.cases:
            parts = f"base {s.base} + validation {s.validation}" + (
                f" + test {s.test}" if own else ""
            )
            raise HTTPException(
                422, f"{parts} cases is more than the {cb.cases} cases of case base {cb.name!r}"
            )
        if test_cb is not None and s.test > test_cb.cases:
            raise HTTPException(
                422,
                f"test {s.test} cases is more than the {test_cb.cases} cases of {test_cb.name!r}",
            )
        request = body.model_dump(mode="json")
        request["ga"] = {k: v for k, v in ga.to_json().items() if k != "seed"}
        job = await jobs.submit(
            team.id, cb.id, None if test_cb is None else test_cb.id, body.weight_set, request,
            ga.generations,
        )  # fmt: skip
        return await _out(jobs, job)

    @app.get("/jobs", response_model=list[JobOut])
    async def list_jobs(jobs: JobsDep, team: TeamDep) -> list[JobOut]:
        return [await _out(jobs, j) for j in await jobs.jobs(team.id)]

    @app.get("/jobs/{job_id}", response_model=JobOut)
    async def show(job_id: str, jobs: JobsDep, team: TeamDep) -> JobOut:
        return await _out(jobs, await jobs.job(team.id, job_id))

    @app.delete("/jobs/{job_id}", response_model=JobOut)
    async def cancel(job_id: str, jobs: JobsDep, team: TeamDep) -> JobOut:
        """Cancel: a queued job at once, a running one at its worker's next heartbeat."""
        return await _out(jobs, await jobs.cancel(team.id, job_id))

    async def not_found(_: Request, e: Exception) -> JSONResponse:
        return JSONResponse(status_code=404, content={"detail": str(e)})

    async def conflict(_: Request, e: Exception) -> JSONResponse:
        return JSONResponse(status_code=409, content={"detail": str(e)})

    app.add_exception_handler(NotFound, not_found)
    app.add_exception_handler(Conflict, conflict)
    return app
