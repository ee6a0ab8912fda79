"""k-NN action queries: the scene in, the chosen action and its neighbours out."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Annotated

from fastapi import APIRouter, Depends, HTTPException, Request, Response
from pydantic import BaseModel

from services.retrieval.deps import TeamDep
from services.retrieval.indexes import IndexCache, LoadedIndex
from services.retrieval.lookups import Lookups
from services.retrieval.metrics import Metrics
from services.retrieval.routes.weight_sets import parse_weights
from services.retrieval.schemas import (
    ActionOut,
    BatchRequest,
    BatchResponse,
    NeighbourOut,
    Problem,
    RetrieveRequest,
    RetrieveResponse,
    _Answer,
    _Query,
    _Settings,
)
from understudy.protocol import Command, ProtocolError, parse_see
from understudy.retrieve.index import CaseIndex
from understudy.retrieve.similarity import Similarity
from understudy.retrieve.weights import Weights
from understudy.reuse.adaptation import Reuse
from understudy.reuse.selection import select_action
from understudy.soccer.scene import Scene
from understudy.store.records import TeamInfo

router = APIRouter(
    tags=["retrieval"],
    responses={
        401: {"model": Problem},
        404: {"model": Problem, "description": "unknown case base or weight set"},
        409: {"model": Problem, "description": "the case base holds no cases"},
        422: {"model": Problem, "description": "a malformed scene, see or setting"},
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


async def _serving(request: Request, team: TeamDep) -> _Serving:
    state = request.app.state
    return _Serving(team, state.indexes, state.lookups, state.metrics)


ServingDep = Annotated[_Serving, Depends(_serving)]


def _scene(q: _Query) -> Scene:
    if q.scene is not None:
        return q.scene.scene()
    assert q.see is not None
    try:
        scene = parse_see(q.see, q.team)
    except ProtocolError as e:
        raise HTTPException(422, f"see: {e}") from None
    if not scene.objects:
        raise HTTPException(422, "see: the scene holds no objects")
    return scene


async def _weights(s: _Settings, lookups: Lookups, team: TeamInfo) -> Weights:
    if s.weights is None:
        return Weights.equal()
    if isinstance(s.weights, str):
        if s.weights == "equal":
            return Weights.equal()
        return Weights((await lookups.weight_set(team.id, s.weights)).values)
    return parse_weights(s.weights)


def _json(body: BaseModel) -> Response:
    # The body is built from validated parts already: serialising it directly skips FastAPI's
    # second validation against response_model and its jsonable_encoder pass (the model still
    # documents the route).
    return Response(body.model_dump_json(), media_type="application/json")


def _args(c: Command) -> list[float | str]:
    return [a if isinstance(a, float | str) else str(a) for a in c.args]


async def _prepare(s: _Settings, ctx: _Serving) -> tuple[LoadedIndex, CaseIndex, Weights]:
    case_base_id, version = await ctx.lookups.case_base_version(ctx.team.id, s.case_base)
    weights = await _weights(s, ctx.lookups, ctx.team)
    loaded = await ctx.indexes.get(case_base_id, version)
    if len(loaded.index) == 0:
        raise HTTPException(409, f"case base {s.case_base!r} holds no cases yet")
    sim = loaded.index.similarity
    index = loaded.with_similarity(Similarity(sim.form, s.matching, sim.penalty, sim.falloff))
    return loaded, index, weights


def _answer(
    loaded: LoadedIndex, index: CaseIndex, scene: Scene, weights: Weights, s: _Settings
) -> _Answer:
    neighbours = index.knn(scene, weights, s.k)
    adapt = loaded.adapted.adapter(scene) if s.reuse is Reuse.ADAPTED else None
    action = select_action(neighbours, index.actions, s.selection, adapt)
    return _Answer(
        action=ActionOut(kind=action.kind, args=_args(action), command=action.text()),
        neighbours=[
            NeighbourOut(
                case_id=int(loaded.ids[n.index]),
                distance=n.distance,
                kind=index.actions[n.index].kind,
                args=_args(index.actions[n.index]),
            )
            for n in neighbours
        ],
    )


@router.post("/retrieve", response_model=RetrieveResponse)
async def retrieve(body: RetrieveRequest, ctx: ServingDep) -> Response:
    """The action the case base's player would take in this scene, and the cases that say so."""
    start = time.perf_counter()
    scene = _scene(body)
    loaded, index, weights = await _prepare(body, ctx)
    answer = _answer(loaded, index, scene, weights, body)
    ctx.metrics.retrievals.inc()
    return _json(
        RetrieveResponse(
            action=answer.action,
            neighbours=answer.neighbours,
            case_base_version=loaded.version,
            elapsed_ms=(time.perf_counter() - start) * 1e3,
        )
    )


@router.post("/retrieve/batch", response_model=BatchResponse)
async def retrieve_batch(body: BatchRequest, ctx: ServingDep) -> Response:
    """Many scenes against one case base with the same settings, answered in order."""
    start = time.perf_counter()
    scenes = [_scene(q) for q in body.queries]
    loaded, index, weights = await _prepare(body, ctx)
    results = [_answer(loaded, index, s, weights, body) for s in scenes]
    ctx.metrics.retrievals.inc(len(results))
    return _json(
        BatchResponse(
            results=results,
            case_base_version=loaded.version,
            elapsed_ms=(time.perf_counter() - start) * 1e3,
        )
    )
