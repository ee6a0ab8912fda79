"""The record proxy: a transparent LogServer between player clients and rcssserver.

Each client address that sends anything gets a session with its own upstream socket, so the
server sees one client per player, as without the proxy. What a client sends to the proxy's
listen port goes to the server's port; when the server answers from a per-client port (its
reply to `init`), the proxy answers that client from a per-client port of its own, and what the
client sends there goes to the server's per-client port. Datagrams are forwarded byte for byte
(NUL padding kept) before anything else is done with them.

Each session's messages, both ways and in the order the proxy forwarded them, go to
`<Team>_<unum>.lsf`, named from the init exchange: until the server's `(init side unum mode)`
reply names the player the lines wait in memory. A session that never learns its identity
(a refused init, a stray datagram) is written to `unidentified/<host>_<port>.lsf` when it
closes, so nothing is lost. A session closes when its client has been silent for
`client_timeout` seconds (a client that disappeared) or soon after its `(bye)`.

Forwarding comes first, and the disk is another process's: each message goes, raw, to a
`LogPipe`, whose writer process cleans it and writes the files; the proxy hands a turn's worth
of lines (every datagram that arrived together: the server sends a cycle's messages to all
players at once) to the pipe in one write() once they were all forwarded. They are then in the
kernel before the proxy waits for the network again, so a crash of the proxy, SIGKILL included,
loses nothing it forwarded. Once a session knows who it is, a datagram costs a send, a
timestamp and a list append: nothing is decoded or parsed, except a client's datagram that
could be its `(bye)`, and every message when there is an observer.

An `Observer` sees every message after it was forwarded: the shadow mode is one.
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

from understudy.cases.logpipe import LogPipe
from understudy.protocol import Init, ProtocolError, clean, message_kind, parse_command
from understudy.protocol import parse_message as parse_server_message

__all__ = ["Observer", "RecordProxy", "Session"]

Addr = tuple[str, int]
_BYE_GRACE_S = 0.5


class Observer(Protocol):
    """Told of every message a session forwards, after it went out."""

    def client_message(self, session: Session, text: str, now: float) -> None: ...

    def server_message(self, session: Session, text: str, now: float) -> None: ...

    def session_closed(self, session: Session) -> None: ...


@dataclass(eq=False)
class Session:
    """One client: its sockets, where the server answers from, who it is and its log."""

    proxy: RecordProxy
    client: Addr
    server: Addr  # where the client's datagrams to the per-client port go
    upstream: asyncio.DatagramTransport | None = None
    downstream: asyncio.DatagramTransport | None = None
    team: str | None = None
    unum: int | None = None
    side: str | None = None
    log: int | None = None  # its id in the proxy's LogPipe, once it has a name
    log_path: Path | None = None
    waiting: list[tuple[bytes, bool]] = field(default_factory=list)  # before the sockets exist
    lines: list[bytes] = field(default_factory=list)  # until the log has a name
    last_client: float = field(default_factory=time.monotonic)
    bye_at: float | None = None
    closed: bool = False
    from_client_n: int = 0
    from_server_n: int = 0
    pending_unum: int | None = None  # from a (reconnect Team unum), confirmed by the reply
    identified: bool = False

    @property
    def name(self) -> str:
        return (
            f"{self.team}_{self.unum}"
            if self.unum is not None
            else f"{self.client[0]}_{self.client[1]}"
        )

    # -- the log ------------------------------------------------------------------------------

    def _log(self, data: bytes) -> None:
        logs = self.proxy.logs_pipe
        if logs is None:
            return
        if self.log is None:
            self.lines.append(data)
        else:
            logs.line(self.log, data)
            self.proxy._to_send()

    def _open_log(self, stem: str) -> None:
        logs = self.proxy.logs_pipe
        assert logs is not None
        self.log_path = self.proxy.log_path(stem)
        self.log = logs.open(self.log_path)
        for data in self.lines:
            logs.line(self.log, data)
        self.lines.clear()
        self.proxy._to_send()

    def _identified(self) -> None:
        self.identified = True
        if self.proxy.logs_pipe is None:
            self.lines.clear()
            return
        self._open_log(f"{self.team}_{self.unum}")

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        for t in (self.upstream, self.downstream):
            if t is not None:
                t.close()
        logs = self.proxy.logs_pipe
        if logs is None:
            return
        if self.log is None and any(clean(d) for d in self.lines):
            self._open_log(f"unidentified/{self.name}")
        if self.log is not None:
            logs.close_log(self.log)
            self.proxy._to_send()

    # -- traffic ------------------------------------------------------------------------------

    def from_client(self, data: bytes, to_main: bool) -> None:
        """A datagram from the client: to the server's port or to this player's port."""
        if self.upstream is None:
            self.waiting.append((data, to_main))
            return
        now = time.monotonic()
        self.last_client = now
        self.upstream.sendto(data, self.proxy.server if to_main else self.server)
        self.from_client_n += 1
        self._log(data)
        observer = self.proxy.observer
        if self.unum is None or observer is not None or b"bye" in data:
            text = clean(data)
            kind = message_kind(text)
            if kind in ("init", "reconnect") and self.unum is None:
                with contextlib.suppress(ProtocolError):
                    cmd = parse_command(text)
                    self.team = str(cmd.args[0])
                    if cmd.kind == "reconnect":
                        self.pending_unum = int(float(cmd.args[1]))
            elif kind == "bye":
                self.bye_at = now
            if observer is not None:
                observer.client_message(self, text, now)

    def from_server(self, data: bytes, addr: Addr) -> None:
        """A datagram from the server: to the client from the port that mirrors its origin."""
        main = addr == self.proxy.server
        if not main:
            self.server = addr
        out = self.proxy.listen if main else self.downstream
        if out is None:
            return
        out.sendto(data, self.client)
        self.from_server_n += 1
        self._log(data)
        observer = self.proxy.observer
        if self.identified and observer is None:
            return
        text = clean(data)
        if not self.identified:
            kind = message_kind(text)
            if kind == "init":
                with contextlib.suppress(ProtocolError):
                    msg = parse_server_message(text)
                    if isinstance(msg, Init):
                        self.unum, self.side = msg.unum, msg.side
            elif kind == "reconnect" and self.pending_unum is not None:
                self.unum = self.pending_unum
            if self.unum is not None and self.team is not None:
                self._identified()
        if observer is not None:
            observer.server_message(self, text, time.monotonic())


class _Listen(asyncio.DatagramProtocol):
    """The proxy's listen port: new clients arrive here."""

    def __init__(self, proxy: RecordProxy) -> None:
        self.proxy = proxy

    def datagram_received(self, data: bytes, addr: Addr) -> None:
        self.proxy._from_client(data, addr, to_main=True)

    def error_received(self, exc: Exception) -> None:
        pass  # a client gone away: ICMP errors say so, the sweep closes its session


