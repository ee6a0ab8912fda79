"""The record proxy over real UDP: byte-for-byte relaying, the port switch, one log per player."""

from __future__ import annotations

import asyncio
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import cast

from services.agent_proxy.relay import RecordProxy
from tests.services.agent_proxy.support import (
    ROOT,
    RawClient,
    raw_client,
    running_pitch,
)
from tests.waiting import until
from understudy.cases.limits import read_lines
from understudy.cases.lsf import LogReader
from understudy.play.agents import make_agent
from understudy.play.agents.runner import AgentRunner
from understudy.protocol import clean, is_command

SYNCH = ("(think)", "(done)")


def lines(path: Path) -> list[str]:
    return [line for _, line in read_lines(path)]


class ScriptedServer(asyncio.DatagramProtocol):
    """A peer that answers an init as rcssserver does: from a fresh port, with NUL padding; it
    keeps every datagram it gets and sends whatever the test asks."""

    def __init__(self) -> None:
        self.received: list[tuple[bytes, tuple[str, int]]] = []
        self.transport: asyncio.DatagramTransport | None = None
        self.player: asyncio.DatagramTransport | None = None
        self.player_received: list[bytes] = []
        self.client: tuple[str, int] | None = None
        self.switching: asyncio.Future[None] | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = cast(asyncio.DatagramTransport, transport)

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        self.received.append((data, addr))
        if data.startswith(b"(init") and self.player is None:
            self.client = addr
            self.switching = asyncio.ensure_future(self._switch(addr))
        elif self.transport is not None:
            self.transport.sendto(b"(error unknown_command)\x00", addr)

    async def _switch(self, addr: tuple[str, int]) -> None:
        loop = asyncio.get_running_loop()
        outer = self

        class Player(asyncio.DatagramProtocol):
            def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
                outer.player_received.append(data)

        t, _ = await loop.create_datagram_endpoint(Player, local_addr=("127.0.0.1", 0))
        self.player = t
        t.sendto(b"(init l 7 before_kick_off)\x00\x00\x00", addr)

    def send(self, data: bytes) -> None:
        assert self.player is not None and self.client is not None
        self.player.sendto(data, self.client)


async def test_bytes_both_ways_and_the_port_switch(tmp_path: Path) -> None:
    loop = asyncio.get_running_loop()
    st, server = await loop.create_datagram_endpoint(ScriptedServer, local_addr=("127.0.0.1", 0))
    server_addr = st.get_extra_info("sockname")
    proxy = RecordProxy(server_addr, listen=("127.0.0.1", 0), out=tmp_path)
    port = await proxy.start()
    client = await raw_client()
    try:
        client.send(b"(init Alpha (version 9))\x00", ("127.0.0.1", port))
        data, frm = await client.get()
        assert data == b"(init l 7 before_kick_off)\x00\x00\x00"  # NUL padding kept
        assert frm[1] not in (port, server_addr[1])  # a per-client port of the proxy's own
        sent = [
            b"(dash 100)\x00",
            b"(turn 30)",
            b"\xff\xfe not a command \x00\x00",
            b'(say "hi there")\x00',
        ]
        for d in sent:
            client.send(d, frm)
        answers = [
            b"(sense_body 0 (view_mode high normal))\x00",
            b"(see 0 ((b) 10 0) ((f c) 5 -3))\x00\x00",
            b"(hear 0 referee play_on)",
        ]
        await until(lambda: len(server.player_received) == len(sent))
        assert server.player_received == sent
        for d in answers:
            server.send(d)
        got = [(await client.get())[0] for _ in answers]
        assert got == answers
        assert all(f == frm for _, f in client.received[1:])
        # the init went to the server's main port from the session's own upstream socket
        assert server.received[0][0] == b"(init Alpha (version 9))\x00"
    finally:
        client.close()
        proxy.close()
        st.close()
        if server.player is not None:
            server.player.close()
    expected = _alpha_7_log(sent, answers)
    assert lines(tmp_path / "Alpha_7.lsf") == expected


