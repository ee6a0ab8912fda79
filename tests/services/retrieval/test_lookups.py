"""The remembered lookups on each database: a change made elsewhere is seen within the TTL, a
value past half its time is answered from memory while a refresh runs beside the requests, and
a key has one lookup in flight at most."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from services.retrieval.lookups import Lookups
from understudy.store.logfiles import CaseTuple, parse_log
from understudy.store.records import NotFound, TeamInfo
from understudy.store.repository import Store

TTL = 10.0


class Clock:
    """A clock the test moves by hand, so that ages are exact and nothing waits."""

    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


@dataclass
class World:
    lookups: Lookups
    clock: Clock
    elsewhere: Store  # another process's store on the same database
    team_id: int
    case_base_id: int
    token: str
    rows: list[CaseTuple]


@pytest.fixture
async def world(database_url: str, small_logs: list[Path]) -> AsyncIterator[World]:
    store, elsewhere = Store.from_url(database_url), Store.from_url(database_url)
    team = await store.create_team("alpha")
    cb = await store.create_case_base(team.id, "k")
    token = await store.issue_token("alpha", "test")
    clock = Clock()
    lookups = Lookups(store, TTL, clock)
    try:
        yield World(
            lookups,
            clock,
            elsewhere,
            team.id,
            cb.id,
            token,
            parse_log(small_logs[0]).rows[:3],
        )
    finally:
        await lookups.close()
        await store.close()
        await elsewhere.close()


async def _version(w: World) -> int:
    return (await w.lookups.case_base_version(w.team_id, "k"))[1]


async def test_a_change_elsewhere_is_seen_once_the_ttl_is_over(world: World) -> None:
    w = world
    assert await _version(w) == 0
    await w.elsewhere.add_cases(w.case_base_id, "elsewhere", w.rows)
    w.clock.now += 0.4 * TTL
    assert await _version(w) == 0  # remembered, and young: no refresh either
    await w.lookups.close()
    assert await _version(w) == 0
    w.clock.now += 0.6 * TTL
    assert await _version(w) == 1  # its time is up: looked up in the request


async def test_past_half_its_time_a_value_is_refreshed_beside_the_request(world: World) -> None:
    w = world
    assert await _version(w) == 0
    await w.elsewhere.add_cases(w.case_base_id, "elsewhere", w.rows)
    w.clock.now += 0.6 * TTL
    assert await _version(w) == 0  # answered from memory at once...
    await w.lookups.close()
    assert await _version(w) == 1  # ...while the refresh read the new version
    w.clock.now += 0.6 * TTL  # the refreshed value's age counts from its own lookup
    assert await _version(w) == 1


async def test_a_case_base_deleted_elsewhere_is_refused_after_the_refresh(world: World) -> None:
    w = world
    await _version(w)
    await w.elsewhere.delete_case_base(w.team_id, "k")
    w.clock.now += 0.6 * TTL
    assert await _version(w) == 0
    await w.lookups.close()
    with pytest.raises(NotFound):
        await _version(w)


class Gated:
    """The store, with each case-base lookup held after its read until `go` is set."""

    def __init__(self, store: Store) -> None:
        self.store = store
        self.reads = 0
        self.read = asyncio.Event()
        self.go = asyncio.Event()

    async def case_base_version(self, team_id: int, name: str) -> tuple[int, int]:
        found = await self.store.case_base_version(team_id, name)
        self.reads += 1
        self.read.set()
        await self.go.wait()
        return found


async def _refresh_held(w: World) -> Gated:
    """Past half the TTL, a request (answered from memory: version 0) starts a refresh, which
    is then held after its read (the gate returned)."""
    gated = Gated(w.lookups.store)
    w.lookups.store = gated  # type: ignore[assignment]
    w.clock.now += 0.6 * TTL
    assert await _version(w) == 0
    await asyncio.wait_for(gated.read.wait(), 5)
    return gated


async def test_past_its_time_a_value_is_answered_while_its_refresh_is_slow(world: World) -> None:
    w = world
    await _version(w)
    await w.elsewhere.add_cases(w.case_base_id, "elsewhere", w.rows)
    gated = await _refresh_held(w)  # it read version 1
    w.clock.now += TTL
    try:
        # past its time, but its refresh is under way: no request waits for it, none starts
        # another
        assert await asyncio.wait_for(_version(w), 5) == 0
        assert gated.reads == 1
    finally:
        gated.go.set()  # a lookup held here would hold the teardown too
    await w.lookups.close()
    assert await _version(w) == 1


async def test_a_refresh_that_lands_late_leaves_a_fresh_value(world: World) -> None:
    w = world
    await _version(w)
    gated = await _refresh_held(w)
    w.clock.now += 2 * TTL  # the refresh took longer than the TTL...
    gated.go.set()
    await w.lookups.close()
    again = Gated(gated.store)
    w.lookups.store = again  # type: ignore[assignment]
    try:
        # ...and what it read is aged from when it landed: the next request is answered at once
        assert await asyncio.wait_for(_version(w), 5) == 0
        assert again.reads == 0
    finally:
        again.go.set()  # a lookup held here would hold the teardown too


async def test_requests_that_must_wait_share_one_lookup(world: World) -> None:
    w = world
    gated = Gated(w.lookups.store)
    w.lookups.store = gated  # type: ignore[assignment]
    waiting = [asyncio.ensure_future(_version(w)) for _ in range(5)]
    await asyncio.wait_for(gated.read.wait(), 5)
    gated.go.set()
    assert await asyncio.gather(*waiting) == [0] * 5
    assert gated.reads == 1


async def test_a_forget_during_a_refresh_is_not_undone_by_it(world: World) -> None:
    w = world
    await _version(w)
    gated = await _refresh_held(w)  # the refresh has read version 0...
    await gated.store.add_cases(w.case_base_id, "here", w.rows)
    w.lookups.forget(w.team_id, "k")  # ...when an upload through this service forgets it
    gated.go.set()
    await w.lookups.close()
    assert await _version(w) == 1


async def test_weight_sets_are_remembered_until_forgotten(world: World) -> None:
    w = world
    with pytest.raises(NotFound):
        await w.lookups.weight_set(w.team_id, "paper")  # not remembered: asked anew below
    await w.elsewhere.put_weight_set(w.team_id, "paper", (1, 0, 0, 0, 0, 0, 0), origin="expert")
    assert (await w.lookups.weight_set(w.team_id, "paper")).values[0] == 1
    await w.elsewhere.put_weight_set(w.team_id, "paper", (0, 1, 0, 0, 0, 0, 0), origin="expert")
    assert (await w.lookups.weight_set(w.team_id, "paper")).values[0] == 1  # remembered
    w.lookups.forget_weight_set(w.team_id, "paper")  # a put through this service
    assert (await w.lookups.weight_set(w.team_id, "paper")).values[1] == 1


class Counted:
    """The store, counting the token lookups that reach it."""

    def __init__(self, store: Store) -> None:
        self.store = store
        self.asked = 0

    async def team_for_token(self, token: str) -> TeamInfo | None:
        self.asked += 1
        return await self.store.team_for_token(token)


async def test_tokens_are_remembered_and_unknown_ones_never(world: World) -> None:
    w = world
    counted = Counted(w.lookups.store)
    w.lookups.store = counted  # type: ignore[assignment]
    team = await w.lookups.team_for_token(w.token)
    assert team is not None and team.id == w.team_id
    assert await w.lookups.team_for_token(w.token) == team
    assert counted.asked == 1  # remembered
    assert await w.lookups.team_for_token("not-a-token") is None
    assert await w.lookups.team_for_token("not-a-token") is None
    assert counted.asked == 3  # an unknown token is asked anew each time
    late = await w.elsewhere.issue_token("alpha", "late")
    assert (await w.lookups.team_for_token(late)) is not None  # issued elsewhere: found
    w.clock.now += 0.6 * TTL
    assert await w.lookups.team_for_token(w.token) == team
