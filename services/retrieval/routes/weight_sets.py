"""A team's weight sets: put, get, list, delete."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, Response

from services.retrieval.deps import LookupsDep, StoreDep, TeamDep
from services.retrieval.schemas import Name, Problem, WeightSetIn, WeightSetOut
from understudy.retrieve.weights import Weights
from understudy.store.records import WeightSetInfo

router = APIRouter(prefix="/weight-sets", tags=["weight sets"], responses={401: {"model": Problem}})


def _out(w: WeightSetInfo) -> WeightSetOut:
    return WeightSetOut(
        name=w.name,
        weights=_mapping(Weights.of(w.values)),
        origin=w.origin,
        job_id=w.job_id,
        metrics=w.metrics,
        updated_at=w.updated_at,
    )


def _mapping(w: Weights) -> dict[str, float]:
    # the features only when one weighs: a weight set without them keeps its old shape
    return {**w.to_mapping(), **w.feature_mapping()}


def parse_weights(raw: list[float] | dict[str, float]) -> Weights:
    """Weights from a request: seven numbers or numbers by type; 422 for anything else."""
    try:
        return Weights.of(raw) if isinstance(raw, list) else Weights.from_mapping(raw)
    except ValueError as e:
        raise HTTPException(422, str(e)) from None


@router.put("/{name}", response_model=WeightSetOut, responses={422: {"model": Problem}})
async def put_weight_set(
    name: Name, body: WeightSetIn, store: StoreDep, team: TeamDep, lookups: LookupsDep
) -> WeightSetOut:
    w = parse_weights(body.weights)
    stored = await store.put_weight_set(
        team.id,
        name,
        (*w.values, *w.features),
        origin=body.origin,
        job_id=body.job_id,
        metrics=body.metrics,
    )
    lookups.forget_weight_set(team.id, name)
    return _out(stored)


@router.get("", response_model=list[WeightSetOut])
async def list_weight_sets(store: StoreDep, team: TeamDep) -> list[WeightSetOut]:
    return [_out(w) for w in await store.weight_sets(team.id)]


@router.get("/{name}", response_model=WeightSetOut, responses={404: {"model": Problem}})
async def get_weight_set(name: Name, store: StoreDep, team: TeamDep) -> WeightSetOut:
    return _out(await store.weight_set(team.id, name))


@router.delete("/{name}", status_code=204, responses={404: {"model": Problem}})
async def delete_weight_set(
    name: Name, store: StoreDep, team: TeamDep, lookups: LookupsDep
) -> Response:
    await store.delete_weight_set(team.id, name)
    lookups.forget_weight_set(team.id, name)
    return Response(status_code=204)
