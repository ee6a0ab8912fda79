"""`POST /matches` and its siblings, on both databases: an uploaded match is its team's only,
reads back as the game log says, and one that cannot be read or passes a cap is refused with
its file and line named, nothing stored."""

from __future__ import annotations

import gzip
import json
import tempfile
from pathlib import Path

import httpx
import pytest

from services.retrieval import Settings
from tests.replays import LEFT, RIGHT, write_match
from tests.services.retrieval.conftest import Headers, MakeTeam
from understudy.report.replay import decode


@pytest.fixture
def settings(database_url: str) -> Settings:
    return Settings(
        database_url=database_url,
        admin_token="admin-secret",
        max_file_bytes=2 * 1024 * 1024,
        max_match_cycles=300,
        max_matches=3,
    )


async def _upload(
    client: httpx.AsyncClient, headers: Headers, *files: tuple[str, Path, str], label: str = ""
) -> httpx.Response:
    parts = [
        (field, (name, path.read_bytes(), "application/octet-stream"))
        for field, path, name in files
    ]
    return await client.post("/matches", files=parts, data={"label": label}, headers=headers)


async def test_upload_list_get_replay_delete(
    client: httpx.AsyncClient, make_team: MakeTeam, tmp_path: Path
) -> None:
    alpha, beta = await make_team("alpha"), await make_team("beta")
    rcg, rcl = write_match(tmp_path, cycles=60, players=3)
    gz = tmp_path / "m.rcg.gz"
    gz.write_bytes(gzip.compress(rcg.read_bytes()))
    r = await _upload(client, alpha, ("rcg", gz, "m.rcg.gz"), ("rcl", rcl, "m.rcl"), label="first")
    assert r.status_code == 201, r.text
    m = r.json()
    assert (m["left"], m["right"], m["score"], m["cycles"], m["players"]) == (
        LEFT,
        RIGHT,
        [0, 0],
        60,
        6,
    )
    assert (m["file_name"], m["label"], m["commands"], m["originals"]) == (
        "m.rcg.gz",
        "first",
        True,
        False,
    )
    r = await client.get("/matches", headers=alpha)
    assert [x["id"] for x in r.json()] == [m["id"]]
    assert (await client.get(f"/matches/{m['id']}", headers=alpha)).json() == m
    r = await client.get(f"/matches/{m['id']}/replay", headers=alpha)
    assert r.status_code == 200 and r.headers["content-type"] == "application/json"
    replay = decode(r.json())
    assert len(replay.times) == 60 and len(replay.players[0].commands) == 60
    plain = await client.get(
        f"/matches/{m['id']}/replay", headers={**alpha, "Accept-Encoding": "identity"}
    )
    assert "content-encoding" not in plain.headers and json.loads(plain.content) == r.json()
    # another team finds nothing of it
    assert (await client.get("/matches", headers=beta)).json() == []
    for path in (f"/matches/{m['id']}", f"/matches/{m['id']}/replay"):
        assert (await client.get(path, headers=beta)).status_code == 404
    assert (await client.delete(f"/matches/{m['id']}", headers=beta)).status_code == 404
    assert (await client.delete(f"/matches/{m['id']}", headers=alpha)).status_code == 204
    assert (await client.get("/matches", headers=alpha)).json() == []
    assert (await client.get("/matches")).status_code == 401


