"""The `/ui` pages: signing in, the overview, a case with its neighbours, weight sets, jobs."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import httpx
from fastapi import FastAPI

from services.retrieval.ui import COOKIE
from tests.services.retrieval.conftest import Headers, MakeTeam, upload
from understudy.cases.lsf import LsfWriter
from understudy.protocol import parse_see
from understudy.store.jobs import JobProgress, Jobs
from understudy.store.repository import Store

NS = "{http://www.w3.org/2000/svg}"


def _token(h: Headers) -> str:
    return h["Authorization"].removeprefix("Bearer ")


def _svgs(html: str) -> list[ET.Element]:
    return [ET.fromstring(m) for m in re.findall(r"<svg .*?</svg>", html, re.S)]


def _objects(svg: ET.Element) -> int:
    return sum(1 for g in svg.iter(f"{NS}g") if "obj" in (g.get("class") or "").split())


async def test_pages_need_a_token_and_keep_it_in_a_cookie(
    client: httpx.AsyncClient, loaded: Headers
) -> None:
    r = await client.get("/ui/")
    assert r.status_code == 401 and "Sign in" in r.text
    r = await client.get("/ui/", params={"token": "nonsense"}, follow_redirects=True)
    assert r.status_code == 401 and "not known" in r.text
    r = await client.get("/ui/", params={"token": _token(loaded)})
    assert r.status_code == 303 and r.cookies.get(COOKIE) == _token(loaded)
    assert (await client.get(r.headers["location"])).status_code == 200
    client.cookies.clear()
    form = await client.get("/ui/login")
    csrf = re.search(r'name="csrf" value="([^"]+)"', form.text)
    assert csrf is not None
    signed = {"token": _token(loaded), "next": "/ui/", "csrf": csrf.group(1)}
    r = await client.post("/ui/login", data=signed)
    assert r.status_code == 303 and r.headers["location"] == "/ui/"
    assert (await client.get("/ui/")).status_code == 200  # the cookie alone is enough now
    r = await client.post("/ui/login", data={**signed, "token": "wrong"})
    assert r.status_code == 401


async def test_overview_lists_case_bases_with_their_action_mix(
    client: httpx.AsyncClient, loaded: Headers
) -> None:
    r = await client.get("/ui/", params={"token": _token(loaded)}, follow_redirects=True)
    assert "<b>k</b>" in r.text
    detail = (await client.get("/case-bases/k", headers=loaded)).json()
    for kind, n in detail["kinds"].items():
        assert f"{kind}: {n:,} (" in r.text  # each kind's bar carries its count
    for svg in _svgs(r.text):
        assert svg.tag == f"{NS}svg"


async def test_case_view_draws_the_case_and_its_neighbours(
    client: httpx.AsyncClient, loaded: Headers, app: FastAPI
) -> None:
    client.cookies.set(COOKIE, _token(loaded))
    r = await client.get("/ui/case-bases/k", params={"case": 10**6, "k": 3})  # the last one
    assert r.status_code == 200, r.text
    see = re.search(r'class="see-text">(.*?)</code>', r.text, re.S)
    assert see is not None
    store: Store = app.state.store
    team = await store.team("alpha")
    info = await store.case_base(team.id, "k")
    _, rows = await store.case_rows(info.id)
    scene = parse_see(rows[-1][1], rows[-1][2], rows[-1][3])
    svgs = _svgs(r.text)
    # the case, three neighbours' breakdown bars, then three neighbours drawn
    assert _objects(svgs[0]) == len(scene.objects)
    assert f'data-objects="{len(scene.objects)}"' in r.text
    distances = [float(d) for d in re.findall(r'<td class="num">(\d+\.\d{4})</td>', r.text)]
    assert len(distances) == 3 and distances == sorted(distances)
    # a bar segment for every type that adds to a distance: at least one per neighbour not at 0
    assert r.text.count('class="part"') >= sum(d > 0 for d in distances)
    assert sum(1 for s in svgs if _objects(s) > 0) == 4
    # a random case when none is asked for
    assert (await client.get("/ui/case-bases/k")).status_code == 200


async def test_case_page_shows_the_case_bases_conflicts(
    client: httpx.AsyncClient, make_team: MakeTeam, tmp_path: Path
) -> None:
    h = await make_team("beta")
    assert (await client.post("/case-bases", json={"name": "c"}, headers=h)).status_code == 201
    lines = ["(init T (version 9))", "(init l 1 before_kick_off)"]
    for t in range(6):  # one see answered three times with a dash and three with a turn
        lines += ["(see 3 ((b) 10 0) ((g r) 40 5))", "(dash 100)" if t % 2 else "(turn 30)"]
    lines += ["(see 4 ((b) 2 0))", "(dash 20)"]
    with LsfWriter(tmp_path / "alt.lsf") as w:
        w.write_all(lines)
    assert (await upload(client, h, "c", [tmp_path / "alt.lsf"])).status_code == 200
    client.cookies.set(COOKIE, _token(h))
    r = await client.get("/ui/case-bases/c", params={"case": 6})
    assert r.status_code == 200, r.text
    section = r.text.split('<section class="conflicts">')[1].split("</section>")[0]
    assert "6 of 7 cases" in section and "dash: 3 of 4; turn: 3 of 3." in section
    assert "case=0&amp;" in section  # a link to the group's first case


async def test_unknown_names_get_a_page_that_says_so(
    client: httpx.AsyncClient, loaded: Headers
) -> None:
    client.cookies.set(COOKIE, _token(loaded))
    for path in ("/ui/case-bases/nope", "/ui/weight-sets/nope", "/ui/jobs/nope"):
        r = await client.get(path)
        assert r.status_code == 404 and "nope" in r.text, path
    r = await client.get("/ui/case-bases/k", params={"weights": "nope"})
    assert r.status_code == 404 and "weight set" in r.text


async def test_weight_set_page_shows_bars_and_test_metrics(
    client: httpx.AsyncClient, loaded: Headers, app: FastAPI
) -> None:
    metrics = {
        "test": {
            "accuracy": 0.75,
            "global_f": 0.5,
            "per_action": {
                "dash": {"precision": 0.8, "recall": 0.9, "f1": 0.85, "support": 10},
                "turn": {"precision": 0.2, "recall": 0.1, "f1": 0.13, "support": 4},
            },
            "confusion": {"dash": {"dash": 9, "turn": 1}, "turn": {"dash": 3, "turn": 1}},
        }
    }
    store: Store = app.state.store
    team = await store.team("alpha")
    # as the trainer writes them: the learned weights' metrics on the job's test cases
    await store.put_weight_set(
        team.id, "w1", (0.75, 0, 0.25, 0, 0, 0, 0), origin="trainer", metrics=metrics
    )
    client.cookies.set(COOKIE, _token(loaded))
    page = (await client.get("/ui/weight-sets/w1")).text
    assert "accuracy <b>0.7500</b>" in page and "global F <b>0.5000</b>" in page
    cells = [e for s in _svgs(page) for e in s.iter(f"{NS}rect") if e.get("class") == "cell"]
    assert len(cells) == 4
    overview = (await client.get("/ui/")).text
    assert "w1" in overview and "test accuracy 0.750" in overview


async def test_job_page_shows_the_curve_so_far(
    client: httpx.AsyncClient, loaded: Headers, app: FastAPI
) -> None:
    store: Store = app.state.store
    team = await store.team("alpha")
    info = await store.case_base(team.id, "k")
    jobs = Jobs(store.engine)
    request = {"ga": {"population": 10}, "split": {"base": 5, "validation": 5, "test": 5}}
    job = await jobs.submit(team.id, info.id, None, "learned", request, 50)
    claimed = await jobs.claim("w")
    assert claimed is not None and claimed.id == job.id
    await jobs.heartbeat(job.id, "w", JobProgress(3, 0.6, 12.0, (0.5, 0.55, 0.6)))
    client.cookies.set(COOKIE, _token(loaded))
    page = await client.get(f"/ui/jobs/{job.id}")
    assert page.status_code == 200 and 'data-finished="0"' in page.text
    assert "generation 3/50" in page.text and "best F 0.6000" in page.text
    live = await client.get(f"/ui/jobs/{job.id}/live")
    assert live.headers["X-Job-Finished"] == "0"
    points = re.search(r'class="best" points="([^"]+)"', live.text)
    assert points is not None and len(points.group(1).split()) == 3
    await jobs.end(job.id, "w", "failed", "stopped by the test")
    live = await client.get(f"/ui/jobs/{job.id}/live")
    assert live.headers["X-Job-Finished"] == "1" and "stopped by the test" in live.text
