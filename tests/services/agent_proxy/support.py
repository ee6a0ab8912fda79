"""Real UDP on 127.0.0.1: the practice pitch in-process, raw clients, and a retrieval process."""

from __future__ import annotations

import asyncio
import contextlib
import os
import signal
import subprocess
import sys
import time
from collections.abc import AsyncIterator, Iterator
from pathlib import Path
from typing import Any, cast

import httpx

from services.agent_proxy.imitator import Imitator, PlayerPlan
from services.agent_proxy.retrieval import Retrieval
from services.agent_proxy.settings import ProxySettings
from services.processes import stop
from understudy.pitch.params import ServerParams
from understudy.pitch.server import PitchServer
from understudy.pitch.world import World
from understudy.play.live import Moves
from understudy.protocol import Command

Addr = tuple[str, int]
ROOT = Path(__file__).resolve().parents[3]


class RawClient(asyncio.DatagramProtocol):
    """A UDP client that keeps every datagram it gets, with the address it came from."""

    def __init__(self) -> None:
        self.inbox: asyncio.Queue[tuple[bytes, Addr]] = asyncio.Queue()
        self.received: list[tuple[bytes, Addr]] = []
        self.transport: asyncio.DatagramTransport | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = cast(asyncio.DatagramTransport, transport)

    def datagram_received(self, data: bytes, addr: Addr) -> None:
        self.received.append((data, addr))
        self.inbox.put_nowait((data, addr))

    def error_received(self, exc: Exception) -> None:
        pass

    def send(self, data: bytes, addr: Addr) -> None:
        assert self.transport is not None
        self.transport.sendto(data, addr)

    async def get(self, timeout: float = 5.0) -> tuple[bytes, Addr]:
        return await asyncio.wait_for(self.inbox.get(), timeout)

    @property
    def port(self) -> int:
        assert self.transport is not None
        port: int = self.transport.get_extra_info("sockname")[1]
        return port

    def close(self) -> None:
        if self.transport is not None:
            self.transport.close()


async def raw_client() -> RawClient:
    loop = asyncio.get_running_loop()
    _, proto = await loop.create_datagram_endpoint(RawClient, local_addr=("127.0.0.1", 0))
    return proto


@contextlib.asynccontextmanager
async def joined_imitator(
    retrieval: Retrieval,
    case_base: str,
    pace: int = 1,
    moves: Moves = Moves(Command("move", (-10.0, 0.0))),
    steady: bool = False,
    **settings: Any,
) -> AsyncIterator[tuple[Imitator, RawClient]]:
    """One imitator of `case_base` (team Imitators, its plan's `pace`, `moves` and `steady`,
    `settings` for the rest), joined in play to a raw client as its server; it leaves on exit
    (its stats then final)."""
    from tests.waiting import until

    server = await raw_client()
    im = Imitator(
        team="Imitators",
        server=("127.0.0.1", server.port),
        retrieval=retrieval,
        plan=lambda _: PlayerPlan(case_base, moves, pace, steady),
        query_timeout_s=5.0,
        **settings,
    )
    player = asyncio.ensure_future(im.run())
    try:
        init, addr = await server.get()
        assert init.startswith(b"(init Imitators")
        server.send(b"(init l 1 play_on)\x00", addr)
        await until(lambda: im.stats.unum == 1)
        yield im, server
    finally:
        im.stop()
        await player
        server.close()


@contextlib.asynccontextmanager
async def running_pitch(
    cycles: int = 300, players: int | None = None, *, fast: bool = True, think_timeout: float = 0.05
) -> AsyncIterator[PitchServer]:
    """A pitch on a free port; `run()` it as a task. Closed on exit."""
    world = World(ServerParams(half_time=cycles / 20.0), expected_players=players)
    server = PitchServer(world, port=0, fast=fast, think_timeout=think_timeout)
    await server.start()
    try:
        yield server
    finally:
        server.stop()
        server.close()


ADMIN = "proxy-tests-admin"


