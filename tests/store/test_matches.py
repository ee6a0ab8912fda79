"""Uploaded matches on both databases: stored and read back per team, never across teams,
at most `max_matches` a team."""

from __future__ import annotations

import gzip
from collections.abc import AsyncIterator
from dataclasses import replace

import pytest

from understudy.store.matches import Matches, MatchUpload
from understudy.store.records import Conflict, NotFound
from understudy.store.repository import Store

UPLOAD = MatchUpload(
    "m.rcg", "imitators", "Understudy", "Sparring", 1, 2, 600, 10, True, False, "ab" * 32,
    12345, 99,
)  # fmt: skip


@pytest.fixture
async def store(database_url: str) -> AsyncIterator[Store]:
    s = Store.from_url(database_url)
    yield s
    await s.close()


async def test_a_match_is_its_teams_only(store: Store) -> None:
    alpha, beta = await store.create_team("alpha"), await store.create_team("beta")
    matches = Matches(store.engine)
    replay = gzip.compress(b'{"format":1}')
    first = await matches.add(alpha.id, UPLOAD, replay)
    second = await matches.add(alpha.id, replace(UPLOAD, label="second"), replay)
    assert {m.id for m in await matches.matches(alpha.id)} == {second.id, first.id}
    got = await matches.match(alpha.id, first.id)
    assert got.upload == UPLOAD and got.created_at == first.created_at
    assert await matches.replay(alpha.id, first.id) == replay
    assert await matches.matches(beta.id) == []
    for read in (matches.match, matches.replay, matches.delete):
        with pytest.raises(NotFound, match=first.id):
            await read(beta.id, first.id)
    await matches.delete(alpha.id, first.id)
    with pytest.raises(NotFound):
        await matches.match(alpha.id, first.id)
    assert [m.id for m in await matches.matches(alpha.id)] == [second.id]


async def test_a_team_holds_at_most_max_matches(store: Store) -> None:
    alpha, beta = await store.create_team("alpha"), await store.create_team("beta")
    matches = Matches(store.engine, max_matches=2)
    for _ in range(2):
        await matches.add(alpha.id, UPLOAD, b"x")
    with pytest.raises(Conflict, match="2 matches"):
        await matches.add(alpha.id, UPLOAD, b"x")
    await matches.add(beta.id, UPLOAD, b"x")  # another team's count is its own
    assert len(await matches.matches(alpha.id)) == 2
