"""Admin: create teams and issue their tokens."""

from __future__ import annotations

from fastapi import APIRouter

from services.retrieval.deps import Admin, StoreDep
from services.retrieval.schemas import Problem, TeamCreate, TeamOut, TokenCreate, TokenOut

router = APIRouter(
    prefix="/admin",
    tags=["admin"],
    dependencies=[Admin],
    responses={401: {"model": Problem}, 403: {"model": Problem}},
)


@router.post("/teams", status_code=201, response_model=TeamOut, responses={409: {"model": Problem}})
async def create_team(body: TeamCreate, store: StoreDep) -> TeamOut:
    team = await store.create_team(body.name)
    return TeamOut(id=team.id, name=team.name)


@router.get("/teams", response_model=list[TeamOut])
async def list_teams(store: StoreDep) -> list[TeamOut]:
    return [TeamOut(id=t.id, name=t.name) for t in await store.teams()]


@router.post(
    "/teams/{team}/tokens",
    status_code=201,
    response_model=TokenOut,
    responses={404: {"model": Problem}},
)
async def issue_token(team: str, body: TokenCreate, store: StoreDep) -> TokenOut:
    token = await store.issue_token(team, body.label)
    return TokenOut(team=team, token=token)
