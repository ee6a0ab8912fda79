"""`understudy demo` end to end in a shortened configuration: every process real, on free local
ports; the output folder holds the logs, the database, report.html with its pictures, and the
figures; the report loads in a real browser without console errors."""

from __future__ import annotations

import json
import re
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from tests.browser import chromium
from tests.conftest import ROOT
from understudy.cases.rcg import GameLog, ShowRecord

pytestmark = pytest.mark.slow  # a whole demo: two matches, two services, ~60 s


@pytest.fixture(scope="module")
def demo_out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("demo") / "out"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "understudy.cli.main",
            "demo",
            "--out",
            str(out),
            "--players",
            "3",
            "--cycles",
            "300",
            "--play-cycles",
            "100",
            "--generations",
            "5",
            "--matches",
            "2",
            "--match-cycles",
            "200",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "[7/7]" in r.stdout and "report.html" in r.stdout
    return out


def test_the_output_folder_holds_everything(demo_out: Path) -> None:
    assert len(list((demo_out / "logs" / "record").glob("*.lsf"))) == 6
    assert len(list((demo_out / "logs" / "shadow").glob("*.lsf"))) == 3
    assert len(list((demo_out / "logs" / "play").glob("*.lsf"))) == 3
    assert (demo_out / "understudy.db").stat().st_size > 0
    f = json.loads((demo_out / "figures.json").read_text())
    assert set(f["evaluation"]) == {"equal", "expert", "learned"}
    for m in f["evaluation"].values():
        assert 0 <= m["accuracy"] <= 1 and m["confusion"]
    assert f["training"]["generations"] == 5 and len(f["training"]["best_per_generation"]) == 5
    assert f["case_bases"]["krislet"]["cases"] > 0
    im = f["imitation"]
    assert im["imitators"]["players"] == 3 and im["imitators"]["queries"] > 0
    assert im["shadow"]["players"] == 3 and im["shadow"]["scored"] > 0
    lf = im["live_fidelity"]  # from the imitators' puppets, the built-in Krislet
    assert lf["paired"] > 0 and 0 <= lf["kind_params"] <= lf["kind"] <= 1
    ml = f["match_level"]
    assert ml["matches"] == 2 and ml["opponent"] == "Sparring"
    for team in ("imitators", "original"):
        t = ml[team]
        assert t["goals_for"]["n"] == t["goals_against"]["n"] == 2
        assert abs(sum(t["mix"].values()) - 1) < 1e-3
    assert ml["imitators"]["live_fidelity"]["paired"] > 0
    assert ml["original"]["live_fidelity"] is None
    # the first fast match of each team was uploaded: /ui/matches of the demo's database has it
    uploaded = ml["uploaded"]
    assert [u["team"] for u in uploaded] == ["Krislet", "Understudy"]
    assert all("/ui/matches/" in u["page"] for u in uploaded), uploaded
    with sqlite3.connect(demo_out / "understudy.db") as db:
        rows = dict(db.execute("SELECT id, originals FROM matches").fetchall())
    # the imitators' match carries its puppets' answers, the originals' has none
    assert rows == {uploaded[0]["id"]: 0, uploaded[1]["id"]: 1}
    for name in ("fitness.svg", "case.svg", "confusion-learned.svg", "weights-learned.svg"):
        assert (demo_out / "plots" / name).read_text().startswith("<svg")
    report = (demo_out / "report.html").read_text()
    assert report.count("<svg") >= 10 and 'id="case"' in report
    assert "Live fidelity" in report and "Match level" in report
    # the report replays the first fast match of each team, the imitators' puppets' answers in
    assert 'class="replay-group"' in report and report.count('type="application/json"') == 2
    for n in range(2):
        assert len(list((demo_out / "logs" / "aggregate" / f"imitators-{n}").glob("*.lsf"))) == 3
    # every pitch wrote the server's game logs, finished and named as rcssserver names them
    games = sorted((demo_out / "games").iterdir())
    assert {g.name for g in games} >= {"pitch-record", "pitch-play"} and len(games) == 2 + 4
    for g in games:
        rcg, rcl = sorted(g.glob("*.rcg")), sorted(g.glob("*.rcl"))
        assert len(rcg) == len(rcl) == 1 and rcg[0].stem == rcl[0].stem
        assert re.fullmatch(r"\d{14}-\w+_\d+-vs-\w+_\d+", rcg[0].stem)
        log = GameLog(rcg[0])
        assert any(isinstance(r, ShowRecord) for r in log) and not log.errors


async def test_the_report_loads_in_a_browser(demo_out: Path) -> None:
    async with chromium() as browser:
        page, session = await browser.load((demo_out / "report.html").as_uri())
        assert page.errors == []
        drawn = await browser.evaluate(
            session, "document.querySelectorAll('#case svg g.obj').length"
        )
        expected = await browser.evaluate(
            session, "Number(document.getElementById('case').dataset.objects)"
        )
        assert drawn == expected > 0
        (demo_out / "report.png").write_bytes(page.screenshot)
        group = "window.understudyReplay.groups[0]"
        assert await browser.evaluate(session, f"{group}.panels.length") == 2
        # the imitators' panel shows the originals' commands: some cycle has one marked
        marks = await browser.evaluate(
            session,
            f"(() => {{ const g = {group}; const seen = [];"
            " for (let f = 0; f < g.frames; f++) { g.seek(f);"
            " document.querySelectorAll('.replay')[1].querySelectorAll('td.mark')"
            ".forEach(e => seen.push(e.textContent)); } return seen; })()",
        )
        assert "=" in marks or "\u2260" in marks
