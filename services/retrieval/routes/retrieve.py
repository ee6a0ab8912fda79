"""k-NN action queries: the scene in, the chosen action and its neighbours out.

Each request's work is estimated first (`understudy.retrieve.cost`) and refused past the
budget (413, saying how to split it). A batch, or a single query estimated over the inline
threshold, runs in the fair pool (`services.retrieval.fairness`): off the event loop, a few
requests of each team at once (429 and `Retry-After` past that), teams taking turns.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import AsyncIterator, Callable, Coroutine, Sequence
from contextlib import asynccontextmanager
from dataclasses import dataclass, replace
from typing import Annotated, Any, NoReturn

from fastapi import APIRouter, Depends, HTTPException, Request, Response
from fastapi.routing import APIRoute
from pydantic_core import to_json

from services.retrieval.deps import TeamDep, team_of
from services.retrieval.fairness import Admission, Busy, FairPool
from services.retrieval.indexes import IndexCache, LoadedIndex
from services.retrieval.lookups import Lookups
from services.retrieval.metrics import Metrics
from services.retrieval.routes.weight_sets import parse_weights
from services.retrieval.schemas import (
    BatchRequest,
    BatchResponse,
    Problem,
    RetrieveRequest,
    RetrieveResponse,
    SceneQuery,
    SeeQuery,
    _Settings,
)
from services.retrieval.settings import Settings
from understudy.cases.context import CaseContext, head_angle
from understudy.protocol import Command, ProtocolError, format_command, parse_see
from understudy.retrieve import cost
from understudy.retrieve.index import CaseIndex
from understudy.retrieve.knn import Neighbour
from understudy.retrieve.similarity import Matching
from understudy.retrieve.weights import Weights
from understudy.reuse.adaptation import Reuse
from understudy.reuse.selection import adapt_extras, answer_case, select_action
from understudy.soccer.scene import Scene
from understudy.soccer.sides import relative_to_side
from understudy.store.records import TeamInfo

router = APIRouter(
    tags=["retrieval"],
    responses={
        401: {"model": Problem},
        404: {"model": Problem, "description": "unknown case base or weight set"},
        409: {"model": Problem, "description": "the case base holds no cases"},
        413: {"model": Problem, "description": "more work than the budget: split the batch"},
        422: {"model": Problem, "description": "a malformed scene, see or setting"},
        429: {
            "model": Problem,
            "description": "the team has as many batches or long queries under way as it may",
            "headers": {
                "Retry-After": {
                    "description": "seconds after which to try again",
                    "schema": {"type": "integer"},
                }
            },
        },
    },
)


@dataclass(frozen=True, slots=True)
class _Serving:
    """What a retrieval reads of the app, resolved as one dependency: FastAPI solves each
    dependency of a request anew, at ~50 µs apiece, which on this route is a k-NN query's
    worth."""

    team: TeamInfo
    indexes: IndexCache
    lookups: Lookups
    metrics: Metrics
    settings: Settings
    pool: FairPool


async def _serving(request: Request, team: TeamDep) -> _Serving:
    state = request.app.state
    return _Serving(team, state.indexes, state.lookups, state.metrics, state.settings, state.pool)


ServingDep = Annotated[_Serving, Depends(_serving)]


def _scene(q: SceneQuery | SeeQuery, where: str = "see") -> Scene:
    if isinstance(q, SceneQuery):
        return relative_to_side(q.scene.scene(), q.side)
    try:
        scene = parse_see(q.see, q.team, q.side)
    except ProtocolError as e:
        raise HTTPException(422, f"{where}: {e}") from None
    if not scene.objects:
        raise HTTPException(422, f"{where}: the scene holds no objects")
    return scene


async def _weights(s: _Settings, lookups: Lookups, team: TeamInfo) -> Weights:
    if s.weights is None:
        return Weights.equal()
    if isinstance(s.weights, str):
        if s.weights == "equal":
            return Weights.equal()
        return Weights.of((await lookups.weight_set(team.id, s.weights)).values)
    return parse_weights(s.weights)


def _json(body: dict[str, Any]) -> Response:
    # Plain dicts serialised by pydantic-core: the parts are validated already, and building a
    # model per neighbour cost ~6 µs each (0.4 s for a batch of 1,024 at k=64), more than the
    # k-NN of a small case base. The models still document the routes.
    return Response(to_json(body), media_type="application/json")


def _args(c: Command) -> list[float | str]:
    return [a if isinstance(a, float | str) else str(a) for a in c.args]


async def _prepare(s: _Settings, ctx: _Serving) -> tuple[LoadedIndex, CaseIndex, Weights]:
    case_base_id, version = await ctx.lookups.case_base_version(ctx.team.id, s.case_base)
    weights = await _weights(s, ctx.lookups, ctx.team)
    loaded = await ctx.indexes.get(case_base_id, version)
    if len(loaded.index) == 0:
        raise HTTPException(409, f"case base {s.case_base!r} holds no cases yet")
    sim = loaded.index.similarity
    presence = sim.presence if s.presence is None else s.presence
    index = loaded.with_similarity(
        replace(sim, matching=s.matching, pair=s.pair or sim.pair, presence=presence)
    )
    return loaded, index, weights


def _context(q: SceneQuery | SeeQuery, where: str = "context") -> CaseContext | None:
    if q.context is None:
        return None
    try:
        return q.context.context()
    except ValueError as e:
        raise HTTPException(422, f"{where}: {e}") from None


def _extras(
    loaded: LoadedIndex,
    neighbours: Sequence[Neighbour],
    action: Command,
    s: _Settings,
    context: CaseContext | None,
) -> tuple[Command, ...]:
    """The reused case's extras, carried over as `s.neck` says under adapted reuse
    (`adapt_extras`)."""
    i = answer_case(neighbours, loaded.index.actions, action)
    if i is None or not loaded.extras[i]:
        return ()
    if s.reuse is not Reuse.ADAPTED:
        return loaded.extras[i]
    return adapt_extras(loaded.extras[i], loaded.head_angles[i], head_angle(context), s.neck)


def _answer(
    loaded: LoadedIndex,
    index: CaseIndex,
    scene: Scene,
    weights: Weights,
    s: _Settings,
    context: CaseContext | None = None,
) -> dict[str, Any]:
    """One query's answer, shaped as `_Answer`."""
    neighbours = index.knn(scene, weights, s.k, context)
    adapt = loaded.adapted.adapter(scene) if s.reuse is Reuse.ADAPTED else None
    action = select_action(neighbours, index.actions, s.selection, adapt, s.vote)
    actions, ids = index.actions, loaded.ids
    extras = _extras(loaded, neighbours, action, s, context)
    return {
        "action": {"kind": action.kind, "args": _args(action), "command": action.text()},
        "extras": [format_command(c) for c in extras],
        "neighbours": [
            {
                "case_id": int(ids[n.index]),
                "distance": n.distance,
                "kind": actions[n.index].kind,
                "args": _args(actions[n.index]),
            }
            for n in neighbours
        ],
    }