class RetrievalProcess:
    """`understudy serve retrieval` as a real process on one port, which can be killed
    (SIGKILL) and started again on the same port and database."""

    def __init__(self, database_url: str) -> None:
        from services.processes import free_port

        self.database_url = database_url
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.proc: subprocess.Popen[str] | None = None
        self.token = ""

    def start(self, timeout: float = 60.0) -> None:
        self.proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "understudy.cli.main",
                "serve",
                "retrieval",
                "--port",
                str(self.port),
                "--database-url",
                self.database_url,
            ],
            cwd=ROOT,
            env={**os.environ, "UNDERSTUDY_ADMIN_TOKEN": ADMIN},
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        deadline = time.monotonic() + timeout
        while True:
            assert self.proc.poll() is None, f"the service exited with {self.proc.returncode}"
            try:
                if httpx.get(self.url + "/healthz", timeout=1).status_code == 200:
                    return
            except httpx.TransportError:
                pass
            assert time.monotonic() < deadline, "the retrieval service did not come up"
            time.sleep(0.05)  # polling for a condition, bounded by the deadline

    def kill(self) -> None:
        """SIGKILL: no orderly shutdown, as when the process dies."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait(10)

    def stop(self) -> None:
        if self.proc is not None:
            stop(self.proc)

    @property
    def headers(self) -> dict[str, str]:
        return {"Authorization": f"Bearer {self.token}"}

    def setup_team(self, team: str) -> None:
        admin = {"Authorization": f"Bearer {ADMIN}"}
        r = httpx.post(self.url + "/admin/teams", json={"name": team}, headers=admin)
        assert r.status_code == 201, r.text
        r = httpx.post(self.url + f"/admin/teams/{team}/tokens", json={}, headers=admin)
        assert r.status_code == 201, r.text
        self.token = r.json()["token"]

    def case_base(self, name: str, logs: list[Path], warm_see: str, team: str) -> None:
        """Create a case base from logs (uploaded in order) and build its index once."""
        r = httpx.post(self.url + "/case-bases", json={"name": name}, headers=self.headers)
        assert r.status_code == 201, r.text
        r = httpx.post(
            self.url + f"/case-bases/{name}/logs",
            headers=self.headers,
            files=[("files", (p.name, p.read_bytes())) for p in logs],
            timeout=60,
        )
        assert r.status_code == 200, r.text
        r = httpx.post(
            self.url + "/retrieve",
            headers=self.headers,
            timeout=60,
            json={"case_base": name, "see": warm_see, "team": team},
        )
        assert r.status_code == 200, r.text


@contextlib.contextmanager
def retrieval_service(tmp: Path) -> Iterator[RetrievalProcess]:
    from understudy.store.engine import migrate

    url = f"sqlite+aiosqlite:///{tmp}/retrieval.db"
    migrate(url)
    service = RetrievalProcess(url)
    service.start()
    try:
        yield service
    finally:
        service.stop()


WARM_SEE = "(see 0 ((b) 10 0) ((f c) 5 -3) ((g r) 40 10))"
PATTERN = "TeamA_{unum}"  # the case bases: one per uniform number, from the pitch match's TeamA
THINK_TIMEOUT = 5.0  # generous: in fast mode it only bounds a stall on a busy machine
SYNCH_BUDGET_MS = 2000.0


def play_settings(
    service: RetrievalProcess, port: int, tmp: Path, players: int, **extra: Any
) -> ProxySettings:
    """`proxy play` settings for the tests' imitators (team Imitators, case bases `PATTERN`) in
    a match on the pitch at `port`; `extra` adds or overrides settings."""
    return ProxySettings(
        **{
            "mode": "play",
            "server": f"127.0.0.1:{port}",
            "team": "Imitators",
            "players": players,
            "retrieval": service.url,
            "token": service.token,
            "case_base": PATTERN,
            "stats": tmp / "stats.json",
            "log_dir": tmp / "play",
            "report_every_s": 3600,
            "synch_budget_ms": SYNCH_BUDGET_MS,
            **extra,
        }
    )


async def match_against_krislets(
    pitch: PitchServer, settings: ProxySettings, players: int, join_timeout: float = 20.0
) -> tuple[dict[str, Any], dict[str, Any]]:
    """The imitators of `settings` join the pitch, `players` built-in Krislets join the other
    side, and the match is played to its end: (the pitch's summary, the proxy's result)."""
    from services.agent_proxy.app import run
    from tests.waiting import until
    from understudy.play.agents import make_agent
    from understudy.play.agents.runner import AgentRunner

    play = asyncio.ensure_future(run(settings, signals=False, say=lambda _: None))
    await until(lambda: len(pitch.clients) == settings.players, timeout=join_timeout)
    krislets = [
        AgentRunner(make_agent("krislet", seed=i), team="Krislets", port=pitch.port)
        for i in range(players)
    ]
    opponents = [asyncio.ensure_future(k.run()) for k in krislets]
    summary = await pitch.run(max_cycles=5000)  # a bound on a stall, not on the match
    result = await play
    await asyncio.gather(*opponents)
    return summary, result
