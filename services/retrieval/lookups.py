"""The lookups every retrieval makes (whose token, which case base at which version, which
weights by name), remembered for `ttl` seconds: on the hot path they cost more than a small
k-NN query.

A change made through this service (an upload, a delete, a weight set put) is seen at once; one
made by another process (`understudy import`, the trainer) once a refresh has read it: within
`ttl` seconds and the time a lookup takes. A value past half its time is
refreshed beside the requests, which go on being answered from memory until the refresh lands,
and a key has at most one lookup in flight, which every request that must wait for it shares.
Under load a lookup takes many turns of the event loop (each step of the database driver is
one), so a request that waited for its own once a second per key cost up to a second.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Awaitable, Callable, Hashable
from typing import Any, TypeVar

from understudy.store.records import NotFound, TeamInfo, WeightSetInfo
from understudy.store.repository import Store, hash_token

__all__ = ["Lookups"]

log = logging.getLogger(__name__)
V = TypeVar("V")
_LIMIT = 10_000  # entries a cache holds: a flood of tokens or names must not grow it
_Key = tuple[str, Hashable]  # (which lookup, its key)


class Lookups:
    def __init__(
        self, store: Store, ttl: float, clock: Callable[[], float] = time.monotonic
    ) -> None:
        self.store = store
        self.ttl = ttl
        self.clock = clock
        self._values: dict[_Key, tuple[float, Any]] = {}
        self._fetching: dict[_Key, asyncio.Task[Any]] = {}
        # bumped by every forget: a lookup that began before it must not write back what it read
        self._epoch = 0

    async def team_for_token(self, token: str) -> TeamInfo | None:
        """The token's team; an unknown token (None) is never remembered."""
        team: TeamInfo | None = await self._lookup(
            ("team", hash_token(token)),  # never keep the token itself
            lambda: self.store.team_for_token(token),
        )
        return team

    async def case_base_version(self, team_id: int, name: str) -> tuple[int, int]:
        """(id, version); NotFound is never remembered."""
        found: tuple[int, int] = await self._lookup(
            ("case_base", (team_id, name)), lambda: self.store.case_base_version(team_id, name)
        )
        return found

    async def weight_set(self, team_id: int, name: str) -> WeightSetInfo:
        """A stored weight set; NotFound is never remembered."""
        found: WeightSetInfo = await self._lookup(
            ("weight_set", (team_id, name)), lambda: self.store.weight_set(team_id, name)
        )
        return found

    def forget(self, team_id: int, name: str) -> None:
        """A case base changed through this service: the next request looks it up anew."""
        self._forget(("case_base", (team_id, name)))

    def forget_weight_set(self, team_id: int, name: str) -> None:
        """A weight set changed through this service: the next request looks it up anew."""
        self._forget(("weight_set", (team_id, name)))

    def forget_tokens(self) -> None:
        """A token was revoked through this service: every token is looked up anew (the
        cache keys hashes, and a revocation names a token by its id)."""
        self._epoch += 1
        for key in [k for k in (*self._values, *self._fetching) if k[0] == "team"]:
            self._values.pop(key, None)
            self._fetching.pop(key, None)

    async def close(self) -> None:
        """Wait for the lookups under way (before the store closes)."""
        await asyncio.gather(*self._fetching.values(), return_exceptions=True)

    def _forget(self, key: _Key) -> None:
        self._epoch += 1
        self._values.pop(key, None)
        self._fetching.pop(key, None)  # a lookup under way read too early: it is not shared

    async def _lookup(self, key: _Key, fetch: Callable[[], Awaitable[V]]) -> V:
        hit = self._values.get(key)
        running = self._fetching.get(key)
        if hit is not None and self.ttl > 0:
            age = self.clock() - hit[0]
            if age < self.ttl / 2:
                value: V = hit[1]
                return value
            if age < self.ttl or running is not None:
                if running is None:
                    self._start(key, fetch)
                value = hit[1]
                return value
        task = running if running is not None else self._start(key, fetch)
        # shielded: a request that goes away does not cancel the lookup the others wait for
        found: V = await asyncio.shield(task)
        return found

    def _start(self, key: _Key, fetch: Callable[[], Awaitable[Any]]) -> asyncio.Task[Any]:
        epoch = self._epoch

        async def run() -> Any:
            try:
                value = await fetch()
            except NotFound:
                if epoch == self._epoch:
                    self._values.pop(key, None)
                raise
            if epoch == self._epoch:
                if value is None:
                    self._values.pop(key, None)
                else:
                    if len(self._values) >= _LIMIT:
                        self._values.clear()
                    # aged from when it landed: under load a lookup can take longer than the
                    # TTL, and a value aged from when it began would land expired, making the
                    # next request wait for a lookup of its own
                    self._values[key] = (self.clock(), value)
            return value

        task = asyncio.create_task(run())
        self._fetching[key] = task
        task.add_done_callback(lambda t: self._done(key, t))
        return task

    def _done(self, key: _Key, task: asyncio.Task[Any]) -> None:
        if self._fetching.get(key) is task:
            del self._fetching[key]
        if task.cancelled():
            return
        e = task.exception()  # retrieved here too, for the refreshes no request waited for
        if e is not None and not isinstance(e, NotFound):
            log.warning("looking up %s failed: %s", key[0], e)