async def _held(settings: Settings) -> None:
    """Wait before a refusal is answered (a 429 past the team's limit; a batch refused for
    any reason, which was parsed first; a query over the budget): a client that sends again
    at once, ignoring what it was told, then costs the event loop one refusal per connection
    per `refusal_delay_s`, not the thousands a second an immediate answer let it send. A
    batch's place in the pool is held meanwhile."""
    await asyncio.sleep(settings.refusal_delay_s)


def _over_budget(what: str, work: int, cases: int, s: _Settings, budget: int, fix: str) -> NoReturn:
    raise HTTPException(
        413,
        f"{what} is estimated at {work:,} case comparisons ({cases:,} cases, {s.matching}"
        f" matching, k={s.k}), over the budget of {budget:,} (UNDERSTUDY_RETRIEVE_BUDGET): {fix}",
    )


def _cheaper(cases: int, s: _Settings, budget: int) -> str:
    """What would bring one query of these settings within the budget."""

    def fits(matching: Matching, k: int) -> bool:
        return cost.most_queries(cases=cases, matching=matching, k=k, budget=budget) > 0

    ways = []
    if s.matching is Matching.OPTIMAL and fits(Matching.GREEDY, s.k):
        ways.append("greedy matching")
    if s.k > 1 and fits(s.matching, 1):
        ways.append("a smaller k")
    if not ways and fits(Matching.GREEDY, 1):
        ways.append("greedy matching and a smaller k")
    if not ways:
        return "the case base is too large for this budget even at greedy matching and k=1"
    return "ask with " + " or ".join(ways)


async def _admit(pool: FairPool, team: TeamInfo, settings: Settings) -> Admission:
    """The team's place in the pool, or a 429 (held a while, `_held`)."""
    try:
        return pool.admit(team.id)
    except Busy as e:
        busy = e
    await _held(settings)
    retry = pool.retry_after(team.id)
    raise HTTPException(
        429,
        f"team {team.name!r} has {busy.admitted} batches or long queries under way,"
        f" {busy.limit} at once at most (UNDERSTUDY_TEAM_CONCURRENCY): try again in {retry} s",
        headers={"Retry-After": str(retry)},
    )


