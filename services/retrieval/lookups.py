"""The two lookups every retrieval makes (whose token, which case base at which version),
remembered for a second: on the hot path they cost more than a small k-NN query.

A change made through this service (an upload, a delete) is seen at once; one made by another
process (`understudy import`) within `ttl` seconds.
"""

from __future__ import annotations

import time
from typing import Any

from understudy.store.records import TeamInfo
from understudy.store.repository import Store, hash_token

__all__ = ["Lookups"]


class Lookups:
    def __init__(self, store: Store, ttl: float) -> None:
        self.store = store
        self.ttl = ttl
        self._teams: dict[str, tuple[float, TeamInfo]] = {}
        self._versions: dict[tuple[int, str], tuple[float, tuple[int, int]]] = {}

    async def team_for_token(self, token: str) -> TeamInfo | None:
        key = hash_token(token)  # never keep the token itself
        now = time.monotonic()
        hit = self._teams.get(key)
        if hit is not None and now - hit[0] < self.ttl:
            return hit[1]
        team = await self.store.team_for_token(token)
        if team is not None:
            self._bound(self._teams)
            self._teams[key] = (now, team)
        return team

    async def case_base_version(self, team_id: int, name: str) -> tuple[int, int]:
        """(id, version); NotFound is never remembered."""
        key = (team_id, name)
        now = time.monotonic()
        hit = self._versions.get(key)
        if hit is not None and now - hit[0] < self.ttl:
            return hit[1]
        found = await self.store.case_base_version(team_id, name)
        self._bound(self._versions)
        self._versions[key] = (now, found)
        return found

    def forget(self, team_id: int, name: str) -> None:
        self._versions.pop((team_id, name), None)

    @staticmethod
    def _bound(d: dict[Any, Any]) -> None:
        if len(d) > 10_000:  # bounded: a flood of tokens or names must not grow it
            d.clear()
