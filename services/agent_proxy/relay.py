"""The record proxy: a transparent LogServer between player clients and rcssserver.

Each client address that sends anything gets a session with its own upstream socket, so the
server sees one client per player, as without the proxy. What a client sends to the proxy's
listen port goes to the server's port; when the server answers from a per-client port (its
reply to `init`), the proxy answers that client from a per-client port of its own, and what the
client sends there goes to the server's per-client port. Datagrams are forwarded byte for byte
(NUL padding kept); once a player is named, before anything else is done with them.

Each session's messages, both ways and in the order the proxy forwarded them, go to
`<Team>_<unum>.lsf`, named from the init exchange: until the server's `(init side unum mode)`
reply names the player the lines wait in memory. A session that never learns its identity
(a refused init, a stray datagram) is written to `unidentified/<host>_<port>.lsf` when it
closes. A session closes when its client has been silent for `client_timeout` seconds (a client
that disappeared) or soon after its `(bye)`.

Peers are not all players, and UDP sources can be forged, so what a peer can cost is bounded
(`PeerLimits`, counted in `PeerCounts`):

- A peer is *unidentified* until it sends a valid `(init ...)` or `(reconnect ...)` (or the
  server answers it with one). At most `max_unidentified` of them are kept, the oldest evicted
  for a new one; they never take one of the `max_sessions` places. Each keeps at most
  `unidentified_bytes` of log in memory (what it sends is still forwarded: the server answers a
  stray datagram itself), and its `unidentified/` log is written only while that folder holds
  fewer than `unidentified_files` files and `unidentified_disk_bytes` bytes; else it is
  dropped, and counted.
- A session (it sent an init) is *unverified* until it sends a datagram to its per-client port,
  which only the proxy's answers name: a forged source never learns it. Until the server has
  answered, only the init goes to the server (a retry at most once a second). To an unverified
  peer the proxy sends at most one datagram per datagram it received from it, and at most
  `reflect_ratio` times its bytes (the reply to its init, or the server's answer to a stray
  datagram) — and, once the server has taken it as a player, `unverified_burst_bytes` in all
  besides: the parameters and the first sensing. Some clients speak from their port only once
  they have sensed (Pyrus2D, like agent2d, waits for its first sense_body and see, and quits
  after 3 s of silence), and rcssserver itself sends all that to any init's source. 32 KiB:
  rcssserver 19 sends a v19 client 20,354 bytes from its init reply to its first `see`
  (../shared/data/protocol-samples/v19_TeamA_4.txt: the parameters are 19.4 KB), the pitch
  18,047 to a v18 and 20,327 to a v19 one; the rest is room for a crowded first see and a few
  cycles more. What goes beyond waits, up to `session_bytes`, and goes as soon as the client
  speaks from its port, as every player does. So a forged init costs at most that burst, and
  only while the server takes it as a player (rcssserver has 22 places; one it refuses gets
  its small error under the ratio); the burst is at most `held_bytes / max_sessions`, so what
  every unverified session may be sent at once is bounded as what the proxy holds is. (What
  goes beyond the ratio to an unidentified peer is dropped.) When all
  `max_sessions` places are taken, an unverified session gives its place to a new init (one
  the server refused first, one still waiting for the server's answer last); a verified one
  never does, and a new init is refused only when every session is verified.
- What the proxy holds for peers not yet named or verified is at most `held_bytes` in all
  (unidentified peers are evicted first to make room).

Forwarding comes first, and the disk is another process's: each message goes, raw, to a
`LogPipe`, whose writer process cleans it and writes the files; the proxy hands a turn's worth
of lines (every datagram that arrived together: the server sends a cycle's messages to all
players at once) to the pipe in one write() once they were all forwarded. They are then in the
kernel before the proxy waits for the network again, so a crash of the proxy, SIGKILL included,
loses nothing it forwarded. Once a session knows who it is and was verified, a datagram costs a
send, a timestamp and a list append: nothing is decoded or parsed, except a client's datagram
that could be its `(bye)`, and every message when there is an observer.

An `Observer` sees every message after it was forwarded: the shadow mode is one.
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections import deque
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Protocol

from understudy.cases.logpipe import LogPipe
from understudy.protocol import Init, ProtocolError, clean, message_kind, parse_command
from understudy.protocol import parse_message as parse_server_message

__all__ = ["Observer", "PeerCounts", "PeerLimits", "RecordProxy", "Session"]

Addr = tuple[str, int]
_BYE_GRACE_S = 0.5
_INIT_RETRY_S = 1.0  # before the server answers, an init is forwarded again at most this often
_FINISHED_KEPT = 1000  # closed sessions kept for the summary, the latest


@dataclass(frozen=True)
class PeerLimits:
    """What peers that are not (yet) players may cost the proxy (see the module's text)."""

    max_sessions: int = 128  # peers that sent a valid init or reconnect
    max_unidentified: int = 64  # peers that have not; the oldest is evicted for a new one
    unidentified_bytes: int = 4 * 1024  # an unidentified peer's log, kept in memory
    session_bytes: int = 64 * 1024  # a session's, until it is named and verified
    held_bytes: int = 16 * 1024 * 1024  # all of those together
    unidentified_disk_bytes: int = 16 * 1024 * 1024  # unidentified/ on disk
    unidentified_files: int = 1000
    reflect_ratio: float = 4.0  # to an unverified peer: bytes sent per byte received
    # to an unverified session the server took: the parameters and first sensing (20.4 KB)
    unverified_burst_bytes: int = 32 * 1024

    def __post_init__(self) -> None:
        for f in fields(self):
            least = 1 if f.name in ("max_sessions", "max_unidentified") else 0
            if getattr(self, f.name) < least:
                raise ValueError(f"PeerLimits.{f.name} must be at least {least}")
        if self.unverified_burst_bytes * self.max_sessions > self.held_bytes:
            raise ValueError(
                "PeerLimits.unverified_burst_bytes must be at most held_bytes / max_sessions"
            )


@dataclass
class PeerCounts:
    """What the limits caught, and what the proxy holds now: its own accounting."""

    held_bytes: int = 0  # in memory for peers not yet named or verified
    held_bytes_peak: int = 0
    peers_seen: int = 0  # every source address, whether it went on to init or not
    unidentified_evicted: int = 0
    unverified_evicted: int = 0
    refused_datagrams: int = 0  # a new session's init while every session is verified
    dropped_before_answer: int = 0  # a session's datagrams before the server answered its init
    dropped_waiting: int = 0  # before a peer's sockets were open, beyond its cap
    withheld_datagrams: int = 0  # from the server to an unverified session, held back
    dropped_withheld: int = 0  # ... beyond its cap, or to an unidentified peer: never sent
    unlogged_datagrams: int = 0  # forwarded, but beyond an unnamed log's cap
    unidentified_logs: int = 0  # written to unidentified/ by this proxy
    unidentified_log_bytes: int = 0
    unidentified_logs_dropped: int = 0  # not written: unidentified/ was full

    def to_json(self) -> dict[str, int]:
        return asdict(self)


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
    withheld: deque[tuple[bytes, bool]] = field(default_factory=deque)  # until verified
    last_client: float = field(default_factory=time.monotonic)
    bye_at: float | None = None
    closed: bool = False
    from_client_n: int = 0
    from_server_n: int = 0
    pending_unum: int | None = None  # from a (reconnect Team unum), confirmed by the reply
    identified: bool = False
    claimed: bool = False  # it sent a valid init or reconnect: it holds a session's place
    verified: bool = False  # it sent to its per-client port: it gets what is sent to it
    answered: bool = False  # the server has sent it something
    kept: int = 0  # bytes held for it in lines, waiting and withheld
    got_n: int = 0  # datagrams and bytes received from it while unverified
    got_bytes: int = 0
    sent_n: int = 0  # ... and sent to it
    sent_bytes: int = 0
    last_init: float = float("-inf")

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
            if self.proxy._keep(self, len(data)):
                self.lines.append(data)
            else:
                self.proxy.counts.unlogged_datagrams += 1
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
        self.proxy._free(self, sum(len(d) for d in self.lines))
        self.lines.clear()
        self.proxy._to_send()

    def _identified(self) -> None:
        self.identified = True
        if self.proxy.logs_pipe is None:
            return
        self._open_log(f"{self.team}_{self.unum}")
        assert self.log_path is not None and self.unum is not None
        self.proxy._player_logs[(self.side or "?", self.unum)] = str(self.log_path)

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        for t in (self.upstream, self.downstream):
            if t is not None:
                t.close()
        proxy = self.proxy
        logs = proxy.logs_pipe
        if logs is not None:
            if (
                self.log is None
                and any(clean(d) for d in self.lines)
                and proxy._room_on_disk(sum(len(d) + 1 for d in self.lines))
            ):
                self._open_log(f"unidentified/{self.name}")
            if self.log is not None:
                logs.close_log(self.log)
                proxy._to_send()
        proxy._free(self, self.kept)
        self.lines.clear()
        self.waiting.clear()
        self.withheld.clear()

    # -- traffic ------------------------------------------------------------------------------

    def from_client(self, data: bytes, to_main: bool) -> None:
        """A datagram from the client: to the server's port or to this player's port."""
        now = time.monotonic()
        self.last_client = now
        if not self.verified:
            if to_main:
                self.got_n += 1
                self.got_bytes += len(data)
            else:
                self.verified = True  # it learnt that port from an answer: it gets them
        if self.unum is None and not self._passes(data, now):
            return
        if self.upstream is None:
            if self.proxy._keep(self, len(data)):
                self.waiting.append((data, to_main))
            else:
                self.proxy.counts.dropped_waiting += 1
            return
        self._send_up(data, to_main, now)
        if self.withheld:
            self._release()

    def _passes(self, data: bytes, now: float) -> bool:
        """Before the player is named: may this datagram go to the server? (It claims a
        session's place if it is a valid init or reconnect.)"""
        text = clean(data)
        counts = self.proxy.counts
        if message_kind(text) in ("init", "reconnect"):
            try:
                cmd = parse_command(text)
            except ProtocolError:
                cmd = None
            if cmd is not None:
                if not self.proxy._claim(self):
                    return False
                self.team = str(cmd.args[0])
                if cmd.kind == "reconnect":
                    self.pending_unum = int(float(cmd.args[1]))
                if not self.answered:
                    if now - self.last_init < _INIT_RETRY_S:
                        counts.dropped_before_answer += 1
                        return False
                    self.last_init = now
                return True
        if self.claimed and not self.answered:
            counts.dropped_before_answer += 1
            return False
        return True

    def _send_up(self, data: bytes, to_main: bool, now: float) -> None:
        assert self.upstream is not None
        self.upstream.sendto(data, self.proxy.server if to_main else self.server)
        self.from_client_n += 1
        self._log(data)
        observer = self.proxy.observer
        if observer is not None or b"bye" in data:
            text = clean(data)
            if message_kind(text) == "bye":
                self.bye_at = now
            if observer is not None:
                observer.client_message(self, text, now)

    def from_server(self, data: bytes, addr: Addr) -> None:
        """A datagram from the server: to the client from the port that mirrors its origin."""
        main = addr == self.proxy.server
        if not main:
            self.server = addr
        self.answered = True
        if self.unum is None:
            self._learn(data)
        if self.verified or (not self.withheld and self._may_send(len(data))):
            self._send_down(data, main)
        elif self.claimed and self.proxy._keep(self, len(data)):  # it may yet speak from its port
            self.withheld.append((data, main))
            self.proxy.counts.withheld_datagrams += 1
        else:
            self.proxy.counts.dropped_withheld += 1

    def _learn(self, data: bytes) -> None:
        """Who the player is, from the server's answer to its init or reconnect."""
        text = clean(data)
        kind = message_kind(text)
        if kind == "init":
            with contextlib.suppress(ProtocolError):
                msg = parse_server_message(text)
                if isinstance(msg, Init):
                    self.unum, self.side = msg.unum, msg.side
        elif kind == "reconnect" and self.pending_unum is not None:
            self.unum = self.pending_unum
        if self.unum is not None:
            self.proxy._claim(self, force=True)  # the server took it, whatever the proxy read
            if self.team is not None:
                self._identified()

    def _may_send(self, n: int) -> bool:
        """To a peer not yet verified: one datagram per datagram, `reflect_ratio` per byte;
        or, once the server took it as a player, within `unverified_burst_bytes`."""
        limits = self.proxy.limits
        if self.unum is not None and self.sent_bytes + n <= limits.unverified_burst_bytes:
            return True
        return (
            self.sent_n < self.got_n
            and self.sent_bytes + n <= limits.reflect_ratio * self.got_bytes
        )

    def _release(self) -> None:
        while self.withheld and (self.verified or self._may_send(len(self.withheld[0][0]))):
            data, main = self.withheld.popleft()
            self.proxy._free(self, len(data))
            self._send_down(data, main)

    def _send_down(self, data: bytes, main: bool) -> None:
        out = self.proxy.listen if main else self.downstream
        if out is None:
            return
        out.sendto(data, self.client)
        self.from_server_n += 1
        if not self.verified:
            self.sent_n += 1
            self.sent_bytes += len(data)
        self._log(data)
        observer = self.proxy.observer
        if observer is not None:
            observer.server_message(self, clean(data), time.monotonic())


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
    """Listen on `listen_addr`, relay to the server at `server`, log into `out` (or nowhere),
    within `limits`.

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
        limits: PeerLimits | None = None,
    ) -> None:
        self.server = server
        self.listen_addr = listen
        self.out = Path(out) if out is not None else None
        self.observer = observer
        self.client_timeout = client_timeout
        self.limits = limits or PeerLimits()
        self.counts = PeerCounts()
        self.sessions: dict[Addr, Session] = {}  # every peer, in the order they came
        self._unidentified: dict[Addr, Session] = {}  # those not claimed, oldest first
        self.finished: deque[Session] = deque(maxlen=_FINISHED_KEPT)
        self.internal_errors: list[str] = []
        self.listen: asyncio.DatagramTransport | None = None
        self._sweeper: asyncio.Task[None] | None = None
        self._tasks: set[asyncio.Task[None]] = set()
        self._names: set[str] = set()
        self._player_logs: dict[tuple[str, int], str] = {}
        self._disk_files = 0  # what unidentified/ holds, counted at start and as it grows
        self._disk_bytes = 0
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
            for p in (self.out / "unidentified").glob("*"):
                with contextlib.suppress(OSError):
                    self._disk_bytes += p.stat().st_size
                    self._disk_files += 1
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

    # -- what peers may cost ------------------------------------------------------------------

    def _keep(self, s: Session, n: int) -> bool:
        """Room for `n` more bytes held for `s`, within its cap and the proxy's (unidentified
        peers are evicted, oldest first, to make room); False where there is none."""
        cap = self.limits.session_bytes if s.claimed else self.limits.unidentified_bytes
        if s.kept + n > cap:
            return False
        c = self.counts
        while c.held_bytes + n > self.limits.held_bytes:
            oldest = next((u for u in self._unidentified.values() if u is not s), None)
            if oldest is None:
                return False
            self._evict(oldest)
        s.kept += n
        c.held_bytes += n
        c.held_bytes_peak = max(c.held_bytes_peak, c.held_bytes)
        return True

    def _free(self, s: Session, n: int) -> None:
        s.kept -= n
        self.counts.held_bytes -= n

    def _evict(self, s: Session) -> None:
        if s.claimed:
            self.counts.unverified_evicted += 1
        else:
            self.counts.unidentified_evicted += 1
        self._close_session(s.client, s)

    def _claim(self, s: Session, *, force: bool = False) -> bool:
        """A session's place for a peer that sent a valid init: when every place is taken, an
        unverified session gives up its own (`_victim`); False (refused) when all are verified."""
        if s.claimed:
            return True
        if not force and len(self.sessions) - len(self._unidentified) >= self.limits.max_sessions:
            victim = self._victim()
            if victim is None:
                self.counts.refused_datagrams += 1
                return False
            self._evict(victim)
        s.claimed = True
        self._unidentified.pop(s.client, None)
        return True

    def _victim(self) -> Session | None:
        """The session that gives way to a new init: one whose init the server refused, else
        one the server took that never spoke from its own port, else one still waiting for
        the server's answer (a player's own init in flight is the last to go); the oldest of
        its kind. None when every session is verified."""
        best, best_rank = None, 3
        for v in self.sessions.values():
            if v.claimed and not v.verified:
                rank = (0 if v.unum is None else 1) if v.answered else 2
                if rank < best_rank:
                    best, best_rank = v, rank
                    if rank == 0:
                        break
        return best

    def _room_on_disk(self, size: int) -> bool:
        """Whether unidentified/ may take one more log of `size` bytes (counted if so)."""
        c, lim = self.counts, self.limits
        if (
            self._disk_files >= lim.unidentified_files
            or self._disk_bytes + size > lim.unidentified_disk_bytes
        ):
            c.unidentified_logs_dropped += 1
            return False
        self._disk_files += 1
        self._disk_bytes += size
        c.unidentified_logs += 1
        c.unidentified_log_bytes += size
        return True

    # -- traffic ------------------------------------------------------------------------------

    def _from_client(self, data: bytes, addr: Addr, *, to_main: bool) -> None:
        try:
            s = self.sessions.get(addr)
            if s is None:
                while len(self._unidentified) >= self.limits.max_unidentified:
                    self._evict(next(iter(self._unidentified.values())))
                s = Session(self, addr, self.server)
                self.sessions[addr] = s
                self._unidentified[addr] = s
                self.counts.peers_seen += 1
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
        now = time.monotonic()
        for data, to_main in waiting:
            self._free(s, len(data))
            s._send_up(data, to_main, now)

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
        self._unidentified.pop(addr, None)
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
        return dict(self._player_logs)

    def summary(self) -> dict[str, object]:
        """The sessions (peers that sent an init; the others are counted in `peers`), the
        refused datagrams, what the limits caught and the internal errors."""
        every = [s for s in (*self.finished, *self.sessions.values()) if s.claimed]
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
            "refused_datagrams": self.counts.refused_datagrams,
            "peers": self.counts.to_json(),
            "internal_errors": self.internal_errors[:10],
        }
