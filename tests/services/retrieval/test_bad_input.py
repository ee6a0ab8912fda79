"""Bad input gets a 4xx that says what was wrong, never a 5xx, and writes nothing."""

from __future__ import annotations

import gzip
from pathlib import Path

import httpx
import pytest

from tests.services.retrieval.conftest import Headers, upload

SEE = "(see 1 ((b) 5.5 -3) ((f c) 20 4))"


def _q(**kw: object) -> dict[str, object]:
    return {"case_base": "k", "see": SEE, **kw}


@pytest.mark.parametrize(
    ("body", "says"),
    [
        (_q(k=0), "k"),
        (_q(k=65), "k"),
        (_q(case_base="nope"), "nope"),
        (_q(weights="nope"), "nope"),
        (_q(weights=[1, 2, 3]), "seven"),
        (_q(weights=[-1, 0, 0, 0, 0, 0, 0]), "non-negative"),
        (_q(weights=[0] * 7), "positive"),
        (_q(weights={"ball": 1, "nets": 2}), "nets"),
        (_q(matching="best"), "matching"),
        (_q(selection="vote"), "selection"),
        (_q(vote="loudest"), "vote"),
        (_q(see="(see 1 ((b) 5.5 -3)"), "see"),
        (_q(see="(hear 1 referee kick_off)"), "not a see"),
        (_q(see="(see 1)"), "no objects"),
        ({"case_base": "k"}, "exactly one"),
        (
            {
                "case_base": "k",
                "see": SEE,
                "scene": {
                    "objects": [{"type": "ball", "name": "b", "distance": 1, "direction": 0}]
                },
            },
            "exactly one",
        ),
        ({"case_base": "k", "scene": {"objects": []}}, "objects"),
        (
            {
                "case_base": "k",
                "scene": {
                    "objects": [{"type": "flag", "name": "f zz", "distance": 1, "direction": 0}]
                },
            },
            "f zz",
        ),
        (
            {
                "case_base": "k",
                "scene": {
                    "objects": [{"type": "ball", "name": "b", "distance": -1, "direction": 0}]
                },
            },
            "distance",
        ),
    ],
)
async def test_bad_retrieve_requests(
    client: httpx.AsyncClient, loaded: Headers, body: dict[str, object], says: str
) -> None:
    r = await client.post("/retrieve", headers=loaded, json=body)
    assert 400 <= r.status_code < 500, r.text
    assert says in r.text


@pytest.mark.parametrize(
    "raw",
    [
        b'{"case_base": "k", "see": ',
        b'{"case_base": "k", "see": "(see 1 ((b) 1 2))", "weights": [NaN, 0, 0, 0, 0, 0, 1]}',
        b'{"case_base": "k", "see": "(see 1 ((b) 1 2))", "weights": [Infinity, 0, 0, 0, 0, 0, 1]}',
        b'{"case_base": "k", "scene": {"objects": [{"type": "ball", "name": "b", "distance": NaN,'
        b' "direction": 0}]}}',
        b"\xff\xfe",
        b"[]",
    ],
)
async def test_malformed_json_and_non_finite_numbers(
    client: httpx.AsyncClient, loaded: Headers, raw: bytes
) -> None:
    r = await client.post(
        "/retrieve", headers={**loaded, "Content-Type": "application/json"}, content=raw
    )
    assert r.status_code == 422, r.text
    assert r.json()["detail"]


async def test_oversized_bodies(client: httpx.AsyncClient, loaded: Headers) -> None:
    big = _q(see="(see 1 " + "((b) 1 2) " * 10_000 + ")")
    r = await client.post("/retrieve", headers=loaded, json=big)
    assert r.status_code == 413 and "larger than" in r.json()["detail"]

    async def chunks():  # type: ignore[no-untyped-def]
        for _ in range(100):
            yield b" " * 1024

    r = await client.post(
        "/retrieve", headers={**loaded, "Content-Type": "application/json"}, content=chunks()
    )
    assert r.status_code == 413


async def test_empty_case_base(client: httpx.AsyncClient, loaded: Headers) -> None:
    await client.post("/case-bases", json={"name": "empty"}, headers=loaded)
    r = await client.post("/retrieve", headers=loaded, json=_q(case_base="empty"))
    assert r.status_code == 409 and "no cases" in r.json()["detail"]


async def test_bad_logs_write_nothing(
    client: httpx.AsyncClient, loaded: Headers, small_logs: list[Path], tmp_path: Path
) -> None:
    before = (await client.get("/case-bases/k", headers=loaded)).json()
    good = small_logs[2]
    truncated = tmp_path / "cut.lsf.gz"
    truncated.write_bytes(good.read_bytes()[:3000])
    garbage = tmp_path / "noise.lsf"
    garbage.write_bytes(bytes(range(256)) * 50)
    not_gzip = tmp_path / "fake.lsf.gz"
    not_gzip.write_bytes(b"\x1f\x8b" + b"\x00" * 100)
    empty = tmp_path / "empty.lsf"
    empty.write_bytes(b"")
    for bad in (truncated, garbage, not_gzip, empty):
        r = await upload(client, loaded, "k", [good, bad])
        assert r.status_code == 422, r.text
        body = r.json()
        assert bad.name in body["detail"]
        assert [f["status"] for f in body["files"]][-1] == "failed"
    wrong_name = tmp_path / "notes.txt"
    wrong_name.write_bytes(gzip.decompress(good.read_bytes()))
    r = await upload(client, loaded, "k", [wrong_name])
    assert r.status_code == 422 and ".lsf" in r.json()["detail"]
    r = await client.post("/case-bases/k/logs", headers=loaded)
    assert r.status_code == 422
    assert (await client.get("/case-bases/k", headers=loaded)).json() == before


async def test_oversized_log(client: httpx.AsyncClient, loaded: Headers, tmp_path: Path) -> None:
    big = tmp_path / "big.lsf"
    big.write_bytes(b"(see 1 ((b) 1 2))\n" * 200_000)  # 3.6 MB > the 2 MB per-file limit
    r = await upload(client, loaded, "k", [big])
    assert r.status_code == 413 and "big.lsf" in r.json()["detail"]
