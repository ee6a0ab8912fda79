"""Dependency wiring: the store, the index cache, and who is asking (team token or admin).

Every dependency is `async def`, even those that only read app state: FastAPI runs a plain
`def` dependency in a worker thread, a thread hand-off per dependency per request, which on the
retrieval hot path cost more than the k-NN query itself."""

from __future__ import annotations

import hmac
from typing import Annotated

from fastapi import Depends, HTTPException, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from fastapi.security.utils import get_authorization_scheme_param

from services.retrieval.indexes import IndexCache
from services.retrieval.lookups import Lookups
from services.retrieval.metrics import Metrics
from services.retrieval.settings import Settings
from understudy.store.records import TeamInfo
from understudy.store.repository import Store

__all__ = [
    "Admin",
    "Indexes",
    "LookupsDep",
    "MetricsDep",
    "SettingsDep",
    "StoreDep",
    "TeamDep",
    "team_of",
]

_bearer = HTTPBearer(auto_error=False, description="a team token (or the admin token)")
_UNAUTHORISED = {"WWW-Authenticate": "Bearer"}


async def _store(request: Request) -> Store:
    store: Store = request.app.state.store
    return store


async def _indexes(request: Request) -> IndexCache:
    cache: IndexCache = request.app.state.indexes
    return cache


async def _lookups(request: Request) -> Lookups:
    lookups: Lookups = request.app.state.lookups
    return lookups


async def _settings(request: Request) -> Settings:
    settings: Settings = request.app.state.settings
    return settings


async def _metrics(request: Request) -> Metrics:
    metrics: Metrics = request.app.state.metrics
    return metrics


StoreDep = Annotated[Store, Depends(_store)]
Indexes = Annotated[IndexCache, Depends(_indexes)]
LookupsDep = Annotated[Lookups, Depends(_lookups)]
SettingsDep = Annotated[Settings, Depends(_settings)]
MetricsDep = Annotated[Metrics, Depends(_metrics)]
Credentials = Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]


async def _team(request: Request, credentials: Credentials) -> TeamInfo:
    if credentials is None:
        raise HTTPException(
            401, "a team token is needed: Authorization: Bearer <token>", headers=_UNAUTHORISED
        )
    lookups: Lookups = request.app.state.lookups  # not a sub-dependency: each costs ~50 µs
    team = await lookups.team_for_token(credentials.credentials)
    if team is None:
        raise HTTPException(401, "unknown, revoked or expired token", headers=_UNAUTHORISED)
    return team


async def _admin(settings: SettingsDep, credentials: Credentials) -> None:
    if settings.admin_token is None:
        raise HTTPException(403, "no admin token is configured (UNDERSTUDY_ADMIN_TOKEN)")
    if credentials is None:
        raise HTTPException(401, "the admin token is needed", headers=_UNAUTHORISED)
    expected = settings.admin_token.get_secret_value().encode()
    if not hmac.compare_digest(credentials.credentials.encode(), expected):
        raise HTTPException(401, "wrong admin token", headers=_UNAUTHORISED)


async def team_of(request: Request) -> TeamInfo | None:
    """The team whose token the request carries, None for none or an unknown one: for what
    runs before the route's dependencies (which then answer 401)."""
    scheme, token = get_authorization_scheme_param(request.headers.get("Authorization"))
    if scheme.lower() != "bearer" or not token:
        return None
    lookups: Lookups = request.app.state.lookups
    return await lookups.team_for_token(token)


TeamDep = Annotated[TeamInfo, Depends(_team)]
Admin = Depends(_admin)
