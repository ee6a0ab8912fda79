"""Real UDP on 127.0.0.1: the practice pitch in-process, raw clients, and a retrieval process."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator
from typing import cast

from understudy.pitch.params import ServerParams
from understudy.pitch.server import PitchServer
from understudy.pitch.world import World

Addr = tuple[str, int]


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
async def running_pitch(cycles: int = 300, players: int | None = None, *, fast: bool = True,
                        think_timeout: float = 0.05) -> AsyncIterator[PitchServer]:
    """A pitch on a free port; `run()` it as a task. Closed on exit."""
    world = World(ServerParams(half_time=cycles / 20.0), expected_players=players)
    server = PitchServer(world, port=0, fast=fast, think_timeout=think_timeout)
    await server.start()
    try:
        yield server
    finally:
        server.stop()
        server.close()
