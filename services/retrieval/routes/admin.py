"""Admin: create teams, issue their tokens (optionally expiring), list and revoke them."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Response

from services.retrieval.deps import Admin, LookupsDep, StoreDep
from services.retrieval.schemas import (
    Problem,
    TeamCreate,
    TeamName,
    TeamOut,
    TokenCreate,
    TokenListed,
    TokenOut,
)

# an id beyond the column's 32 bits would reach Postgres and fail there
TokenId = Annotated[int, Path(ge=1, lt=2**31)]

router = APIRouter(
    prefix="/admin",
    tags=["admin"],
    dependencies=[Admin],
    responses={401: {"model": Problem}, 403: {"model": Problem}},
)


# A team's routes take its name, not its id (what a client would guess from the answer's fields)
_TEAM_LINKS = {
    f"{method}TokensOfTheTeam": {
        "operationRef": f"#/paths/~1admin~1teams~1{{team}}~1tokens/{method}",
        "parameters": {"team": "$response.body#/name"},
    }
    for method in ("get", "post")
}


@router.post(
    "/teams",
    status_code=201,
    response_model=TeamOut,
    responses={201: {"links": _TEAM_LINKS}, 409: {"model": Problem}},
)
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
async def issue_token(team: TeamName, body: TokenCreate, store: StoreDep) -> TokenOut:
    issued = await store.new_token(team, body.label, expires_at=body.expires_at)
    return TokenOut(
        id=issued.info.id, team=team, token=issued.token, expires_at=issued.info.expires_at
    )


@router.get(
    "/teams/{team}/tokens", response_model=list[TokenListed], responses={404: {"model": Problem}}
)
async def list_tokens(team: TeamName, store: StoreDep) -> list[TokenListed]:
    """A team's tokens, expired and revoked ones too (never the tokens themselves)."""
    return [
        TokenListed(
            id=t.id,
            label=t.label,
            created_at=t.created_at,
            expires_at=t.expires_at,
            revoked_at=t.revoked_at,
        )
        for t in await store.tokens(team)
    ]


@router.delete(
    "/teams/{team}/tokens/{token_id}", status_code=204, responses={404: {"model": Problem}}
)
async def revoke_token(
    team: TeamName, token_id: TokenId, store: StoreDep, lookups: LookupsDep
) -> Response:
    """Revoke a token: refused from now on by this process, by the others within
    `UNDERSTUDY_LOOKUP_TTL_S`."""
    await store.revoke_token(team, token_id)
    lookups.forget_tokens()
    return Response(status_code=204)
