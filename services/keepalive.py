"""HTTP/1.1 keep-alive on asyncio streams: one connection (`KeepAlive`), and an httpx transport
over a pool of them (`KeepAliveTransport`) for clients on a hot path.

Measured here, a request from an `httpx.AsyncClient` on its default transport (httpcore, h11,
anyio) cost ~2.1 ms of client CPU against ~0.15 ms on a bare stream; httpx's own client layer
(`MockTransport`) ~0.14 ms. An imitator process answering five players' sees, which arrive at the
same moment of the cycle, paid that five times in a row. The transport keeps httpx's interface
(timeouts, errors, `Response`) and speaks the subset of HTTP/1.1 the services use: requests with
a body of known length; answers framed by Content-Length or chunked; `Connection: close` obeyed.
"""

from __future__ import annotations

import asyncio
import contextlib

import httpx

__all__ = ["KeepAlive", "KeepAliveTransport"]

Headers = list[tuple[bytes, bytes]]
_MAX_HEAD = 64 * 1024


class KeepAlive:
    """One keep-alive connection to host:port, opened on first use and after any failure."""

    def __init__(self, host: str, port: int, headers: dict[str, str] | None = None) -> None:
        self.host = host
        self.port = port
        base = {"Host": f"{host}:{port}", "Content-Type": "application/json", **(headers or {})}
        self._head = "".join(f"{k}: {v}\r\n" for k, v in base.items()).encode()
        self._reader: asyncio.StreamReader | None = None
        self._writer: asyncio.StreamWriter | None = None

    @classmethod
    def to(cls, url: str, headers: dict[str, str] | None = None) -> KeepAlive:
        """A connection to the host and port of `url`."""
        parts = httpx.URL(url)
        return cls(parts.host, parts.port or 80, headers)

    @property
    def is_open(self) -> bool:
        return self._writer is not None and not self._writer.is_closing()

    async def connect(self) -> None:
        """Open the connection if it is not open (OSError when it cannot be)."""
        if not self.is_open:
            self._reader, self._writer = await asyncio.open_connection(self.host, self.port)

    async def post(self, path: str, body: bytes) -> tuple[int, bytes]:
        """POST a JSON body with the connection's headers: (status, body); raises OSError (and
        closes) when the exchange fails."""
        await self.connect()
        head = b"POST %s HTTP/1.1\r\n%sContent-Length: %d\r\n\r\n" % (
            path.encode(),
            self._head,
            len(body),
        )
        status, _, data = await self._exchange(head + body)
        return status, data

    async def request(
        self, method: str, target: bytes, headers: Headers, body: bytes
    ) -> tuple[int, Headers, bytes]:
        """Any request with the given headers (Host included): (status, headers, body); raises
        OSError (and closes) when the exchange fails."""
        await self.connect()
        lines = [b"%s %s HTTP/1.1\r\n" % (method.encode(), target)]
        lines += [
            b"%s: %s\r\n" % (k, v)
            for k, v in headers
            if k.lower() not in (b"content-length", b"transfer-encoding")
        ]
        if body or method not in ("GET", "HEAD", "DELETE"):
            lines.append(b"Content-Length: %d\r\n" % len(body))
        return await self._exchange(b"".join(lines) + b"\r\n" + body)

    async def _exchange(self, message: bytes) -> tuple[int, Headers, bytes]:
        assert self._reader is not None and self._writer is not None
        done = False
        try:
            self._writer.write(message)
            head = await self._reader.readuntil(b"\r\n\r\n")
            if len(head) > _MAX_HEAD:
                raise ValueError("the answer's head is too long")
            lines = head[:-4].split(b"\r\n")
            status = int(lines[0].split(b" ", 2)[1])
            headers = [
                (k.strip(), v.strip()) for k, _, v in (line.partition(b":") for line in lines[1:])
            ]
            fields = {k.lower(): v.lower() for k, v in headers}
            if b"content-length" in fields:
                data = await self._reader.readexactly(int(fields[b"content-length"]))
            elif fields.get(b"transfer-encoding") == b"chunked":
                data = await self._chunked()
            elif status in (204, 304) or 100 <= status < 200:
                data = b""
            else:
                raise ValueError(f"an answer with no length: {lines[0]!r}")
            done = fields.get(b"connection") != b"close"
            return status, headers, data
        except (
            ValueError,
            IndexError,
            asyncio.IncompleteReadError,
            asyncio.LimitOverrunError,
        ) as e:
            raise OSError(f"a malformed or cut answer: {e}") from e
        finally:
            if not done:  # failed, cancelled half-way, or closed by the server: never reused
                await self.close()

    async def _chunked(self) -> bytes:
        assert self._reader is not None
        parts: list[bytes] = []
        while True:
            size = int((await self._reader.readuntil(b"\r\n")).split(b";")[0], 16)
            if size == 0:
                await self._reader.readuntil(b"\r\n")  # no trailers are sent to us
                return b"".join(parts)
            parts.append(await self._reader.readexactly(size))
            await self._reader.readexactly(2)

    async def close(self) -> None:
        writer, self._reader, self._writer = self._writer, None, None
        if writer is not None:
            writer.close()
            with contextlib.suppress(OSError, RuntimeError):
                await writer.wait_closed()


class KeepAliveTransport(httpx.AsyncBaseTransport):
    """An httpx transport on `KeepAlive` connections (plain http), idle ones reused.

    Errors come as httpx's: `ConnectError` when no connection opens, `ReadError` when an
    exchange fails (the connection is dropped), `ConnectTimeout` past the request's connect
    timeout; a request's overall deadline is the caller's (`asyncio.timeout`), and a request
    cancelled half-way closes its connection."""

    def __init__(self, max_idle: int = 32) -> None:
        self.max_idle = max_idle
        self._idle: dict[tuple[str, int], list[KeepAlive]] = {}

    async def handle_async_request(self, request: httpx.Request) -> httpx.Response:
        url = request.url
        if url.scheme != "http":
            raise httpx.UnsupportedProtocol(f"only http, not {url.scheme!r}", request=request)
        key = (url.host, url.port or 80)
        pool = self._idle.setdefault(key, [])
        conn = pool.pop() if pool else KeepAlive(*key)
        timeouts = request.extensions.get("timeout", {})
        try:
            async with asyncio.timeout(timeouts.get("connect")):
                await conn.connect()
        except TimeoutError:
            raise httpx.ConnectTimeout("connecting timed out", request=request) from None
        except OSError as e:
            raise httpx.ConnectError(str(e), request=request) from None
        body = await request.aread()
        try:
            status, headers, data = await conn.request(
                request.method, url.raw_path, request.headers.raw, body
            )
        except OSError as e:
            raise httpx.ReadError(str(e), request=request) from None
        if conn.is_open and len(pool) < self.max_idle:
            pool.append(conn)
        else:  # more connections than the pool keeps (as many as requests were in flight)
            await conn.close()
        # the raw body: httpx decodes it as the headers say, as for its own transports
        return httpx.Response(
            status, headers=headers, stream=httpx.ByteStream(data), request=request
        )

    async def aclose(self) -> None:
        for pool in self._idle.values():
            for conn in pool:
                await conn.close()
        self._idle.clear()
