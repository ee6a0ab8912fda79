"""The keep-alive client and httpx transport, against a small HTTP server on a free port that
answers as told: Content-Length, chunked, Connection: close, garbage, or nothing."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

import httpx
import pytest

from services.keepalive import KeepAlive, KeepAliveTransport

Answer = bytes | tuple[bytes, str]  # (answer, "close"): close the connection after it


@asynccontextmanager
async def server(answers: list[Answer]) -> AsyncIterator[tuple[str, list[bytes]]]:
    """Serves `answers` in turn, one per request, on connections it keeps open (an empty
    answer: close the connection instead; a ("...", "close") one: close after it); yields the
    base URL and the requests' heads."""
    heads: list[bytes] = []

    async def handle(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            while answers:
                head = await reader.readuntil(b"\r\n\r\n")
                heads.append(head)
                length = [
                    int(line.split(b":")[1])
                    for line in head.split(b"\r\n")
                    if line.lower().startswith(b"content-length:")
                ]
                await reader.readexactly(length[0] if length else 0)
                answer = answers.pop(0)
                data, then = answer if isinstance(answer, tuple) else (answer, "")
                if not data:
                    break
                writer.write(data)
                await writer.drain()
                if then == "close":
                    break
        except (asyncio.IncompleteReadError, ConnectionError):
            pass
        finally:
            writer.close()

    srv = await asyncio.start_server(handle, "127.0.0.1", 0)
    port = srv.sockets[0].getsockname()[1]
    try:
        yield f"http://127.0.0.1:{port}", heads
    finally:
        srv.close()
        await srv.wait_closed()


def ok(body: bytes, extra: bytes = b"") -> bytes:
    return b"HTTP/1.1 200 OK\r\nContent-Length: %d\r\n%s\r\n%s" % (len(body), extra, body)


async def test_one_connection_carries_many_requests() -> None:
    async with server([ok(b'{"a": 1}'), ok(b"{}"), ok(b"[]")]) as (url, heads):
        c = KeepAlive.to(url, {"Authorization": "Bearer t"})
        assert await c.post("/x", b'{"q": 1}') == (200, b'{"a": 1}')
        assert await c.post("/y", b"{}") == (200, b"{}")
        assert await c.post("/z", b"") == (200, b"[]")
        await c.close()
    assert len(heads) == 3
    assert heads[0].startswith(b"POST /x HTTP/1.1\r\n") and b"Authorization: Bearer t" in heads[0]


async def test_httpx_on_the_transport_reuses_connections_and_reads_chunked_answers() -> None:
    chunked = (
        b"HTTP/1.1 201 Created\r\nTransfer-Encoding: chunked\r\n\r\n"
        b"3\r\nabc\r\n2\r\nde\r\n0\r\n\r\n"
    )
    async with server(
        [
            ok(b'{"n": 1}', b"Content-Type: application/json\r\n"),
            chunked,
            ok(b"bye", b"Connection: close\r\n"),
        ]
    ) as (url, heads):
        transport = KeepAliveTransport()
        async with httpx.AsyncClient(base_url=url, transport=transport) as http:
            r = await http.post("/retrieve", json={"see": "(see 0)"})
            assert r.status_code == 200 and r.json() == {"n": 1}
            r = await http.get("/health")
            assert r.status_code == 201 and r.content == b"abcde"
            r = await http.get("/last")
            assert r.text == "bye"
            assert not any(transport._idle.values())  # the server said close: not kept
    assert heads[1].startswith(b"GET /health HTTP/1.1\r\n")
    assert b"content-length" not in heads[1].lower()  # a GET without a body sends none


@pytest.mark.parametrize(
    "answer",
    [
        b"",
        b"garbage\r\n\r\n",
        b"HTTP/1.1 200 OK\r\n\r\n",
        (b"HTTP/1.1 200 OK\r\nContent-Length: 10\r\n\r\nshort", "close"),
    ],
    ids=["closed", "garbage", "no-length", "cut"],
)
async def test_a_failed_exchange_is_a_read_error_and_the_connection_is_dropped(
    answer: Answer,
) -> None:
    async with server([answer, ok(b"fine")]) as (url, _):
        transport = KeepAliveTransport()
        async with httpx.AsyncClient(base_url=url, transport=transport) as http:
            with pytest.raises(httpx.ReadError):
                await http.get("/")
            assert not any(transport._idle.values())
            if answer:  # the server still answers on a new connection
                assert (await http.get("/")).text == "fine"


async def test_nothing_listening_is_a_connect_error() -> None:
    async with server([]) as (url, _):
        pass  # closed: the port is free again
    async with httpx.AsyncClient(base_url=url, transport=KeepAliveTransport()) as http:
        with pytest.raises(httpx.ConnectError):
            await http.get("/")


async def test_a_request_cancelled_half_way_closes_its_connection() -> None:
    async with server([]) as (url, _):
        pass
    hung: list[asyncio.StreamWriter] = []

    async def silent(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        hung.append(writer)  # reads nothing, answers nothing

    srv = await asyncio.start_server(silent, "127.0.0.1", 0)
    url = f"http://127.0.0.1:{srv.sockets[0].getsockname()[1]}"
    transport = KeepAliveTransport()
    async with httpx.AsyncClient(base_url=url, transport=transport) as http:
        with pytest.raises(TimeoutError):
            async with asyncio.timeout(0.2):
                await http.get("/")
        assert not any(transport._idle.values())
    srv.close()
    for w in hung:
        w.close()
    await srv.wait_closed()


async def test_connections_beyond_the_pool_are_closed_not_dropped() -> None:
    async with server([ok(b"x")] * 6) as (url, _):
        transport = KeepAliveTransport(max_idle=2)
        async with httpx.AsyncClient(base_url=url, transport=transport) as http:
            # six at once: six connections, of which the pool keeps two and closes the rest
            # (a dropped one would warn ResourceWarning, an error under the test settings)
            answers = await asyncio.gather(*(http.get("/") for _ in range(6)))
            assert [a.text for a in answers] == ["x"] * 6
            assert sum(len(p) for p in transport._idle.values()) == 2