async def test_a_match_through_the_proxy(tmp_path: Path) -> None:
    """Ten Krislets at once: each proxy log holds exactly what its client logged itself (the
    client leaves out only the synch handshake, and what came after the match ended), each
    direction in order. (The client logs a
    message when it handles it, so a command can come before a message already on its way;
    the proxy writes the order on the wire.)"""
    async with running_pitch(cycles=200, players=10) as pitch:
        proxy = RecordProxy(
            ("127.0.0.1", pitch.port), listen=("127.0.0.1", 0), out=tmp_path / "proxy"
        )
        port = await proxy.start()
        runners = [
            AgentRunner(
                make_agent("krislet", seed=i),
                team=team,
                port=port,
                log=tmp_path / "client" / f"{team}_{n}.lsf",
            )
            for i, (team, n) in enumerate(
                [("Left", n) for n in range(1, 6)] + [("Right", n) for n in range(1, 6)]
            )
        ]
        tasks = []
        for r in runners:
            tasks.append(asyncio.ensure_future(r.run()))
            await asyncio.sleep(0.01)  # the left team joins first
        summary = await pitch.run(max_cycles=400)
        results = await asyncio.gather(*tasks)
        proxy.close()
    assert summary["finished"] and not summary["internal_errors"]
    assert not proxy.internal_errors
    assert sorted(p.name for p in (tmp_path / "proxy").glob("*.lsf")) == sorted(
        p.name for p in (tmp_path / "client").glob("*.lsf")
    )
    for r in results:
        name = f"{r.team}_{r.unum}.lsf"
        mine = [x for x in lines(tmp_path / "proxy" / name) if x not in SYNCH]
        # the client stops reading at the referee's time_over: a see of that last cycle, sent
        # after it, is on the wire (in the proxy's log) but never read
        over = next(i for i, x in enumerate(mine) if "referee time_over" in x)
        mine = [x for i, x in enumerate(mine) if i <= over or is_command(x)]
        theirs = lines(tmp_path / "client" / name)
        for side in (True, False):
            assert [x for x in mine if is_command(x) is side] == [
                x for x in theirs if is_command(x) is side
            ], name
        assert sorted(mine) == sorted(theirs)
        assert len(mine) > 500
        reader = LogReader(tmp_path / "proxy" / name)
        assert list(reader) and not reader.errors
        assert reader.player is not None and reader.player.unum == r.unum


async def test_a_client_that_disappears_and_garbage(tmp_path: Path) -> None:
    async with running_pitch(cycles=100000, players=None) as pitch:
        proxy = RecordProxy(
            ("127.0.0.1", pitch.port), listen=("127.0.0.1", 0), out=tmp_path, client_timeout=0.3
        )
        port = await proxy.start()
        run = asyncio.ensure_future(pitch.run())
        stray = await raw_client()
        stray.send(b"hello?\x00", ("127.0.0.1", port))
        data, frm = await stray.get()
        assert data.startswith(b"(error") and frm[1] == port  # the server's main port answers
        stray.close()
        gone: RawClient = await raw_client()
        gone.send(b"(init Gone (version 9))\x00", ("127.0.0.1", port))
        _, player_port = await gone.get()
        gone.send(b"(dash 50", player_port)  # a malformed command: the server says so
        stays = await raw_client()
        stays.send(b"(init Stays (version 9))\x00", ("127.0.0.1", port))
        _, stays_port = await stays.get()

        async def keep_talking() -> None:
            while True:
                stays.send(b"(turn 10)\x00", stays_port)
                await asyncio.sleep(0.05)

        talk = asyncio.ensure_future(keep_talking())
        await until(lambda: any(d.startswith(b"(error illegal") for d, _ in gone.received))
        gone.close()  # without a bye
        # the stray and the one that went away are closed; the one that stays is served on
        await until(
            lambda: (
                sorted(s.name for s in proxy.finished) == ["127.0.0.1_" + str(stray.port), "Gone_1"]
            )
        )
        before = len(stays.received)
        await until(lambda: len(stays.received) > before + 5)
        talk.cancel()
        stays.send(b"(bye)\x00", stays_port)
        await until(lambda: len(proxy.finished) == 3)
        stays.close()
        pitch.stop()
        await run
        proxy.close()
    gone_log = lines(tmp_path / "Gone_1.lsf")
    assert gone_log[:2] == ["(init Gone (version 9))", "(init l 1 before_kick_off)"]
    assert "(dash 50" in gone_log and "(error illegal_command_form)" in gone_log
    assert gone_log.index("(dash 50") < gone_log.index("(error illegal_command_form)")
    assert "(bye)" in lines(tmp_path / "Stays_1.lsf")
    unidentified = list((tmp_path / "unidentified").glob("*.lsf"))
    assert len(unidentified) == 1
    assert lines(unidentified[0]) == ["hello?", "(error unknown_command)"]
    assert not proxy.internal_errors


