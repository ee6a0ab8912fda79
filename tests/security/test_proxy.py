"""Issue 16, item 6: the record proxy against peers that never become players (real UDP on
127.0.0.1). Unidentified peers are cheap and bounded in count, memory and disk; a real init
gets through a flood; a peer that has not shown it receives what the proxy sends gets back the
reply to its init, a small multiple of what it sent, and, once the server took it as a player,
a bounded burst (its parameters and first sensing, which some players wait for before they
speak): a forged source cannot turn the proxy into an amplifier beyond that. And
docker-compose publishes on 127.0.0.1 unless asked."""

from __future__ import annotations

import asyncio
import contextlib
import os
import re
import socket
import subprocess
from collections.abc import AsyncIterator, Callable, Iterator
from functools import partial
from pathlib import Path
from typing import Any

import pytest
import yaml

from services.agent_proxy import relay
from services.agent_proxy.relay import RecordProxy
from tests.cli.test_compose import COMPOSE, _compose_command
from tests.services.agent_proxy.support import RawClient, raw_client, running_pitch
from tests.waiting import until
from understudy.pitch.server import PitchServer

INIT = b"(init Victim (version 9))"  # 25 bytes, as in the issue
INIT_V18 = b"(init Victim (version 18))"  # as Pyrus2D's


@contextlib.contextmanager
def sprayer(port: int) -> Iterator[Callable[[int, bytes], None]]:
    """`spray(n, payload)`: one datagram from each of n new source ports, all different while
    this lasts (the sockets stay open: a closed one's port may come again, as the same peer)."""
    with contextlib.ExitStack() as stack:

        def spray(peers: int, payload: bytes = b"junk\x00") -> None:
            for _ in range(peers):
                s = stack.enter_context(socket.socket(socket.AF_INET, socket.SOCK_DGRAM))
                s.bind(("127.0.0.1", 0))
                s.sendto(payload, ("127.0.0.1", port))

        yield spray


@pytest.fixture
async def pitch() -> AsyncIterator[PitchServer]:
    """A pitch in fast mode whose cycles run on their own (a short think timeout)."""
    async with running_pitch(cycles=100000, players=None, think_timeout=0.01) as p:
        run = asyncio.ensure_future(p.run())
        yield p
        p.stop()
        await run


async def started(pitch: PitchServer, out: Path, **limits: Any) -> tuple[RecordProxy, int]:
    proxy = RecordProxy(
        ("127.0.0.1", pitch.port),
        listen=("127.0.0.1", 0),
        out=out,
        limits=relay.PeerLimits(**limits),
    )
    return proxy, await proxy.start()


def kept(proxy: RecordProxy, client: tuple[str, int]) -> int:
    """What the proxy holds in memory for one peer, counted from its buffers themselves."""
    s = proxy.sessions[client]
    buffers = [*s.lines, *(d for d, _ in s.waiting), *(d for d, _ in s.withheld)]
    return sum(len(d) for d in buffers)


def arrived(proxy: RecordProxy, client: RawClient, n: int) -> Callable[[], bool]:
    """Whether `n` of the client's datagrams have reached the proxy."""

    def condition() -> bool:
        s = proxy.sessions.get(("127.0.0.1", client.port))
        return s is not None and s.got_n >= n

    return condition


async def test_a_flood_of_source_ports_does_not_keep_a_real_player_out(
    pitch: PitchServer, tmp_path: Path
) -> None:
    proxy, port = await started(pitch, tmp_path)
    player = await raw_client()
    with sprayer(port) as spray:
        try:
            for n in range(50, 251, 50):  # more than max_sessions (128) and max_unidentified (64)
                spray(50)  # at a time: a socket buffer holds that many, none is lost
                await until(partial(lambda n: proxy.counts.peers_seen == n, n))
            player.send(b"(init Real (version 9))\x00", ("127.0.0.1", port))
            await until(lambda: bool(player.received), timeout=10, message="no init reply")
            reply, own_port = player.received[0]
            assert reply.startswith(b"(init l 1 ")
            # its first command shows it gets what is sent to it: the parameters follow
            player.send(b"(move -10 0)\x00", own_port)
            await until(lambda: any(d.startswith(b"(server_param") for d, _ in player.received))
            counts = proxy.counts
            assert counts.unidentified_evicted >= 250 - proxy.limits.max_unidentified
            assert len(proxy.sessions) <= proxy.limits.max_unidentified + 1
            assert counts.refused_datagrams == 0
        finally:
            player.close()
            proxy.close()
    assert not proxy.internal_errors