async def test_bad_uploads_are_refused_and_nothing_is_stored(
    client: httpx.AsyncClient, make_team: MakeTeam, tmp_path: Path
) -> None:
    alpha = await make_team("alpha")
    rcg, rcl = write_match(tmp_path, cycles=20, players=1)
    broken = tmp_path / "broken.rcg"
    lines = rcg.read_text().splitlines()
    lines[5] = "(show 4 ((b) 1 2"
    broken.write_text("\n".join(lines))
    r = await _upload(client, alpha, ("rcg", broken, "broken.rcg"))
    assert r.status_code == 422 and "broken.rcg, line 6" in r.json()["detail"], r.text
    long, _ = write_match(tmp_path, cycles=301, players=1, name="long")
    r = await _upload(client, alpha, ("rcg", long, "long.rcg"))
    assert r.status_code == 422 and "more than 300 cycles" in r.json()["detail"], r.text
    r = await _upload(client, alpha, ("rcg", rcg, "match.lsf"))
    assert r.status_code == 422 and ".rcg" in r.json()["detail"]
    bad_rcl = tmp_path / "bad.rcl"
    bad_rcl.write_text(rcl.read_text() + "nonsense\n")
    r = await _upload(client, alpha, ("rcg", rcg, "m.rcg"), ("rcl", bad_rcl, "bad.rcl"))
    assert r.status_code == 422 and "bad.rcl, line 41" in r.json()["detail"], r.text
    cut = tmp_path / "cut.rcg.gz"
    cut.write_bytes(gzip.compress(rcg.read_bytes())[:300])
    r = await _upload(client, alpha, ("rcg", cut, "cut.rcg.gz"))
    assert r.status_code == 422 and "cut.rcg.gz: truncated or corrupt" in r.json()["detail"]
    assert tempfile.gettempdir() not in r.text
    big = tmp_path / "big.rcg"
    big.write_bytes(b"ULG6\n" + b"x" * (3 * 1024 * 1024))
    r = await _upload(client, alpha, ("rcg", big, "big.rcg"))
    assert r.status_code == 413 and "big.rcg" in r.json()["detail"]
    assert (await client.get("/matches", headers=alpha)).json() == []


async def test_a_team_holds_max_matches(
    client: httpx.AsyncClient, make_team: MakeTeam, tmp_path: Path
) -> None:
    alpha = await make_team("alpha")
    rcg, _ = write_match(tmp_path, cycles=5, players=1)
    for _ in range(3):
        assert (await _upload(client, alpha, ("rcg", rcg, "m.rcg"))).status_code == 201
    r = await _upload(client, alpha, ("rcg", rcg, "m.rcg"))
    assert r.status_code == 409 and "3 matches" in r.json()["detail"]


async def test_pages_list_and_play_the_teams_matches_only(
    client: httpx.AsyncClient, make_team: MakeTeam, tmp_path: Path
) -> None:
    alpha, beta = await make_team("alpha"), await make_team("beta")
    rcg, rcl = write_match(tmp_path, cycles=30, players=2)
    ids = []
    for label in ("originals", "imitators"):
        r = await _upload(client, alpha, ("rcg", rcg, "m.rcg"), ("rcl", rcl, "m.rcl"), label=label)
        ids.append(r.json()["id"])
    other = (await _upload(client, beta, ("rcg", rcg, "theirs.rcg"))).json()["id"]
    token = alpha["Authorization"].removeprefix("Bearer ")
    r = await client.get("/ui/matches", params={"token": token}, follow_redirects=True)
    assert r.status_code == 200
    assert all(f"/ui/matches/{i}" in r.text for i in ids) and other not in r.text
    r = await client.get("/ui/matches/compare", params={"a": ids[0], "b": ids[1]})
    assert r.status_code == 303 and r.headers["location"] == f"/ui/matches/{ids[0]}?with={ids[1]}"
    r = await client.get(f"/ui/matches/{ids[0]}", params={"with": ids[1]})
    assert r.status_code == 200 and 'src="/ui/static/replay.js"' in r.text
    assert all(f'data-src="/ui/matches/{i}/replay.json"' in r.text for i in ids)
    r = await client.get(f"/ui/matches/{ids[0]}/replay.json")
    assert r.status_code == 200 and len(decode(r.json()).times) == 30
    for path in (f"/ui/matches/{other}", f"/ui/matches/{ids[0]}?with={other}"):
        assert (await client.get(path)).status_code == 404
    assert (await client.get(f"/ui/matches/{other}/replay.json")).status_code == 404