async def test_a_killed_proxy_loses_nothing_it_forwarded(tmp_path: Path) -> None:
    """`proxy record` as a process, killed with SIGKILL mid-match: its log still holds every
    message it forwarded, in order (its writer process drains what was handed over)."""
    loop = asyncio.get_running_loop()
    st, server = await loop.create_datagram_endpoint(ScriptedServer, local_addr=("127.0.0.1", 0))
    proc = await asyncio.create_subprocess_exec(
        sys.executable,
        "-m",
        "understudy.cli.main",
        "proxy",
        "record",
        "--listen",
        "127.0.0.1:0",
        "--server",
        f"127.0.0.1:{st.get_extra_info('sockname')[1]}",
        "--out",
        str(tmp_path),
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    assert proc.stderr is not None
    said = (await asyncio.wait_for(proc.stderr.readline(), 60)).decode()
    port = int(said.split("listening on ")[1].split(",")[0].rpartition(":")[2])
    client = await raw_client()
    sent = [f"(dash {i})\x00".encode() for i in range(300)]

    def server_got(n: int) -> Callable[[], bool]:
        return lambda: len(server.player_received) == n

    answers = [f"(sense_body {i} (view_mode high normal))\x00\x00".encode() for i in range(300)]
    try:
        client.send(b"(init Alpha (version 9))\x00", ("127.0.0.1", port))
        _, frm = await client.get()
        for i in range(0, len(sent), 20):  # in bursts a socket buffer holds: UDP may drop
            for d in sent[i : i + 20]:
                client.send(d, frm)
            await until(server_got(min(i + 20, len(sent))))
        for i in range(0, len(answers), 20):
            for d in answers[i : i + 20]:
                server.send(d)
            for _ in answers[i : i + 20]:
                await client.get()
        # one more datagram through: the proxy took it in a later turn of its loop than the
        # last answer, so everything before it was handed over; it may itself be in the log
        client.send(b"(turn 1)", frm)
        await until(lambda: len(server.player_received) == len(sent) + 1)
        proc.kill()
        await proc.wait()
    finally:
        if proc.returncode is None:
            proc.kill()
        client.close()
        st.close()
        if server.player is not None:
            server.player.close()
    expected = _alpha_7_log(sent, answers)
    log = tmp_path / "Alpha_7.lsf"
    await until(lambda: log.exists() and lines(log)[: len(expected)] == expected)
    assert lines(log) in (expected, [*expected, "(turn 1)"])


def _alpha_7_log(sent: list[bytes], answers: list[bytes]) -> list[str]:
    """What Alpha_7.lsf holds after the init exchange, the client's datagrams, then the
    server's answers."""
    return [
        clean(b"(init Alpha (version 9))"),
        "(init l 7 before_kick_off)",
        *[clean(d) for d in sent],
        *[clean(d) for d in answers],
    ]