async def test_an_init_flood_gives_way_to_a_player_that_answers(
    pitch: PitchServer, tmp_path: Path
) -> None:
    """Sessions that sent an init but never spoke from their own port are the ones evicted
    when every session is taken; a player that did is never evicted."""
    proxy, port = await started(pitch, tmp_path, max_sessions=2)
    a, b, c = await raw_client(), await raw_client(), await raw_client()
    try:
        a.send(b"(init A (version 9))\x00", ("127.0.0.1", port))
        await until(lambda: bool(a.received))
        a.send(b"(move -10 0)\x00", a.received[0][1])
        await until(lambda: proxy.sessions[("127.0.0.1", a.port)].verified)
        b.send(b"(init B (version 9))\x00", ("127.0.0.1", port))  # and never a word more
        await until(lambda: bool(b.received))
        c.send(b"(init C (version 9))\x00", ("127.0.0.1", port))
        await until(lambda: bool(c.received))
        assert ("127.0.0.1", b.port) not in proxy.sessions
        assert ("127.0.0.1", a.port) in proxy.sessions
        assert proxy.counts.unverified_evicted == 1
    finally:
        for x in (a, b, c):
            x.close()
        proxy.close()


async def test_a_sender_that_never_inits_is_kept_within_its_cap(
    pitch: PitchServer, tmp_path: Path
) -> None:
    proxy, port = await started(pitch, tmp_path)
    hoarder = await raw_client()
    sent = 0
    try:
        for burst in range(1, 11):  # bursts a socket buffer holds, so that none is lost
            for _ in range(20):
                hoarder.send(b"x" * 1000, ("127.0.0.1", port))
                sent += 1000
            await until(arrived(proxy, hoarder, 20 * burst))
        held = kept(proxy, ("127.0.0.1", hoarder.port))
        assert held <= sent // 10, f"{held} of {sent} bytes kept for a peer that never sent init"
        assert held <= proxy.limits.unidentified_bytes
        assert proxy.counts.held_bytes == held  # the proxy's own accounting agrees
        assert proxy.counts.unlogged_datagrams > 0
    finally:
        hoarder.close()
        proxy.close()
    assert proxy.counts.held_bytes == 0  # given back once the peer is gone


async def test_unidentified_logs_stay_under_their_disk_cap(
    pitch: PitchServer, tmp_path: Path
) -> None:
    proxy, port = await started(
        pitch, tmp_path, max_unidentified=4, unidentified_files=10, unidentified_disk_bytes=3000
    )
    with sprayer(port) as spray:
        try:
            for n in range(1, 41):  # one after another, each forwarded (and answered) in turn
                spray(1, b"y" * 500)
                await until(partial(lambda n: pitch.garbage == n, n))
            await until(lambda: proxy.counts.unidentified_evicted == 36)
        finally:
            proxy.close()
    files = list((tmp_path / "unidentified").glob("*.lsf"))
    assert 0 < len(files) <= 10
    assert sum(f.stat().st_size for f in files) <= 3000
    assert proxy.counts.unidentified_logs == len(files)
    assert proxy.counts.unidentified_logs_dropped == 40 - len(files)


async def test_a_player_that_never_speaks_from_its_port_gets_its_parameters_and_sensing(
    pitch: PitchServer, tmp_path: Path
) -> None:
    """Pyrus2D speaks only once it has sensed: an unverified player still gets the parameters
    and its first sense_body and see, and then nothing beyond the burst (a forged source is
    such a player: one init costs at most the burst)."""
    proxy, port = await started(pitch, tmp_path)
    victim = await raw_client()  # stands for a spoofed source, or a player waiting to sense
    try:
        victim.send(INIT_V18, ("127.0.0.1", port))
        # the cycles go on, a sense_body (and sees) each, until the burst is spent
        await until(lambda: proxy.counts.withheld_datagrams > 0, 30.0, "never held back")
        first, n = pitch.world.cycles, len(victim.received)
        await until(lambda: pitch.world.cycles >= first + 20)
        assert len(victim.received) == n  # the rest waits for it to speak
        kinds = {d.split(b" ", 1)[0] for d, _ in victim.received}
        assert {b"(init", b"(server_param", b"(player_param", b"(player_type"} <= kinds
        assert {b"(sense_body", b"(see"} <= kinds
        got = sum(len(d) for d, _ in victim.received)
        assert got <= proxy.limits.unverified_burst_bytes
        assert kept(proxy, ("127.0.0.1", victim.port)) <= proxy.limits.session_bytes
    finally:
        victim.close()
        proxy.close()


