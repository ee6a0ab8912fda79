"""A headless Chromium driven over the DevTools protocol, for the browser tests: load a page,
collect what its console reported (errors, uncaught exceptions, failed loads), evaluate script,
take a screenshot. The tests skip, saying why, where Debian's `chromium` is not installed."""

from __future__ import annotations

import asyncio
import base64
import contextlib
import itertools
import json
import re
import shutil
import subprocess
import tempfile
from collections.abc import AsyncIterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
import websockets

from services.processes import stop

FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--disable-dev-shm-usage",
    "--hide-scrollbars",
    "--remote-debugging-port=0",
    "--remote-allow-origins=*",
    "about:blank",
]


def chromium_or_skip() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    pytest.skip(
        "no headless browser: install Debian's `chromium` (`apt-get install -y "
        "chromium`; .ci/run does) to run the browser tests"
    )


@dataclass
class Loaded:
    """A page after its load event: what the console said, and a way to run script in it."""

    url: str
    errors: list[str] = field(default_factory=list)
    screenshot: bytes = b""


class Browser:
    def __init__(self, ws: Any) -> None:
        self.ws = ws
        self.ids = itertools.count(1)
        self.waiting: dict[int, asyncio.Future[dict[str, Any]]] = {}
        self.events: asyncio.Queue[dict[str, Any]] = asyncio.Queue()
        self.reader = asyncio.ensure_future(self._read())

    async def _read(self) -> None:
        async for raw in self.ws:
            msg = json.loads(raw)
            if "id" in msg and msg["id"] in self.waiting:
                self.waiting.pop(msg["id"]).set_result(msg)
            else:
                await self.events.put(msg)

    async def call(self, method: str, session: str | None = None, **params: Any) -> dict[str, Any]:
        i = next(self.ids)
        fut: asyncio.Future[dict[str, Any]] = asyncio.get_running_loop().create_future()
        self.waiting[i] = fut
        msg: dict[str, Any] = {"id": i, "method": method, "params": params}
        if session:
            msg["sessionId"] = session
        await self.ws.send(json.dumps(msg))
        reply = await asyncio.wait_for(fut, 30)
        if "error" in reply:
            raise RuntimeError(f"{method}: {reply['error']}")
        result: dict[str, Any] = reply.get("result", {})
        return result

    async def load(
        self, url: str, *, width: int = 1280, height: int = 900, settle_s: float = 0.5
    ) -> tuple[Loaded, str]:
        """Open `url` in a new tab; the page's console errors, and its session for `evaluate`."""
        target = (await self.call("Target.createTarget", url="about:blank"))["targetId"]
        session = (await self.call("Target.attachToTarget", targetId=target, flatten=True))[
            "sessionId"
        ]
        for domain in ("Page", "Runtime", "Log", "Network"):
            await self.call(f"{domain}.enable", session)
        await self.call(
            "Emulation.setDeviceMetricsOverride",
            session,
            width=width,
            height=height,
            deviceScaleFactor=1,
            mobile=False,
        )
        page = Loaded(url)
        await self.call("Page.navigate", session, url=url)
        loop = asyncio.get_running_loop()
        deadline = None
        while True:
            timeout = 30.0 if deadline is None else max(0.0, deadline - loop.time())
            try:
                ev = await asyncio.wait_for(self.events.get(), timeout)
            except TimeoutError:
                if deadline is None:
                    raise RuntimeError(f"{url} did not load in 30 s") from None
                break
            if ev.get("sessionId") != session:
                continue
            method, p = ev.get("method"), ev.get("params", {})
            if method == "Page.loadEventFired" and deadline is None:
                deadline = loop.time() + settle_s  # late errors (script after load) count too
            elif method == "Runtime.exceptionThrown":
                d = p["exceptionDetails"]
                page.errors.append(f"exception: {d.get('exception', {}).get('description') or d}")
            elif method == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                page.errors.append(
                    "console.error: "
                    + " ".join(
                        str(a.get("value", a.get("description", ""))) for a in p.get("args", [])
                    )
                )
            elif method == "Log.entryAdded" and p["entry"]["level"] == "error":
                page.errors.append(f"log: {p['entry'].get('text')} {p['entry'].get('url', '')}")
            elif method == "Network.loadingFailed" and not p.get("canceled"):
                page.errors.append(f"failed load: {p.get('errorText')}")
        shot = await self.call(
            "Page.captureScreenshot", session, format="png", captureBeyondViewport=True
        )
        page.screenshot = base64.b64decode(shot["data"])
        return page, session

    async def evaluate(self, session: str, expression: str) -> Any:
        r = await self.call("Runtime.evaluate", session, expression=expression, returnByValue=True)
        return r["result"].get("value")


@contextlib.asynccontextmanager
async def chromium() -> AsyncIterator[Browser]:
    """A headless Chromium for one test, stopped after it."""
    exe = chromium_or_skip()
    # Chromium's helper processes may still be writing into the profile just after the main
    # process is gone ("Directory not empty" once in a full run): a leftover temporary profile
    # is harmless, a test failing on its removal is not
    with tempfile.TemporaryDirectory(
        prefix="understudy-chromium-", ignore_cleanup_errors=True
    ) as profile:
        log = Path(profile) / "stderr.log"
        with open(log, "wb") as err:
            proc = subprocess.Popen(
                [exe, *FLAGS, f"--user-data-dir={profile}/data"],
                stdout=subprocess.DEVNULL,
                stderr=err,
            )
        try:
            url = await _devtools_url(log, proc)
            async with websockets.connect(url, max_size=64 * 1024 * 1024) as ws:
                browser = Browser(ws)
                try:
                    yield browser
                finally:
                    browser.reader.cancel()
        finally:
            stop(proc, 10)


async def _devtools_url(log: Path, proc: subprocess.Popen[bytes]) -> str:
    """The browser's DevTools address, from what it printed at start."""
    loop = asyncio.get_running_loop()
    deadline = loop.time() + 60
    while loop.time() < deadline:
        m = re.search(rb"DevTools listening on (ws://\S+)", log.read_bytes())
        if m:
            return m.group(1).decode()
        if proc.poll() is not None:
            raise RuntimeError(f"chromium exited ({proc.returncode}): {log.read_text()[-2000:]}")
        await asyncio.sleep(0.05)
    raise RuntimeError("chromium did not open its DevTools port in 60 s")


def save_screenshot(page: Loaded, name: str, folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.png"
    path.write_bytes(page.screenshot)
    return path
