"""The trainer's HTTP API: submit, list, show and cancel weight-learning jobs.

Every route but /health needs a team token (`Authorization: Bearer <token>`, the tokens the
retrieval service's admin issues); a team sees only its own jobs and case bases.

A job is bounded before it is queued: every number of its request has a range (the schema's),
and the whole job two caps of the trainer's settings: the distance evaluations its GA may ask
for (`max_job_cost`) and the case pairs its tensors may hold (`max_job_pairs`).
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from dataclasses import fields
from datetime import datetime
from typing import Annotated, Any

from fastapi import Depends, FastAPI, HTTPException, Path, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from pydantic import BaseModel, ConfigDict, Field, model_validator

from services.conformance import Integer, PresenceRule, RequestBody, conform
from services.trainer.settings import ENV_PREFIX, Settings
from services.trainer.supervisor import Supervisor
from understudy.learn.ga import GASettings
from understudy.retrieve.similarity import Form, Matching, PairCost, Similarity
from understudy.store.jobs import JobInfo, Jobs
from understudy.store.records import Conflict, NotFound, TeamInfo
from understudy.store.repository import Store

__all__ = ["JobRequest", "create_app"]

NAME = r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$"
JOB_ID = r"^[0-9a-f]{32}$"
# Ranges of a request's numbers. What a whole job may cost is the settings' caps; these keep
# each number where the GA and the database handle it (a column is 32 bits, a seed 32 bits).
MAX_POPULATION = 100_000  # (P, 7) weights: 5.6 MB a copy at the most
MAX_GENERATIONS = 10_000  # ten times the paper's; the history is written with each heartbeat
MAX_TOURNAMENT = 16  # contestants drawn: (2, P, tournament) integers a generation
MAX_K = 64
MAX_CASES = 1_000_000  # each part of a split
MAX_SIMILARITY = 10_000.0  # penalty and falloff, in metres or the form's units
SEEDS = 2**32

# the GA's defaults (the paper's), in one place
_GA: dict[str, Any] = {f.name: f.default for f in fields(GASettings)}


class SplitIn(RequestBody):
    """Sizes: base and validation cases from the case base; test cases from the test case
    base when one is named, otherwise a third disjoint part of the case base."""

    base: Integer = Field(default=350, ge=1, le=MAX_CASES)
    validation: Integer = Field(default=3000, ge=1, le=MAX_CASES)
    test: Integer = Field(default=3000, ge=1, le=MAX_CASES)


class GAIn(RequestBody):
    """The GA's settings; the defaults are the paper's (`understudy.learn.ga.GASettings`)."""

    model_config = ConfigDict(allow_inf_nan=False)
    population: Integer = Field(default=_GA["population"], ge=2, le=MAX_POPULATION)
    generations: Integer = Field(default=_GA["generations"], ge=1, le=MAX_GENERATIONS)
    tournament: Integer = Field(default=_GA["tournament"], ge=1, le=MAX_TOURNAMENT)
    crossover_rate: float = Field(default=_GA["crossover_rate"], ge=0, le=1)
    mutation_rate: float = Field(default=_GA["mutation_rate"], ge=0, le=1)
    mutation_scale: float = Field(default=_GA["mutation_scale"], ge=0, le=1)
    elitism: Integer = Field(default=_GA["elitism"], ge=0, lt=MAX_POPULATION)
    patience: Integer | None = Field(default=_GA["patience"], ge=1, le=MAX_GENERATIONS)
    k: Integer = Field(default=_GA["k"], ge=1, le=MAX_K)
    features: bool = Field(
        default=False,
        description="learn the context features' weights too (body, play_mode, change,"
        " last_action, memory: a genome of 12), from the stored cases' contexts",
    )

    @model_validator(mode="after")
    def _consistent(self) -> GAIn:
        self.settings(0)  # tournament and elitism within the population
        return self

    def settings(self, seed: int) -> GASettings:
        return GASettings(**self.model_dump(), seed=seed)


class SimilarityIn(RequestBody):
    model_config = ConfigDict(allow_inf_nan=False)
    form: Form = Field(default=Form.BOUNDED, strict=False)
    matching: Matching = Field(default=Matching.GREEDY, strict=False)
    penalty: float = Field(default=10.0, ge=0, le=MAX_SIMILARITY)
    falloff: float = Field(default=1.0, ge=0, le=MAX_SIMILARITY)
    pair: PairCost = Field(default=Similarity().pair, strict=False)
    presence: PresenceRule = Field(default=Similarity().presence)


class JobRequest(RequestBody):
    model_config = ConfigDict(
        json_schema_extra={
            "examples": [  # a quick one: the defaults are the paper's run
                {
                    "case_base": "krislet",
                    "weight_set": "learned",
                    "split": {"base": 40, "validation": 60, "test": 50},
                    "ga": {"population": 8, "generations": 5},
                    "seed": 0,
                }
            ]
        },
    )
    case_base: str = Field(min_length=1, max_length=128, pattern=NAME)
    test_case_base: str | None = Field(default=None, min_length=1, max_length=128, pattern=NAME)
    split: SplitIn = Field(default_factory=lambda: SplitIn())
    ga: GAIn = Field(default_factory=lambda: GAIn())
    similarity: SimilarityIn = Field(default_factory=lambda: SimilarityIn())
    seed: Integer = Field(default=0, ge=0, lt=SEEDS, description="seeds the split and the GA")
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


class ErrorOut(BaseModel):
    detail: str


class WorkersOut(BaseModel):
    alive: int = Field(description="worker processes running now")
    wanted: int = Field(description="worker processes this service keeps")
    restarts: int = Field(description="workers started again after one died")


class HealthOut(BaseModel):
    status: str = Field(description="ok, or unavailable (503)")
    detail: str | None = None
    workers: WorkersOut | None = Field(
        default=None, description="the workers this process keeps (none when it keeps none)"
    )


def _error(description: str) -> dict[str, Any]:
    return {"model": ErrorOut, "description": description}


Responses = dict[int | str, dict[str, Any]]
UNAUTHORISED: Responses = {401: _error("no token, or one the service does not know")}
NO_JOB: Responses = {404: _error("the team has no such job")}
JobId = Annotated[str, Path(pattern=JOB_ID, description="a job's id (32 hex digits)")]
_JOB_LINKS = {
    f"{method}TheJob": {
        "operationRef": f"#/paths/~1jobs~1{{job_id}}/{method}",
        "parameters": {"job_id": "$response.body#/id"},
    }
    for method in ("get", "delete")
}


def _refuse(loc: tuple[str, ...], message: str) -> RequestValidationError:
    """A 422 in the shape of the schema's own (a list of errors, each where and what)."""
    return RequestValidationError([{"type": "value_error", "loc": ("body", *loc), "msg": message}])