async def test_a_forged_init_flood_gets_at_most_the_burst_per_session(
    pitch: PitchServer, tmp_path: Path
) -> None:
    """Inits from many sources that never answer: each gets at most the burst (once the server
    took it; the ones it refused, their small error), and what the proxy holds stays bounded
    while unverified sessions give way to new ones."""
    burst = 24 * 1024
    proxy, port = await started(
        pitch, tmp_path, max_sessions=4, held_bytes=4 * burst, unverified_burst_bytes=burst
    )
    victims = [await raw_client() for _ in range(14)]  # 11 the pitch takes, 3 it refuses
    try:
        for n, v in enumerate(victims, 1):
            v.send(INIT, ("127.0.0.1", port))
            await until(partial(lambda n: proxy.counts.peers_seen == n, n))
            await until(partial(lambda v: bool(v.received), v))
        first = pitch.world.cycles
        await until(lambda: pitch.world.cycles >= first + 20)
        got = [sum(len(d) for d, _ in v.received) for v in victims]
        refused = [g for g, v in zip(got, victims, strict=True) if b"error" in v.received[0][0]]
        assert len(refused) == 3
        assert all(g <= burst for g in got)
        assert all(g <= proxy.limits.reflect_ratio * len(INIT) for g in refused)
        assert proxy.counts.unverified_evicted >= 14 - 4
        assert proxy.counts.held_bytes_peak <= proxy.limits.held_bytes
    finally:
        for v in victims:
            v.close()
        proxy.close()
    assert not proxy.internal_errors


def test_the_burst_is_bounded_by_what_the_proxy_may_hold() -> None:
    with pytest.raises(ValueError, match="held_bytes / max_sessions"):
        relay.PeerLimits(max_sessions=10, held_bytes=1000, unverified_burst_bytes=101)


async def test_before_the_server_answers_only_the_init_goes_through(tmp_path: Path) -> None:
    server = await raw_client()  # a server that never answers
    proxy = RecordProxy(("127.0.0.1", server.port), listen=("127.0.0.1", 0), out=tmp_path)
    port = await proxy.start()
    peer = await raw_client()
    try:
        peer.send(INIT, ("127.0.0.1", port))
        for i in range(50):
            peer.send(f"(dash {i})".encode(), ("127.0.0.1", port))

        # everything forwarded (the defect), or dropped and counted
        await until(lambda: len(server.received) > 1 or proxy.counts.dropped_before_answer == 50)
        assert [d for d, _ in server.received] == [INIT]
    finally:
        peer.close()
        server.close()
        proxy.close()


def _defaults(text: str) -> str:
    """Compose's interpolation with nothing set: `${X:-d}` is d, `${X:?e}` and `${X}` empty."""
    return re.sub(r"\$\{[A-Z_]+(?::?-([^}]*))?(?::?\?[^}]*)?\}", lambda m: m.group(1) or "", text)


def test_compose_publishes_on_loopback_unless_asked() -> None:
    services: dict[str, Any] = yaml.safe_load(_defaults(COMPOSE.read_text()))["services"]
    for name, s in services.items():
        for mapping in s.get("ports", []):
            assert str(mapping).startswith("127.0.0.1:"), f"{name} publishes {mapping}"
        if s.get("network_mode") == "host":  # the host's own interfaces: no 0.0.0.0 there
            assert "0.0.0.0" not in " ".join(s["command"]), f"{name}: {s['command']}"
    compose = _compose_command()
    if compose is None:
        return
    env = {**os.environ, "UNDERSTUDY_ADMIN_TOKEN": "check"}
    env.pop("UNDERSTUDY_BIND", None)
    for bind, expected in ((None, "127.0.0.1"), ("0.0.0.0", "0.0.0.0")):
        if bind is not None:
            env["UNDERSTUDY_BIND"] = bind
        r = subprocess.run(
            [*compose, "-f", str(COMPOSE), "config"], capture_output=True, text=True, env=env
        )
        assert r.returncode == 0, r.stderr
        published = yaml.safe_load(r.stdout)["services"]
        for name in ("retrieval", "trainer"):
            for p in published[name]["ports"]:
                host = p.get("host_ip") if isinstance(p, dict) else str(p).rsplit(":", 2)[0]
                assert host == expected, f"{name}: {p} with UNDERSTUDY_BIND={bind}"
