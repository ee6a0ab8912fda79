"""The match player in a real browser (headless Chromium): served at /ui/matches/{id}, it draws
every player where the game log puts it at the cycle shown, plays on, shows two matches side by
side with the originals' commands beside the imitators'; carried inline in a page opened from
disk (as report.html carries it), a 6,000-cycle match of 22 players loads (the time printed:
the 2 s target is checked by reading it, not asserted, as the house rules say of timings)."""

from __future__ import annotations

import asyncio
import gzip
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from services.processes import running_server
from tests.browser import Browser, chromium, chromium_or_skip, save_screenshot
from tests.replays import synthetic_replay, write_aggregate, write_match
from understudy.cases.rcg import GameLog, ShowRecord
from understudy.report.replay import build_replay, embed, player_assets, to_json
from understudy.store.engine import migrate
from understudy.store.matches import Matches, MatchUpload
from understudy.store.repository import Store

pytestmark = pytest.mark.slow  # a browser and a server process: ~10 s

GROUP = "window.understudyReplay.groups[0]"


@dataclass
class Site:
    url: str
    token: str
    ids: list[str]
    rcg: Path


async def _fill(db: str, folder: Path) -> tuple[str, list[str], Path]:
    rcg, rcl = write_match(folder, cycles=150, players=3)
    # the original agrees at cycle 10, not at 11
    aggregate = write_aggregate(folder, rcl, 2, {10: None, 11: "(catch 45)"})
    store = Store.from_url(db)
    try:
        team = await store.create_team("viewer")
        ids = []
        for label, originals in (("originals", []), ("imitators", [aggregate])):
            replay = build_replay(rcg, rcl, originals)
            text = to_json(replay).encode()
            upload = MatchUpload(
                rcg.name, label, replay.left, replay.right, 0, 0, len(replay.times), 6, True,
                bool(originals), "0" * 64, rcg.stat().st_size, len(text),
            )  # fmt: skip
            ids.append((await Matches(store.engine).add(team.id, upload, gzip.compress(text))).id)
        return await store.issue_token("viewer"), ids, rcg
    finally:
        await store.close()


@pytest.fixture
def site(tmp_path: Path) -> Iterator[Site]:
    chromium_or_skip()
    db = f"sqlite+aiosqlite:///{tmp_path / 'ui.db'}"
    migrate(db)
    token, ids, rcg = asyncio.run(_fill(db, tmp_path))
    with running_server(db, "admin") as url:
        yield Site(url, token, ids, rcg)


async def _until(browser: Browser, session: str, expression: str, timeout: float = 30) -> Any:
    """The expression's value once it is truthy (polled: the page draws on its own time)."""
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout
    while not (value := await browser.evaluate(session, expression)):
        assert loop.time() < deadline, f"{expression} was not true in {timeout} s"
        await asyncio.sleep(0.05)  # polling for a condition, bounded by the deadline
    return value


def _shots(tmp_path: Path) -> Path:
    return Path(os.environ.get("UNDERSTUDY_SCREENSHOTS") or tmp_path / "screenshots")


_READY = "document.documentElement.getAttribute('data-replays-ready')"


async def test_the_player_draws_the_game_logs_positions_and_plays(
    site: Site, tmp_path: Path
) -> None:
    a, b = site.ids
    async with chromium() as browser:
        page, session = await browser.load(f"{site.url}/ui/matches/{a}?with={b}&token={site.token}")
        assert await _until(browser, session, _READY) == "1"
        assert await browser.evaluate(session, f"{GROUP}.panels.length") == 2
        frames = {r.time: r for r in GameLog(site.rcg) if isinstance(r, ShowRecord)}
        for frame in (0, 77, 149):
            drawn = await browser.evaluate(
                session, f"({GROUP}.seek({frame}), {GROUP}.panels[0].drawn)"
            )
            shown = frames[drawn["cycle"]]
            assert drawn["cycle"] == frame + 1
            ball = shown.snapshot.ball
            assert (drawn["ball"]["x"], drawn["ball"]["y"]) == pytest.approx(
                (ball.x, ball.y), abs=0.0051
            )
            truth = {(p.side, p.unum): p for p in shown.snapshot.players}
            assert len(drawn["players"]) == len(truth) == 6
            for p in drawn["players"]:
                t = truth[(p["side"], p["unum"])]
                assert (p["x"], p["y"], p["body"]) == pytest.approx((t.x, t.y, t.body), abs=0.51)
                assert (p["x"], p["y"]) == pytest.approx((t.x, t.y), abs=0.0051)
        # the imitators' panel: the original's command beside the imitator's, marked where not
        marks = (
            "Array.from(document.querySelectorAll('.replay')[1].querySelectorAll('td.mark'))"
            ".map(e => e.textContent)"
        )
        for cycle, mark in ((10, "="), (11, "\u2260"), (12, "")):
            await browser.evaluate(session, f"{GROUP}.seek({cycle - 1})")
            assert (await browser.evaluate(session, marks))[1] == mark  # l 2, the second row
        save_screenshot(page, "replay-side-by-side", _shots(tmp_path))
        await browser.evaluate(session, f"({GROUP}.seek(0), {GROUP}.speed = 25, {GROUP}.play())")
        await _until(browser, session, f"{GROUP}.frame > 20")
        cycle = await browser.evaluate(
            session, "document.querySelector('canvas').getAttribute('data-cycle')"
        )
        assert int(cycle) > 1
        assert page.errors == [], page.errors


async def test_a_large_match_opens_from_disk(tmp_path: Path) -> None:
    chromium_or_skip()
    replay = synthetic_replay(6000, 11)
    page_path = tmp_path / "large.html"
    page_path.write_text(
        '<!doctype html><html lang="en"><head><meta charset="utf-8"><title>large</title>'
        f"{player_assets()}</head><body>"
        f"{embed([('originals', replay), ('imitators', synthetic_replay(6000, 11, 1))], 'x')}"
        "</body></html>",
        encoding="utf-8",
    )
    async with chromium() as browser:
        page, session = await browser.load(page_path.as_uri())
        assert await _until(browser, session, _READY) == "1"
        load_ms = await browser.evaluate(session, "window.understudyReplay.loadMs")
        size = page_path.stat().st_size
        print(f"\n6,000 cycles x 22 players, two side by side ({size:,} bytes): {load_ms:.0f} ms")
        save_screenshot(page, "replay-large", _shots(tmp_path))
        assert await browser.evaluate(session, f"{GROUP}.frames") == 6000
        drawn = await browser.evaluate(session, f"({GROUP}.seek(5999), {GROUP}.panels[0].drawn)")
        last = {(p.side, p.unum): p for p in replay.players}
        for p in drawn["players"]:
            t = last[(p["side"], p["unum"])]
            assert (p["x"], p["y"]) == pytest.approx((t.x[5999], t.y[5999]), abs=1e-9)
        assert page.errors == [], page.errors
