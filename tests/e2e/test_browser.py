"""The `/ui` pages in a real browser (headless Chromium): each loads with no console error, and
the case drawing holds as many objects as the case. Screenshots go to $UNDERSTUDY_SCREENSHOTS
when it is set (to look at them), else to the test's temporary folder."""

from __future__ import annotations

import asyncio
import json
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from services.processes import running_server
from tests.browser import Browser, chromium, chromium_or_skip, save_screenshot
from understudy.learn.expert import expert_weights
from understudy.protocol import parse_see
from understudy.store.engine import migrate
from understudy.store.jobs import JobProgress, Jobs
from understudy.store.repository import LogFile, Store

pytestmark = pytest.mark.slow  # a browser and a server process: ~15 s


@dataclass
class Site:
    url: str
    token: str
    job: str
    running_job: str
    objects: dict[int, int]  # case position -> objects in its scene


def _metrics() -> dict[str, object]:
    return {
        "accuracy": 0.8,
        "global_f": 0.55,
        "per_action": {
            "dash": {"precision": 0.9, "recall": 0.85, "f1": 0.87, "support": 80},
            "turn": {"precision": 0.6, "recall": 0.7, "f1": 0.65, "support": 19},
            "kick": {"precision": 0.0, "recall": 0.0, "f1": 0.0, "support": 1},
        },
        "confusion": {
            "dash": {"dash": 68, "turn": 12, "kick": 0},
            "turn": {"dash": 6, "turn": 13, "kick": 0},
            "kick": {"dash": 1, "turn": 0, "kick": 0},
        },
    }


async def _fill(db: str, logs: list[Path]) -> tuple[str, str, str, dict[int, int]]:
    store = Store.from_url(db)
    try:
        team = await store.create_team("viewer")
        cb = await store.create_case_base(team.id, "k")
        await store.import_logs(cb.id, [LogFile(p, p.name) for p in logs])
        await store.put_weight_set(team.id, "expert", expert_weights().values, origin="expert")
        jobs = Jobs(store.engine)
        request = {"ga": {"population": 20}, "split": {"base": 50, "validation": 100, "test": 100}}
        done = await jobs.submit(team.id, cb.id, None, "learned", request, 30)
        claimed = await jobs.claim("w")
        assert claimed is not None
        best = [0.4 + 0.01 * i for i in range(30)]
        result = {
            "weights": {"ball": 0.7, "flag": 0.3},
            "best_per_generation": best,
            "mean_per_generation": [b - 0.1 for b in best],
            "test_metrics": {"equal": _metrics(), "learned": _metrics()},
        }
        await jobs.succeed(
            claimed,
            "w",
            (0.7, 0, 0.3, 0, 0, 0, 0),
            {"test": _metrics(), "validation_fitness": 0.69},
            result,
        )
        running = await jobs.submit(team.id, cb.id, None, "next", request, 30)
        assert (await jobs.claim("w2")) is not None
        await jobs.heartbeat(running.id, "w2", JobProgress(4, 0.5, 9.0, (0.4, 0.45, 0.5, 0.5)))
        _, rows = await store.case_rows(cb.id)
        objects = {
            i: len(parse_see(rows[i][1], rows[i][2]).objects)
            for i in (len(rows) // 2, len(rows) - 1)
        }
        return await store.issue_token("viewer"), done.id, running.id, objects
    finally:
        await store.close()


@pytest.fixture
def site(tmp_path: Path, small_logs: list[Path]) -> Iterator[Site]:
    chromium_or_skip()
    db = f"sqlite+aiosqlite:///{tmp_path / 'ui.db'}"
    migrate(db)
    token, job, running, objects = asyncio.run(_fill(db, small_logs))
    with running_server(db, "admin") as url:
        yield Site(url, token, job, running, objects)


async def _until_shown(browser: Browser, session: str, path: str, timeout: float = 30) -> None:
    """Wait until the tab has loaded `path` (after a form's submission navigated it)."""
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout
    check = f"location.pathname === {json.dumps(path)} && document.readyState === 'complete'"
    while True:
        try:
            if await browser.evaluate(session, check):
                return
        except RuntimeError:  # the old document went away under the call
            pass
        assert loop.time() < deadline, f"{path} was not shown in {timeout} s"
        await asyncio.sleep(0.05)  # polling for a condition, bounded by the deadline


def _shots(tmp_path: Path) -> Path:
    return Path(os.environ.get("UNDERSTUDY_SCREENSHOTS") or tmp_path / "screenshots")


async def test_every_page_loads_without_console_errors(site: Site, tmp_path: Path) -> None:
    pages = {
        "login": "/ui/login",
        "overview": f"/ui/?token={site.token}",
        "case": f"/ui/case-bases/k?case={min(site.objects)}&k=3",
        "case-expert": f"/ui/case-bases/k?case={max(site.objects)}&k=5&weights=expert",
        "weight-set": "/ui/weight-sets/learned",
        "job": f"/ui/jobs/{site.job}",
        "job-running": f"/ui/jobs/{site.running_job}",
    }
    async with chromium() as browser:
        for name, path in pages.items():
            # a running job's page polls for its curve: let a poll or two happen
            settle = 2.5 if name == "job-running" else 0.5
            page, session = await browser.load(site.url + path, settle_s=settle)
            save_screenshot(page, name, _shots(tmp_path))
            assert page.errors == [], f"{name}: {page.errors}"
            title = await browser.evaluate(session, "document.title")
            assert "Understudy" in title
            if name == "login":  # sign in through the form: its CSRF field, under the CSP
                await browser.evaluate(
                    session,
                    f"document.getElementById('token').value = {json.dumps(site.token)};"
                    " document.forms[0].submit()",
                )
                await _until_shown(browser, session, "/ui/")
                title = await browser.evaluate(session, "document.title")
                assert title.startswith("Overview"), title
            if name.startswith("case"):
                position = min(site.objects) if name == "case" else max(site.objects)
                drawn = await browser.evaluate(
                    session, "document.querySelectorAll('#case svg g.obj').length"
                )
                assert drawn == site.objects[position]
                shown = await browser.evaluate(
                    session,
                    "Array.from(document.querySelectorAll('#case svg g.obj'))"
                    ".filter(g => g.getBoundingClientRect().width > 0).length",
                )
                assert shown == drawn  # every object has a visible mark
            if name == "job-running":
                text = await browser.evaluate(session, "document.getElementById('live').innerText")
                assert "generation 4/30" in text
