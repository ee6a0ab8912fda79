"""The record proxy under a UDP flood: can a real player still join, and what does the flood cost?

`understudy proxy record` (its own process, as in `bench proxy`) stands in front of the built-in
pitch (in this process, in fast mode, its cycles running on their own). Then, in turn:

- a hoarder sends `hoarder_datagrams` of `hoarder_bytes` from one port and never inits, and
  meanwhile `ports` fresh source ports send one junk datagram each (`burst` of each at a time);
- a real player sends its init (again each second, as a client that got no answer does) and,
  once answered, a command from its own port, after which the parameters must follow;
- a peer that never answers (a forged source stands for it) sends one 25-byte init, and what
  it gets back over `cycles` cycles of the pitch is counted: the reflection (the init reply, the
  parameters and its first sensing, within `PeerLimits.unverified_burst_bytes`).

The figures: whether the player got its init reply and how soon, the parameters after it spoke,
the reflection, what the proxy held for peers it does not know (its own accounting, at its
peak, and its RSS above its idle RSS), what `unidentified/` holds on disk, and the proxy's
counts of what its limits caught (`PeerCounts`) with the limits themselves (`PeerLimits`).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import socket
import tempfile
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any, cast

from services.agent_proxy.relay import PeerLimits
from services.processes import rss_bytes
from understudy.benchmarks.proxy import record_proxy, start_relay
from understudy.pitch.params import ServerParams
from understudy.pitch.server import PitchServer
from understudy.pitch.world import World

__all__ = ["run_udp_flood"]

Addr = tuple[str, int]
VICTIM_INIT = b"(init Victim (version 9))"  # 25 bytes


class _Inbox(asyncio.DatagramProtocol):
    """A client socket that keeps what it gets, and when."""

    def __init__(self) -> None:
        self.transport: asyncio.DatagramTransport | None = None
        self.got: list[tuple[bytes, Addr, float]] = []

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = cast(asyncio.DatagramTransport, transport)

    def datagram_received(self, data: bytes, addr: Addr) -> None:
        self.got.append((data, addr, time.monotonic()))

    def error_received(self, exc: Exception) -> None:
        pass

    def send(self, data: bytes, addr: Addr) -> None:
        assert self.transport is not None
        self.transport.sendto(data, addr)


async def _inbox() -> _Inbox:
    loop = asyncio.get_running_loop()
    _, proto = await loop.create_datagram_endpoint(_Inbox, local_addr=("127.0.0.1", 0))
    return proto


async def _until(condition: Any, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        await asyncio.sleep(0.005)
    return True


def _spray(target: Addr, peers: int, payload: bytes) -> None:
    """One datagram from each of `peers` source ports, all different (a closed socket's port
    may come again: they stay open until the last one has sent)."""
    with contextlib.ExitStack() as stack:
        for _ in range(peers):
            s = stack.enter_context(socket.socket(socket.AF_INET, socket.SOCK_DGRAM))
            s.bind(("127.0.0.1", 0))
            s.sendto(payload, target)


async def _flood(
    ports: int, hoarder_datagrams: int, hoarder_bytes: int, burst: int, cycles: int, timeout: float
) -> dict[str, Any]:
    world = World(ServerParams(half_time=100000.0))
    pitch = PitchServer(world, port=0, fast=True, think_timeout=0.02)
    await pitch.start()
    run = asyncio.ensure_future(pitch.run())
    clients: list[_Inbox] = []
    with tempfile.TemporaryDirectory(prefix="understudy-bench-flood-") as tmp:
        out, stats = Path(tmp) / "logs", Path(tmp) / "stats.json"
        proc, port = await start_relay(
            record_proxy(("127.0.0.1", pitch.port), str(out)),
            env={**os.environ, "UNDERSTUDY_PROXY_STATS": str(stats)},
        )
        target: Addr = ("127.0.0.1", port)
        try:
            idle_rss = rss_bytes(proc.pid)
            hoarder = await _inbox()
            clients.append(hoarder)
            for i in range(0, max(ports, hoarder_datagrams), burst):  # the hoarder came first
                for _ in range(min(burst, hoarder_datagrams - i)):
                    hoarder.send(b"x" * hoarder_bytes, target)
                _spray(target, min(burst, ports - i), b"(junk)\x00")
                await asyncio.sleep(0.005)  # a burst at a time: the kernel drops the rest
            flooded_rss = rss_bytes(proc.pid)

            player = await _inbox()
            clients.append(player)
            t0 = time.monotonic()
            tries = 0
            while not player.got and time.monotonic() - t0 < timeout:
                player.send(b"(init Real (version 19))\x00", target)
                tries += 1
                await _until(lambda: bool(player.got), 1.0)
            reply = player.got[0] if player.got else None
            params = False
            if reply is not None:
                player.send(b"(move -10 0)\x00", reply[1])
                params = await _until(
                    lambda: any(d.startswith(b"(server_param") for d, _, _ in player.got), timeout
                )

            victim = await _inbox()
            clients.append(victim)
            victim.send(VICTIM_INIT, target)
            answered = await _until(lambda: bool(victim.got), timeout)
            first = world.cycles
            await _until(lambda: world.cycles >= first + cycles, timeout)
            back = sum(len(d) for d, _, _ in victim.got)
            reflection = {
                "init_bytes": len(VICTIM_INIT),
                "answered": answered,
                "cycles": world.cycles - first,
                "datagrams_back": len(victim.got),
                "bytes_back": back,
                "factor": back / len(VICTIM_INIT),
            }
            end_rss = rss_bytes(proc.pid)
        finally:
            with contextlib.suppress(ProcessLookupError):
                proc.terminate()  # the proxy writes its stats on the way out
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(proc.wait(), 30)
            if proc.returncode is None:
                proc.kill()
            for c in clients:
                if c.transport is not None:
                    c.transport.close()
            pitch.stop()
            await run
            pitch.close()
        peers = json.loads(stats.read_text())["proxy"].get("peers") if stats.exists() else None
        logs = list((out / "unidentified").glob("*")) if (out / "unidentified").exists() else []
        disk = sum(p.stat().st_size for p in logs)
    rss = [r for r in (flooded_rss, end_rss) if r is not None]
    return {
        "ports": ports,
        "hoarder_datagrams": hoarder_datagrams,
        "hoarder_bytes": hoarder_bytes,
        "init_reply": reply is not None,
        "init_reply_s": None if reply is None else reply[2] - t0,
        "init_tries": tries,
        "params_after_speaking": params,
        "reflection": reflection,
        "proxy_held_bytes_peak": None if peers is None else peers["held_bytes_peak"],
        "proxy_rss_idle_bytes": idle_rss,
        "proxy_rss_delta_bytes": (None if idle_rss is None or not rss else max(rss) - idle_rss),
        "unidentified_files": len(logs),
        "unidentified_disk_bytes": disk,
        "counts": peers,
        "limits": asdict(PeerLimits()),
    }


def run_udp_flood(
    *,
    ports: int = 1000,
    hoarder_datagrams: int = 2000,
    hoarder_bytes: int = 1000,
    burst: int = 50,
    cycles: int = 20,
    timeout_s: float = 10.0,
) -> dict[str, Any]:
    """A flood of source ports and a hoarder against the record proxy, then a real player's init
    and a reflection probe: the figures (the module's text says which)."""
    return asyncio.run(_flood(ports, hoarder_datagrams, hoarder_bytes, burst, cycles, timeout_s))
