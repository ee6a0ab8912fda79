"""`understudy bench proxy`: the delay the record proxy adds, with a match's worth of clients.

A UDP echo peer plays the server's part of the protocol that matters to the proxy (it answers
`init` from a fresh per-client port, then echoes every datagram back); like rcssserver it is a
process of its own. `clients` simulated players each send a see-sized datagram every
`period_ms` and time its echo, straight to the peer and through `understudy proxy record` (its
own process, writing its `.lsf` logs). The plain reference is a bare relay (`serve_bare_relay`:
a selectors loop that forwards and mirrors the ports, nothing else) in the same run: what one
more process on the path costs on this machine, which no proxy can save.

Each player's datagram goes out the same instant straight and through a relay (the relays take
turns in short blocks: A B, B A, ...). The delay a relay adds one way is, per datagram, its
round trip minus the direct one of the same instant, halved: whatever else stalls the machine
(another process, the echo peer, the load generator) falls on both and cancels; what stalls the
relay does not. (`p99_difference_ms` is the cruder half difference of the two p99s.)

A round trip ends when the kernel queued the echo on the client's socket (`SO_TIMESTAMPNS`),
not when the load generator got round to reading it: 22 clients in one Python process would
otherwise time their own scheduling. (Where the kernel gives no timestamp, the read time is
used and `clock` says `user`.) `cpu_pressure` is the share of each phase's time in which some
runnable task on the machine waited for a CPU (Linux PSI): a figure taken on a busy machine
says so.
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import socket
import struct
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, cast

import numpy as np

from services.processes import cpu_seconds

__all__ = [
    "bare_relay",
    "record_proxy",
    "run_bench",
    "serve_bare_relay",
    "serve_echo",
    "start_relay",
]

ROOT = Path(__file__).resolve().parents[2]
Addr = tuple[str, int]
PAYLOAD = "(see 0 " + " ".join(f"((f t l {i}) 40.4 -{i % 90} 0 0)" for i in range(40)) + ")"
_SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)  # Linux's value; Python lacks the name
_PSI = Path("/proc/pressure/cpu")
_BLOCK_S = 0.5


def _now_ns() -> int:
    return time.clock_gettime_ns(time.CLOCK_REALTIME)  # the clock of the kernel's timestamps


# -- the echo peer (its own process) -----------------------------------------------------------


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


class _Echo(asyncio.DatagramProtocol):
    transport: asyncio.DatagramTransport | None = None

    def datagram_received(self, data: bytes, addr: Addr) -> None:
        if self.transport is not None:
            self.transport.sendto(data, addr)


async def _echo_main() -> None:
    loop = asyncio.get_running_loop()
    t, _ = await loop.create_datagram_endpoint(_Peer, local_addr=("127.0.0.1", 0))
    print(t.get_extra_info("sockname")[1], flush=True)
    gone = asyncio.Event()
    loop.add_reader(sys.stdin.fileno(), gone.set)  # the parent closed the pipe: it is done
    await gone.wait()


def serve_echo() -> None:
    """The echo peer until stdin closes: prints its port, on the loop the proxy runs on."""
    from services.agent_proxy.app import run_process

    run_process(_echo_main())


# -- the plain reference: a bare relay (its own process) ----------------------------------------


def serve_bare_relay(server_port: int) -> None:
    """Forward both ways and follow the port switch, nothing else, until stdin closes."""
    import selectors

    server: Addr = ("127.0.0.1", server_port)
    sel = selectors.DefaultSelector()

    def bound() -> socket.socket:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", 0))
        s.setblocking(False)
        return s

    listen = bound()
    sel.register(listen, selectors.EVENT_READ, None)
    sel.register(sys.stdin, selectors.EVENT_READ, "stop")
    # client address -> [upstream socket, downstream socket, where the server answers from]
    sessions: dict[Addr, list[Any]] = {}
    print(
        f"bare relay: listening on 127.0.0.1:{listen.getsockname()[1]}", file=sys.stderr, flush=True
    )
    while True:
        for key, _ in sel.select():
            if key.data == "stop":
                return
            sock = cast(socket.socket, key.fileobj)
            while True:
                try:
                    data, frm = sock.recvfrom(65536)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:
                    continue
                if key.data is None:  # a client on the listen port
                    s = sessions.get(frm)
                    if s is None:
                        s = sessions[frm] = [bound(), bound(), server]
                        sel.register(s[0], selectors.EVENT_READ, ("up", frm))
                        sel.register(s[1], selectors.EVENT_READ, ("down", frm))
                    s[0].sendto(data, server)
                    continue
                side, client = key.data
                s = sessions[client]
                if side == "down":
                    if frm == client:
                        s[0].sendto(data, s[2])
                elif frm == server:
                    listen.sendto(data, client)
                else:
                    s[2] = frm
                    s[1].sendto(data, client)


# -- the clients --------------------------------------------------------------------------------


class _Client:
    """A raw UDP socket: sends stamped datagrams, times each echo by its kernel timestamp."""

    def __init__(self, loop: asyncio.AbstractEventLoop) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.kernel_clock = sys.platform.startswith("linux")  # 35 means it only there
        if self.kernel_clock:
            try:
                self.sock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
            except OSError:
                self.kernel_clock = False
        self.loop = loop
        self.peer: Addr | None = None
        self.joined = asyncio.Event()
        self.sent: dict[int, int] = {}
        self.rtts: dict[int, int] = {}  # tick -> ns, to the kernel's arrival time
        self.seen: list[int] = []  # ns, to the time this process read it
        loop.add_reader(self.sock.fileno(), self._readable)

    def _readable(self) -> None:
        while True:
            try:
                data, anc, _, addr = self.sock.recvmsg(65536, 64)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                continue  # an ICMP error from a peer that went away
            read = _now_ns()
            arrived = read
            for level, kind, raw in anc:
                if level == socket.SOL_SOCKET and kind == _SO_TIMESTAMPNS and len(raw) >= 16:
                    sec, nsec = struct.unpack("qq", raw[:16])
                    arrived = sec * 1_000_000_000 + nsec
            if data.startswith(b"(init"):
                self.peer = addr
                self.joined.set()
                continue
            with contextlib.suppress(ValueError):
                tick = int(data[data.rindex(b" ") + 1 :].rstrip(b")\x00"))
                sent = self.sent.pop(tick, None)
                if sent is not None:
                    self.rtts[tick] = arrived - sent
                    self.seen.append(read - sent)

    def send(self, tick: int) -> None:
        assert self.peer is not None
        self.sent[tick] = _now_ns()
        with contextlib.suppress(BlockingIOError):  # a full socket buffer: counted as lost
            self.sock.sendto(f"{PAYLOAD[:-1]} {tick})\x00".encode(), self.peer)

    @property
    def sends(self) -> int:
        return len(self.sent) + len(self.rtts)

    def close(self) -> None:
        self.loop.remove_reader(self.sock.fileno())
        self.sock.close()


async def _join(target: Addr, clients: int) -> list[_Client]:
    loop = asyncio.get_running_loop()
    cs = [_Client(loop) for _ in range(clients)]
    for i, c in enumerate(cs):
        c.sock.sendto(f"(init Bench{i % 2} (version 9))\x00".encode(), target)
    await asyncio.wait_for(asyncio.gather(*(c.joined.wait() for c in cs)), 10)
    return cs


async def _block(
    ways: list[list[_Client]], seconds: float, period_s: float, first_tick: int
) -> int:
    """Each player sends every `period_s`, the players spread evenly over the period; player
    j's datagram goes out the same instant on every way (the order turning), so that the
    round trips of one tick met the same machine. A player that is late sends once when its
    turn comes (no backlog, as a player would). The next free tick."""
    n = len(ways[0])
    step = period_s / n
    start = time.perf_counter()
    k = 0
    while k * step < seconds:
        await asyncio.sleep(max(0.0, start + k * step - time.perf_counter()))
        due = max(k, int((time.perf_counter() - start) / step))
        for tick in range(k, min(due + 1, k + n)):
            order = ways if (first_tick + tick) % 2 == 0 else ways[::-1]
            for way in order:
                way[tick % n].send(first_tick + tick)
        k = due + 1
    return first_tick + k


def _psi_us() -> int | None:
    try:
        some = _PSI.read_text().splitlines()[0]
    except (OSError, IndexError):
        return None
    return int(some.rpartition("total=")[2])


def _figures(cs: list[_Client], wall_s: float, pressure_us: int | None) -> dict[str, Any]:
    rtt = np.asarray([r for c in cs for r in c.rtts.values()], dtype=np.float64) / 1e6
    seen = np.asarray([r for c in cs for r in c.seen], dtype=np.float64) / 1e6
    p50, p99 = np.percentile(rtt, [50, 99]) if rtt.size else (float("nan"),) * 2
    return {
        "p50_ms": float(p50),
        "p99_ms": float(p99),
        "rounds": int(rtt.size),
        "lost": sum(c.sends for c in cs) - int(rtt.size),
        "read_p99_ms": float(np.percentile(seen, 99)) if seen.size else float("nan"),
        "cpu_pressure": None if pressure_us is None else pressure_us / 1e6 / wall_s,
    }


def _paired(relayed: list[_Client], direct: list[_Client]) -> dict[str, float | int]:
    """The delay a relay added one way: per tick, its round trip minus the direct one sent the
    same instant, halved; a stall of the machine, the echo peer or the load generator falls on
    both and cancels, a stall of the relay does not."""
    d = (
        np.asarray(
            [
                (r - b.rtts[t]) / 2
                for a, b in zip(relayed, direct, strict=True)
                for t, r in a.rtts.items()
                if t in b.rtts
            ],
            dtype=np.float64,
        )
        / 1e6
    )
    p50, p99 = np.percentile(d, [50, 99]) if d.size else (float("nan"),) * 2
    return {
        "added_one_way_p50_ms": float(p50),
        "added_one_way_p99_ms": float(p99),
        "pairs": int(d.size),
    }


Relay = Callable[[Addr, str], list[str]]  # (the echo peer, a log folder) -> the command


def record_proxy(peer: Addr, out: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "understudy.cli.main",
        "proxy",
        "record",
        "--listen",
        "127.0.0.1:0",
        "--server",
        f"127.0.0.1:{peer[1]}",
        "--out",
        out,
    ]


def bare_relay(peer: Addr, out: str) -> list[str]:
    return [
        sys.executable,
        "-c",
        f"from understudy.benchmarks.proxy import serve_bare_relay; serve_bare_relay({peer[1]})",
    ]


async def start_relay(cmd: list[str], env: dict[str, str] | None = None) -> tuple[Any, int]:
    """A relay's command started (with `env`, else ours): the process and its listen port, from
    the line it says first."""
    proc = await asyncio.create_subprocess_exec(
        *cmd,
        cwd=ROOT,
        env=env,
        stdin=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    assert proc.stderr is not None
    line = (await asyncio.wait_for(proc.stderr.readline(), 30)).decode()
    if "listening on " not in line:
        proc.kill()
        raise RuntimeError(f"{cmd[:4]} did not start: {line.strip()!r}")
    return proc, int(line.split("listening on ")[1].split(",")[0].rpartition(":")[2])


async def _run(
    clients: int, seconds: float, period_ms: float, relays: dict[str, Relay]
) -> dict[str, Any]:
    """Direct and through each named relay, block by block in turn."""
    echo = await asyncio.create_subprocess_exec(
        sys.executable,
        "-c",
        "from understudy.benchmarks.proxy import serve_echo; serve_echo()",
        cwd=ROOT,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
    )
    assert echo.stdout is not None and echo.stdin is not None
    procs: list[Any] = []
    groups: dict[str, list[_Client]] = {}
    with tempfile.TemporaryDirectory(prefix="understudy-bench-proxy-") as tmp:
        try:
            peer: Addr = ("127.0.0.1", int(await asyncio.wait_for(echo.stdout.readline(), 30)))
            groups["direct"] = await _join(peer, clients)
            for name, relay in relays.items():
                proc, port = await start_relay(relay(peer, str(Path(tmp) / name)))
                procs.append(proc)
                groups[name] = await _join(("127.0.0.1", port), clients)
            # a full collection of the imports would stall the senders (not the timing)
            gc.collect()
            gc.freeze()
            cpu0 = [cpu_seconds(p.pid) for p in procs]
            wall = dict.fromkeys(groups, 0.0)
            pressure: dict[str, int | None] = dict.fromkeys(groups, 0)
            names = list(relays)
            blocks = max(1, round(seconds / _BLOCK_S))
            tick = 0
            for b in range(blocks * len(names)):
                turn, k = divmod(b, len(names))
                name = names[k if turn % 2 == 0 else len(names) - 1 - k]  # A B, B A, ...
                t0, p0 = time.perf_counter(), _psi_us()
                tick = await _block(
                    [groups["direct"], groups[name]], seconds / blocks, period_ms / 1000, tick
                )
                p1 = _psi_us()
                for way in ("direct", name):
                    wall[way] += time.perf_counter() - t0
                    got = pressure[way]
                    pressure[way] = (
                        None if got is None or p0 is None or p1 is None else got + p1 - p0
                    )
            await asyncio.sleep(0.1)  # the last echoes
            cpu = [
                None if a is None or b is None else b - a
                for a, b in zip(cpu0, [cpu_seconds(p.pid) for p in procs], strict=True)
            ]
        finally:
            gc.unfreeze()
            for p in procs:
                with contextlib.suppress(ProcessLookupError):
                    p.terminate()
                if p.stdin is not None:
                    p.stdin.close()  # the bare relay's signal to stop
            for p in procs:
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(p.wait(), 10)
            for cs in groups.values():
                for c in cs:
                    c.close()
            echo.stdin.close()
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(echo.wait(), 10)
            if echo.returncode is None:
                echo.kill()
        logs = {name: len(list((Path(tmp) / name).glob("*.lsf"))) for name in relays}
    figures = {name: _figures(cs, wall[name], pressure[name]) for name, cs in groups.items()}
    d = figures["direct"]
    result: dict[str, Any] = {
        "clients": clients,
        "seconds": seconds,
        "period_ms": period_ms,
        "payload_bytes": len(PAYLOAD),
        "block_s": seconds / max(1, round(seconds / _BLOCK_S)),
        "clock": "kernel" if all(c.kernel_clock for c in groups["direct"]) else "user",
        **figures,
    }
    for name, used in zip(relays, cpu, strict=True):
        p = figures[name]
        result[name] |= {
            "logs_written": logs[name],
            "cpu_us_per_datagram": None if used is None else used * 1e6 / max(1, 2 * p["rounds"]),
            **_paired(groups[name], groups["direct"]),
            "p99_difference_ms": (p["p99_ms"] - d["p99_ms"]) / 2,
        }
    return result


def run_bench(
    *, clients: int = 22, seconds: float = 10.0, period_ms: float = 20.0
) -> dict[str, Any]:
    """Round-trip figures direct, through a bare relay and through the record proxy, and the
    delay each adds."""
    main = _run(clients, seconds, period_ms, {"bare": bare_relay, "proxied": record_proxy})
    try:
        import uvloop
    except ImportError:
        r = asyncio.run(main)
    else:
        r = uvloop.run(main)  # as the proxy and the echo peer run
    p = r["proxied"]
    r |= {
        k: p[k]
        for k in (
            "logs_written",
            "added_one_way_p50_ms",
            "added_one_way_p99_ms",
            "p99_difference_ms",
            "cpu_us_per_datagram",
        )
    }
    return r
