"""The two lookups every retrieval makes (whose token, which case base at which version),
remembered for `ttl` seconds: on the hot path they cost more than a small k-NN query.

A change made through this service (an upload, a delete) is seen at once; one made by another
process (`understudy import`) within `ttl` seconds. A value past half its time is still
answered from memory while a refresh runs beside the request, so a key in steady use is never
looked up in a request's path: under load a database round trip there cost a request 5-10 ms
once a second per key and worker (the answers a live match waits for).
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Awaitable, Callable, Hashable
from typing import Any, TypeVar

from understudy.store.records import NotFound, TeamInfo
from understudy.store.repository import Store, hash_token

__all__ = ["Lookups"]

log = logging.getLogger(__name__)
V = TypeVar("V")
_LIMIT = 10_000  # entries a cache holds: a flood of tokens or names must not grow it


class Lookups:
    def __init__(self, store: Store, ttl: float,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.store = store
        self.ttl = ttl
        self.clock = clock
        self._teams: dict[Hashable, tuple[float, Any]] = {}
        self._versions: dict[Hashable, tuple[float, Any]] = {}
        self._refreshing: set[tuple[int, Hashable]] = set()
        self._tasks: set[asyncio.Task[Any]] = set()
        # bumped by every forget: a lookup that began before it must not write back what it read
        self._epoch = 0

    async def team_for_token(self, token: str) -> TeamInfo | None:
        """The token's team; an unknown token (None) is never remembered."""
        key = hash_token(token)  # never keep the token itself
        team: TeamInfo | None = await self._lookup(
            self._teams, key, lambda: self.store.team_for_token(token))
        return team

    async def case_base_version(self, team_id: int, name: str) -> tuple[int, int]:
        """(id, version); NotFound is never remembered."""
        found: tuple[int, int] = await self._lookup(
            self._versions, (team_id, name), lambda: self.store.case_base_version(team_id, name))
        return found

    def forget(self, team_id: int, name: str) -> None:
        self._epoch += 1
        self._versions.pop((team_id, name), None)

    async def close(self) -> None:
        """Wait for the refreshes under way (before the store closes)."""
        await asyncio.gather(*self._tasks, return_exceptions=True)

    async def _lookup(self, cache: dict[Hashable, tuple[float, Any]], key: Hashable,
                      fetch: Callable[[], Awaitable[V]]) -> V:
        hit = cache.get(key)
        if hit is not None:
            age = self.clock() - hit[0]
            if age < self.ttl:
                if age >= self.ttl / 2:
                    self._refresh(cache, key, fetch)
                value: V = hit[1]
                return value
        return await self._fetch(cache, key, fetch)

    async def _fetch(self, cache: dict[Hashable, tuple[float, Any]], key: Hashable,
                     fetch: Callable[[], Awaitable[V]]) -> V:
        started, epoch = self.clock(), self._epoch
        try:
            value = await fetch()
        except NotFound:
            cache.pop(key, None)
            raise
        if epoch == self._epoch:
            if value is None:
                cache.pop(key, None)
            else:
                if len(cache) >= _LIMIT:
                    cache.clear()
                cache[key] = (started, value)  # as fresh as the moment the lookup began
        return value

    def _refresh(self, cache: dict[Hashable, tuple[float, Any]], key: Hashable,
                 fetch: Callable[[], Awaitable[Any]]) -> None:
        mark = (id(cache), key)
        if mark in self._refreshing:
            return
        self._refreshing.add(mark)

        async def refresh() -> None:
            try:
                await self._fetch(cache, key, fetch)
            except NotFound:
                pass  # forgotten: the next request looks it up and is refused
            except Exception as e:  # the value stays until its time is up, then a request asks
                log.warning("refreshing lookup %r failed: %s", key, e)
            finally:
                self._refreshing.discard(mark)

        task = asyncio.create_task(refresh())
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)