class _Upstream(asyncio.DatagramProtocol):
    def __init__(self, session: Session) -> None:
        self.session = session

    def datagram_received(self, data: bytes, addr: Addr) -> None:
        try:
            self.session.from_server(data, addr)
        except Exception as e:  # one bad datagram must never stop the proxy
            self.session.proxy.internal_errors.append(f"{type(e).__name__}: {e}")

    def error_received(self, exc: Exception) -> None:
        pass  # the server not (yet) listening: the client retries, as it would directly


class _Downstream(asyncio.DatagramProtocol):
    def __init__(self, session: Session) -> None:
        self.session = session

    def datagram_received(self, data: bytes, addr: Addr) -> None:
        if addr == self.session.client:
            try:
                self.session.from_client(data, False)
            except Exception as e:  # one bad datagram must never stop the proxy
                self.session.proxy.internal_errors.append(f"{type(e).__name__}: {e}")

    def error_received(self, exc: Exception) -> None:
        pass


class RecordProxy:
    """Listen on `listen_addr`, relay to the server at `server`, log into `out` (or nowhere).

    `start()` binds and returns the listen port; `close()` closes every session and its log.
    """

    def __init__(
        self,
        server: Addr,
        *,
        listen: Addr = ("127.0.0.1", 6000),
        out: str | Path | None = None,
        observer: Observer | None = None,
        client_timeout: float = 30.0,
        max_sessions: int = 128,
    ) -> None:
        self.server = server
        self.listen_addr = listen
        self.out = Path(out) if out is not None else None
        self.observer = observer
        self.client_timeout = client_timeout
        self.max_sessions = max_sessions
        self.sessions: dict[Addr, Session] = {}
        self.finished: list[Session] = []
        self.refused = 0  # datagrams from new clients beyond max_sessions
        self.internal_errors: list[str] = []
        self.listen: asyncio.DatagramTransport | None = None
        self._sweeper: asyncio.Task[None] | None = None
        self._tasks: set[asyncio.Task[None]] = set()
        self._names: set[str] = set()
        self.logs_pipe: LogPipe | None = None  # from start(), when there is an `out`
        self._send_due = False
        self._loop: asyncio.AbstractEventLoop | None = None

    async def start(self) -> int:
        loop = asyncio.get_running_loop()
        self._loop = loop
        transport, _ = await loop.create_datagram_endpoint(
            lambda: _Listen(self), local_addr=self.listen_addr
        )
        self.listen = transport
        if self.out is not None:
            self.logs_pipe = LogPipe()
        port: int = transport.get_extra_info("sockname")[1]
        self.listen_addr = (self.listen_addr[0], port)
        self._sweeper = asyncio.create_task(self._sweep())
        return port

    def log_path(self, stem: str) -> Path:
        """A fresh file for a player's log; a second session of the same player gets `-2`."""
        assert self.out is not None
        name, n = stem, 1
        while name in self._names:
            n += 1
            name = f"{stem}-{n}"
        self._names.add(name)
        return self.out / f"{name}.lsf"

    def _to_send(self) -> None:
        """Lines were queued: to the pipe at the end of this turn, once everything that came
        together was forwarded (a callback scheduled now runs after this turn's datagrams)."""
        if not self._send_due and self._loop is not None:
            self._send_due = True
            self._loop.call_soon(self._send_logs)

    def _send_logs(self) -> None:
        self._send_due = False
        if self.logs_pipe is not None:
            self.logs_pipe.send()

    def _from_client(self, data: bytes, addr: Addr, *, to_main: bool) -> None:
        try:
            s = self.sessions.get(addr)
            if s is None:
                if len(self.sessions) >= self.max_sessions:
                    self.refused += 1
                    return
                s = Session(self, addr, self.server)
                self.sessions[addr] = s
                task = asyncio.ensure_future(self._open(s))
                self._tasks.add(task)
                task.add_done_callback(self._tasks.discard)
            s.from_client(data, to_main)
        except Exception as e:  # one bad datagram must never stop the proxy
            self.internal_errors.append(f"{type(e).__name__}: {e}")

    async def _open(self, s: Session) -> None:
        loop = asyncio.get_running_loop()
        host = self.listen_addr[0]
        up, _ = await loop.create_datagram_endpoint(
            lambda: _Upstream(s),
            local_addr=("127.0.0.1" if self.server[0] == "127.0.0.1" else "0.0.0.0", 0),
        )
        down, _ = await loop.create_datagram_endpoint(lambda: _Downstream(s), local_addr=(host, 0))
        s.upstream = up
        s.downstream = down
        if s.closed:
            s.upstream.close()
            s.downstream.close()
            return
        waiting, s.waiting = s.waiting, []
        for data, to_main in waiting:
            s.from_client(data, to_main)

    async def _sweep(self) -> None:
        period = max(0.05, min(1.0, self.client_timeout / 4))
        while True:
            await asyncio.sleep(period)
            now = time.monotonic()
            for addr, s in list(self.sessions.items()):
                if now - s.last_client > self.client_timeout or (
                    s.bye_at is not None and now - s.bye_at > _BYE_GRACE_S
                ):
                    self._close_session(addr, s)

    def _close_session(self, addr: Addr, s: Session) -> None:
        self.sessions.pop(addr, None)
        s.close()
        self.finished.append(s)
        if self.observer is not None:
            self.observer.session_closed(s)

    async def wait_idle(self) -> None:
        """Until every session has been opened (for tests and an orderly close)."""
        while self._tasks:
            await asyncio.gather(*self._tasks, return_exceptions=True)

    def close(self) -> None:
        if self._sweeper is not None:
            self._sweeper.cancel()
        for addr, s in list(self.sessions.items()):
            self._close_session(addr, s)
        if self.listen is not None:
            self.listen.close()
        if self.logs_pipe is not None:
            self.logs_pipe.close()
            if self.logs_pipe.error is not None:
                self.internal_errors.append(
                    f"{self.logs_pipe.error}; {self.logs_pipe.dropped} lines dropped after"
                )

    def logs(self) -> dict[tuple[str, int], str]:
        """Each identified player's log, by (side, unum) (the latest session of each)."""
        return {
            (s.side or "?", s.unum): str(s.log_path)
            for s in [*self.finished, *self.sessions.values()]
            if s.unum is not None and s.log_path is not None
        }

    def summary(self) -> dict[str, object]:
        every = [*self.finished, *self.sessions.values()]
        return {
            "sessions": [
                {
                    "player": s.name if s.unum is not None else None,
                    "client": f"{s.client[0]}:{s.client[1]}",
                    "log": str(s.log_path) if s.log_path else None,
                    "from_client": s.from_client_n,
                    "from_server": s.from_server_n,
                }
                for s in every
            ],
            "refused_datagrams": self.refused,
            "internal_errors": self.internal_errors[:10],
        }
