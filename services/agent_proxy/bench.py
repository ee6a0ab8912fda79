"""`understudy bench proxy`: the delay the record proxy adds, with a match's worth of clients.

A UDP echo peer plays the server's part of the protocol that matters to the proxy (it answers
`init` from a fresh per-client port, then echoes every datagram back). `clients` simulated
players each send a see-sized datagram every `period_ms` and time its echo: first straight to
the peer, then through `understudy proxy record` (its own process, writing its `.lsf` logs).
The proxy is crossed twice per round trip, so the delay it adds one way is half the difference.
"""

from __future__ import annotations

import asyncio
import contextlib
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, cast

import numpy as np

__all__ = ["run_bench"]

ROOT = Path(__file__).resolve().parents[2]
Addr = tuple[str, int]
PAYLOAD = ("(see 0 " + " ".join(f"((f t l {i}) 40.4 -{i % 90} 0 0)" for i in range(40)) + ")")


class _Peer(asyncio.DatagramProtocol):
    """The echo peer's main port: `init` gets a per-client port that echoes."""

    def __init__(self) -> None:
        self.transport: asyncio.DatagramTransport | None = None
        self.players: list[asyncio.DatagramTransport] = []
        self.next_unum = 0
        self.tasks: set[asyncio.Task[None]] = set()

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = cast(asyncio.DatagramTransport, transport)

    def datagram_received(self, data: bytes, addr: Addr) -> None:
        if data.startswith(b"(init"):
            task = asyncio.ensure_future(self._player(addr))
            self.tasks.add(task)
            task.add_done_callback(self.tasks.discard)

    async def _player(self, addr: Addr) -> None:
        loop = asyncio.get_running_loop()
        self.next_unum += 1
        t, echo = await loop.create_datagram_endpoint(_Echo, local_addr=("127.0.0.1", 0))
        echo.transport = t
        self.players.append(t)
        t.sendto(f"(init l {self.next_unum} before_kick_off)\x00".encode(), addr)

    def close(self) -> None:
        for t in self.players:
            t.close()
        if self.transport is not None:
            self.transport.close()


class _Echo(asyncio.DatagramProtocol):
    transport: asyncio.DatagramTransport | None = None

    def datagram_received(self, data: bytes, addr: Addr) -> None:
        if self.transport is not None:
            self.transport.sendto(data, addr)


class _Client(asyncio.DatagramProtocol):
    def __init__(self) -> None:
        self.transport: asyncio.DatagramTransport | None = None
        self.peer: Addr | None = None
        self.joined = asyncio.Event()
        self.sent: dict[int, float] = {}
        self.rtts: list[float] = []

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = cast(asyncio.DatagramTransport, transport)

    def datagram_received(self, data: bytes, addr: Addr) -> None:
        now = time.perf_counter()
        if data.startswith(b"(init"):
            self.peer = addr
            self.joined.set()
            return
        seq = int(data[data.rindex(b" ") + 1:].rstrip(b")\x00"))
        t = self.sent.pop(seq, None)
        if t is not None:
            self.rtts.append(now - t)


async def _phase(target: Addr, clients: int, seconds: float, period_s: float) -> list[float]:
    loop = asyncio.get_running_loop()
    cs: list[_Client] = []
    for i in range(clients):
        t, c = await loop.create_datagram_endpoint(_Client, local_addr=("127.0.0.1", 0))
        c.transport = t
        c.transport.sendto(f"(init Bench{i % 2} (version 9))\x00".encode(), target)
        cs.append(c)
    await asyncio.wait_for(asyncio.gather(*(c.joined.wait() for c in cs)), 10)

    async def play(i: int, c: _Client) -> None:
        assert c.transport is not None and c.peer is not None
        start = time.perf_counter() + i * period_s / clients  # spread over the period
        seq = 0
        while True:
            due = start + seq * period_s
            if due - start > seconds:
                return
            await asyncio.sleep(max(0.0, due - time.perf_counter()))
            c.sent[seq] = time.perf_counter()
            c.transport.sendto(f"{PAYLOAD[:-1]} {seq})\x00".encode(), c.peer)
            seq += 1

    await asyncio.gather(*(play(i, c) for i, c in enumerate(cs)))
    await asyncio.sleep(0.1)  # the last echoes
    for c in cs:
        assert c.transport is not None
        c.transport.close()
    return [r for c in cs for r in c.rtts]


def _figures(rtts: list[float]) -> dict[str, float | int]:
    a = np.asarray(rtts) * 1e3
    p50, p99 = np.percentile(a, [50, 99])
    return {"p50_ms": float(p50), "p99_ms": float(p99), "rounds": int(a.size)}


async def _run(clients: int, seconds: float, period_ms: float) -> dict[str, Any]:
    loop = asyncio.get_running_loop()
    t, peer = await loop.create_datagram_endpoint(_Peer, local_addr=("127.0.0.1", 0))
    peer_addr: Addr = t.get_extra_info("sockname")
    direct = await _phase(peer_addr, clients, seconds, period_ms / 1000)
    with tempfile.TemporaryDirectory(prefix="understudy-bench-proxy-") as out:
        proc = await asyncio.create_subprocess_exec(
            sys.executable, "-m", "understudy.cli.main", "proxy", "record", "--listen",
            "127.0.0.1:0", "--server", f"127.0.0.1:{peer_addr[1]}", "--out", out, cwd=ROOT,
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        assert proc.stderr is not None
        line = (await asyncio.wait_for(proc.stderr.readline(), 30)).decode()
        port = int(line.split("listening on ")[1].split(",")[0].rpartition(":")[2])
        try:
            proxied = await _phase(("127.0.0.1", port), clients, seconds, period_ms / 1000)
        finally:
            proc.terminate()
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(proc.wait(), 10)
        logs = len(list(Path(out).glob("*.lsf")))
    peer.close()
    d, p = _figures(direct), _figures(proxied)
    return {"clients": clients, "seconds": seconds, "period_ms": period_ms,
            "payload_bytes": len(PAYLOAD), "direct": d, "proxied": p, "logs_written": logs,
            "added_one_way_p50_ms": (p["p50_ms"] - d["p50_ms"]) / 2,
            "added_one_way_p99_ms": (p["p99_ms"] - d["p99_ms"]) / 2}


def run_bench(*, clients: int = 22, seconds: float = 10.0,
              period_ms: float = 20.0) -> dict[str, Any]:
    """Round-trip figures direct and through the record proxy, and the delay it adds."""
    return asyncio.run(_run(clients, seconds, period_ms))