class _AdmittedFirst(APIRoute):
    """A route whose requests take their team's place in the pool before the body is read
    (FastAPI reads and decodes it before any dependency): a team past its limit is refused
    for the price of its headers, not of parsing its batch; one refused after that (over the
    budget, malformed, of an unknown case base) keeps its place a while (`_held`). A request
    without a known token goes on to the route, which answers 401."""

    def get_route_handler(self) -> Callable[[Request], Coroutine[Any, Any, Response]]:
        handler = super().get_route_handler()

        async def admitted(request: Request) -> Response:
            team = await team_of(request)
            if team is None:
                return await handler(request)
            state = request.app.state
            with await _admit(state.pool, team, state.settings) as admission:
                request.state.admission = admission
                try:
                    return await handler(request)
                except Exception:
                    await _held(state.settings)
                    raise

        return admitted


@asynccontextmanager
async def _place(request: Request, ctx: _Serving) -> AsyncIterator[Admission]:
    """The batch's place in the pool, taken before its body was read (`_AdmittedFirst`), or
    now where its token became known only after that."""
    taken: Admission | None = getattr(request.state, "admission", None)
    if taken is not None:
        yield taken
        return
    with await _admit(ctx.pool, ctx.team, ctx.settings) as admission:
        yield admission


@router.post("/retrieve", response_model=RetrieveResponse)
async def retrieve(body: RetrieveRequest, ctx: ServingDep) -> Response:
    """The action the case base's player would take in this scene, and the cases that say so."""
    start = time.perf_counter()
    scene = _scene(body)
    context = _context(body)
    loaded, index, weights = await _prepare(body, ctx)
    cases = len(index)
    work = cost.work(
        cases=cases, queries=1, matching=body.matching, k=body.k, features=weights.has_features
    )
    budget = ctx.settings.retrieve_budget
    if work > budget:
        await _held(ctx.settings)
        _over_budget("the query", work, cases, body, budget, _cheaper(cases, body, budget))
    if work <= ctx.settings.inline_work:
        answer = _answer(loaded, index, scene, weights, body, context)
    else:
        with await _admit(ctx.pool, ctx.team, ctx.settings) as admission:
            answer = await admission.run(
                work, lambda: _answer(loaded, index, scene, weights, body, context)
            )
    ctx.metrics.retrievals.inc()
    answer["case_base_version"] = loaded.version
    answer["elapsed_ms"] = (time.perf_counter() - start) * 1e3
    return _json(answer)


async def retrieve_batch(body: BatchRequest, ctx: ServingDep, request: Request) -> Response:
    """Many scenes against one case base with the same settings, answered in order."""
    start = time.perf_counter()
    loaded, index, weights = await _prepare(body, ctx)
    cases, n = len(index), len(body.queries)
    features = weights.has_features
    work = cost.work(cases=cases, queries=n, matching=body.matching, k=body.k, features=features)
    budget = ctx.settings.retrieve_budget
    if work > budget:
        most = cost.most_queries(
            cases=cases, matching=body.matching, k=body.k, budget=budget, features=features
        )
        fix = (
            f"split it into batches of at most {most:,} queries ({-(-n // most):,} of them)"
            if most
            else f"even one query is over it: {_cheaper(cases, body, budget)}"
        )
        _over_budget(f"the batch of {n:,} queries", work, cases, body, budget, fix)

    def answer_all() -> list[bytes]:
        # each answer serialised on its own: the GIL is held in short pieces (one call over
        # the whole batch held it for ~40 ms, the loop with it)
        return [
            to_json(
                _answer(
                    loaded, index, _scene(q, f"queries[{i}].see"), weights, body,
                    _context(q, f"queries[{i}].context"),
                )
            )
            for i, q in enumerate(body.queries)
        ]  # fmt: skip

    async with _place(request, ctx) as admission:
        results = await admission.run(work, answer_all)
    ctx.metrics.retrievals.inc(n)
    tail = to_json(
        {"case_base_version": loaded.version, "elapsed_ms": (time.perf_counter() - start) * 1e3}
    )
    # {"results": [...], ...tail}, the answers' bytes as they are
    return Response(
        b'{"results":[' + b",".join(results) + b"]," + tail[1:], media_type="application/json"
    )


router.add_api_route(
    "/retrieve/batch",
    retrieve_batch,
    methods=["POST"],
    response_model=BatchResponse,
    route_class_override=_AdmittedFirst,
)