def _check_caps(body: JobRequest, settings: Settings) -> None:
    s, ga = body.split, body.ga
    cost = ga.population * ga.generations * s.validation * s.base
    if cost > settings.max_job_cost:
        raise _refuse(
            ("ga",),
            f"population {ga.population} × generations {ga.generations} × validation "
            f"{s.validation} × base {s.base} = {cost:.3g} distance evaluations is more than "
            f"this trainer's max_job_cost of {settings.max_job_cost:.3g} "
            f"({ENV_PREFIX}MAX_JOB_COST)",
        )
    pairs = s.base * (s.validation + s.test)
    if pairs > settings.max_job_pairs:
        raise _refuse(
            ("split",),
            f"base {s.base} × (validation {s.validation} + test {s.test}) = {pairs:.3g} case "
            f"pairs is more than this trainer's max_job_pairs of {settings.max_job_pairs:.3g} "
            f"({ENV_PREFIX}MAX_JOB_PAIRS)",
        )


def create_app(settings: Settings | None = None, supervisor: Supervisor | None = None) -> FastAPI:
    """The trainer's API on the database `settings.database_url` names (already migrated);
    with a `supervisor`, its workers start and stop with the app and /health counts them."""
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        store = Store.from_url(settings.database_url)
        app.state.store = store
        app.state.jobs = Jobs(store.engine)
        app.state.supervisor = supervisor
        watch = None
        try:
            if supervisor is not None:
                supervisor.start()  # from the event loop's thread, which lives as long as they do
                watch = asyncio.create_task(supervisor.watch(app.state.jobs))
            yield
        finally:
            if watch is not None:
                watch.cancel()
                with contextlib.suppress(asyncio.CancelledError):
                    await watch
            if supervisor is not None:
                await asyncio.to_thread(supervisor.stop)
            await store.close()

    app = FastAPI(title="Understudy trainer", version="1", lifespan=lifespan)

    @app.get(
        "/health",
        response_model=HealthOut,
        responses={503: {"model": HealthOut, "description": "no database, or no live worker"}},
    )
    async def health(request: Request, store: StoreDep) -> JSONResponse:
        """The database answers and, where this process keeps workers, one is alive."""
        sup: Supervisor | None = request.app.state.supervisor
        workers = None if sup is None else WorkersOut(**sup.health())
        problem = None
        try:
            await store.ping()
        except Exception as e:  # any driver error: not healthy
            problem = f"database: {e}"
        if problem is None and workers is not None and workers.wanted and not workers.alive:
            problem = f"no live worker (0 of {workers.wanted})"
        out = HealthOut(status="unavailable" if problem else "ok", detail=problem, workers=workers)
        return JSONResponse(out.model_dump(), status_code=503 if problem else 200)

    @app.post(
        "/jobs",
        status_code=202,
        response_model=JobOut,
        responses={
            202: {"links": _JOB_LINKS},
            **UNAUTHORISED,
            404: _error("the team has no such case base"),
        },
    )
    async def submit(body: JobRequest, store: StoreDep, jobs: JobsDep, team: TeamDep) -> JobOut:
        """Queue a job; 202 and the job (its `id` to poll). 422 when a number is out of its
        range or the job costs more than the trainer's caps."""
        _check_caps(body, settings)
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
            raise _refuse(
                ("split",),
                f"{parts} cases is more than the {cb.cases} cases of case base {cb.name!r}",
            )
        if test_cb is not None and s.test > test_cb.cases:
            raise _refuse(
                ("split", "test"),
                f"test {s.test} cases is more than the {test_cb.cases} cases of {test_cb.name!r}",
            )
        job = await jobs.submit(
            team.id, cb.id, None if test_cb is None else test_cb.id, body.weight_set,
            body.model_dump(mode="json"), body.ga.generations,
        )  # fmt: skip
        return await _out(jobs, job)

    @app.get("/jobs", response_model=list[JobOut], responses=UNAUTHORISED)
    async def list_jobs(jobs: JobsDep, team: TeamDep) -> list[JobOut]:
        return [await _out(jobs, j) for j in await jobs.jobs(team.id)]

    @app.get("/jobs/{job_id}", response_model=JobOut, responses={**UNAUTHORISED, **NO_JOB})
    async def show(job_id: JobId, jobs: JobsDep, team: TeamDep) -> JobOut:
        return await _out(jobs, await jobs.job(team.id, job_id))

    @app.delete(
        "/jobs/{job_id}",
        response_model=JobOut,
        responses={**UNAUTHORISED, **NO_JOB, 409: _error("the job has already finished")},
    )
    async def cancel(job_id: JobId, jobs: JobsDep, team: TeamDep) -> JobOut:
        """Cancel: a queued job at once, a running one inside its generation, a heartbeat or
        so later."""
        return await _out(jobs, await jobs.cancel(team.id, job_id))

    async def not_found(_: Request, e: Exception) -> JSONResponse:
        return JSONResponse(status_code=404, content={"detail": str(e)})

    async def conflict(_: Request, e: Exception) -> JSONResponse:
        return JSONResponse(status_code=409, content={"detail": str(e)})

    app.add_exception_handler(NotFound, not_found)
    app.add_exception_handler(Conflict, conflict)
    conform(app, ErrorOut)
    return app
