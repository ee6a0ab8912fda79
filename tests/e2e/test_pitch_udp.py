"""The pitch over real UDP: handshake, errors, garbage, and short fast-mode matches."""

from __future__ import annotations

import asyncio
import math
import socket
from collections import Counter
from pathlib import Path
from typing import Any

import pytest

from tests.conftest import shared_path
from tests.waiting import until
from understudy.cases.lsf import LogReader
from understudy.cases.pairing import read_cases, summarise
from understudy.pitch.params import PlayerParams, ServerParams, server_param_message
from understudy.pitch.see_timer import SeeTimer
from understudy.pitch.server import MAX_CYCLES_MISSED, PitchServer
from understudy.pitch.world import World
from understudy.play.agents.base import locate
from understudy.play.match import TeamSpec, play_match
from understudy.protocol import See, parse_message


class Client:
    """A bare UDP client, as a test's hands."""

    def __init__(self, port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.server: tuple[str, int] = ("127.0.0.1", port)
        self.peer: tuple[str, int] | None = None

    def send(self, text: str | bytes, to_main: bool = False) -> None:
        data = text.encode() if isinstance(text, str) else text
        self.sock.sendto(data, self.server if to_main or self.peer is None else self.peer)

    async def recv(self, timeout: float = 2.0) -> str:
        loop = asyncio.get_running_loop()
        data, addr = await asyncio.wait_for(loop.sock_recvfrom(self.sock, 65536), timeout)
        self.peer = addr
        return data.rstrip(b"\x00").decode()

    async def until(self, prefix: str, timeout: float = 3.0) -> str:
        while True:
            m = await self.recv(timeout)
            if m.startswith(prefix):
                return m

    def close(self) -> None:
        self.sock.close()


async def _serve(fast: bool = False) -> tuple[PitchServer, asyncio.Task[dict[str, Any]]]:
    server = PitchServer(World(ServerParams(half_time=30)), port=0, fast=fast)
    await server.start()
    return server, asyncio.ensure_future(server.run())


@pytest.mark.parametrize("version", [7, 9, 15, 19])
async def test_handshake_and_param_messages(version: int) -> None:
    server, task = await _serve()
    c = Client(server.port)
    try:
        c.send(f"(init Alpha (version {version}))")
        assert await c.recv() == "(init l 1 before_kick_off)"
        assert c.peer is not None and c.peer[1] != server.port  # a per-client port
        assert await c.recv() == server_param_message(ServerParams(half_time=30), version)
        assert (await c.recv()).startswith("(player_param ")
        types = [await c.recv() for _ in range(int(PlayerParams().num("player_types")))]
        assert all(t.startswith("(player_type ") for t in types)
        if version >= 18:
            assert await c.recv() == "(ok synch_see)"
        sense = await c.until("(sense_body 0 ")
        assert "(view_mode high normal)" in sense
        see = parse_message(await c.until("(see 0"), "Alpha")
        assert isinstance(see, See) and see.scene.objects
        c.send("(bye)")
    finally:
        c.close()
        server.stop()
        await task
        server.close()


@pytest.mark.parametrize("fast", [False, True])
async def test_server_param_says_whether_the_pitch_is_in_synch_mode(fast: bool) -> None:
    # a client learns synch mode from server_param: Pyrus2D, told 0 while it got (think)s,
    # decided on its own clock and missed most cycles
    server, task = await _serve(fast)
    c = Client(server.port)
    try:
        c.send("(init Alpha (version 18))")
        assert await c.recv() == "(init l 1 before_kick_off)"
        param = await c.until("(server_param ")
        assert f"(synch_mode {int(fast)})" in param
        c.send("(bye)")
    finally:
        c.close()
        server.stop()
        await task
        server.close()


async def test_a_late_joiner_gets_no_backlog_of_sees() -> None:
    # the pitch has been running for a second when the player joins: its sees start on the
    # schedule from then on (at most one a cycle in normal view), not with one for every
    # see step that passed before it came
    server, task = await _serve()
    c = Client(server.port)
    try:
        await until(lambda: server.world.cycles >= 10, 5.0, "the pitch is not cycling")
        c.send("(init Alpha (version 9))")
        await c.until("(sense_body")
        per_cycle = [0]
        while len(per_cycle) < 4:
            m = await c.recv()
            if m.startswith("(sense_body"):
                per_cycle.append(0)
            elif m.startswith("(see"):
                per_cycle[-1] += 1
        assert max(per_cycle) <= 1 and sum(per_cycle) >= 1, per_cycle
    finally:
        c.close()
        server.stop()
        await task
        server.close()


class _Player:
    """A client that answers every (think) with (done) and notes what came when."""

    def __init__(self, port: int, team: str, act: str = "") -> None:
        self.c = Client(port)
        self.team = team
        self.act = act  # a command sent with each (done)
        self.dead = False  # it then answers nothing, as a player that died without a (bye)
        self.acts_under_way = 0  # of those, the ones sent after the kick-off came
        self.events: list[str] = []  # "sb", "see", "think", in arrival order
        self.messages: list[str] = []  # all it got, in order
        self.reply = ""
        self.cycles = asyncio.Event()  # set once it had `cycles` sense_bodies

    def join(self) -> None:
        self.c.send(f"(init {self.team} (version 9))")

    async def play(self, cycles: int) -> None:
        """Until cancelled: the server waits for every player's (done)."""
        while True:
            if self.events.count("sb") >= cycles:
                self.cycles.set()
            m = await self.c.recv()
            self.messages.append(m)
            if m.startswith("(init "):
                self.reply = m
            elif m.startswith("(sense_body"):
                self.events.append("sb")
            elif m.startswith("(see"):
                self.events.append("see")
            elif m == "(think)":
                self.events.append("think")
                if self.dead:
                    continue
                if self.act:
                    self.c.send(self.act)
                    self.acts_under_way += any("referee kick_off" in m for m in self.messages)
                self.c.send("(done)")


def _synch_sees(joined_cycle: int, cycles: int) -> list[tuple[int, str]]:
    """(cycle, before/after the think) of the sees the see timer gives a synch-mode joiner."""
    timer = SeeTimer()
    sees = timer.schedule(
        timer.joined_synch(joined_cycle), range(joined_cycle, joined_cycle + cycles)
    )
    return [(n, "early" if o <= timer.synch_offset else "late") for n, o in sees]


async def _close(
    server: PitchServer,
    task: asyncio.Future[Any],
    plays: list[asyncio.Future[None]],
    clients: list[_Player],
) -> Any:
    """The server stopped, the players gone: its summary."""
    server.stop()
    summary = await task
    for play in plays:
        play.cancel()
    for p in clients:
        p.c.close()  # before awaiting: a recv being cancelled waits out its timeout
    await asyncio.gather(*plays, return_exceptions=True)
    server.close()
    return summary


async def _pair_joined(
    server: PitchServer, act: str = ""
) -> tuple[asyncio.Future[dict[str, Any]], list[_Player], list[asyncio.Future[None]]]:
    """`server` running, and two players (Alpha, Beta) joined that answer every think (with
    `act` before their done): the match's task, the players and their tasks."""
    await server.start()
    task = asyncio.ensure_future(server.run())
    players = [_Player(server.port, team, act=act) for team in ("Alpha", "Beta")]
    plays = [asyncio.ensure_future(p.play(10**6)) for p in players]
    for p in players:
        p.join()
    return task, players, plays


def _observed(events: list[str], joined_cycle: int) -> list[tuple[int, str]]:
    out = []
    cycle, thought = joined_cycle, True  # it joined while the server waited for (done)
    for e in events:
        if e == "sb":
            cycle, thought = cycle + 1, False
        elif e == "think":
            thought = True
        else:
            out.append((cycle, "late" if thought else "early"))
    return out


async def test_fast_mode_sees_keep_the_phase_of_the_connection_cycle() -> None:
    # synch mode takes an init while it waits for the (done)s, 60 ms into the cycle, so
    # players joining in consecutive cycles count the see offers from different instants of
    # the 300 ms offer period; a see due up to 60 ms into its cycle comes before the (think),
    # a later one after the (done)s, before the next cycle
    server = PitchServer(World(ServerParams(half_time=300)), port=0, fast=True, think_timeout=2)
    await server.start()
    task = asyncio.ensure_future(server.run())
    host = _Player(server.port, "Host")
    players = [_Player(server.port, "Alpha") for _ in range(3)]
    joined: list[int] = []
    plays: list[asyncio.Future[None]] = []
    try:
        host.join()
        await host.c.until("(init ")
        for p in players:
            await host.c.until("(think)")
            joined.append(server.world.cycles)
            p.join()
            await p.c.until("(init ")
            plays.append(asyncio.ensure_future(p.play(12)))
            host.c.send("(done)")
        plays.append(asyncio.ensure_future(host.play(12)))
        await asyncio.wait_for(asyncio.gather(*(p.cycles.wait() for p in players)), 20)
        assert joined == [joined[0], joined[0] + 1, joined[0] + 2]
        seen = [
            [(n, when) for n, when in _observed(p.events, j) if n < j + 12]
            for p, j in zip(players, joined, strict=True)
        ]
        for got, j in zip(seen, joined, strict=True):
            assert got == _synch_sees(j, 12), (j, got)
        # three instants, three phases: which cycles of the period, before or after the think
        patterns = {frozenset((n % 3, when) for n, when in got) for got in seen}
        assert len(patterns) == 3, patterns
    finally:
        await _close(server, task, plays, [host, *players])


def _per_cycle(events: list[str]) -> list[int]:
    """Sees before the first sense_body, then in each cycle (up to the next sense_body)."""
    out = [0]
    for e in events:
        if e == "sb":
            out.append(0)
        elif e == "see":
            out[-1] += 1
    return out


async def test_real_time_sees_follow_the_phase_of_the_connection_instant() -> None:
    # players joining at three instants of a cycle: each counts the see offers from the 10 ms
    # turn after its init came, so which cycles bring it a see is the rule's (the order of
    # sees and sense_bodies is checked, not their timing)
    server = PitchServer(World(ServerParams(half_time=300)), port=0)
    await server.start()
    task = asyncio.ensure_future(server.run())
    host = _Player(server.port, "Host")
    players = [_Player(server.port, "Alpha") for _ in range(3)]
    plays: list[asyncio.Future[None]] = []
    cycles_at_join: list[int] = []
    loop = asyncio.get_running_loop()

    def join(p: _Player) -> None:
        cycles_at_join.append(server.world.cycles)
        p.join()

    try:
        host.join()
        await host.c.until("(sense_body")
        for p, delay in zip(players, (0.005, 0.045, 0.085), strict=True):
            loop.call_later(delay, join, p)
            p.reply = await p.c.until("(init ")
            plays.append(asyncio.ensure_future(p.play(10)))
            await host.c.until("(sense_body")
        await asyncio.wait_for(asyncio.gather(*(p.cycles.wait() for p in players)), 20)
        timer = server.see_timer
        for p, k in zip(players, cycles_at_join, strict=True):
            side, unum = p.reply.split()[1:3]
            joined = server.records[(side, int(unum))].see_count.joined
            # taken when it came: in the cycle it was sent in or, on a late loop, the next
            assert timer.cycle_start(k) <= joined < timer.cycle_start(k + 2), (k, joined)
            # its first sense_body is that of the first cycle starting at or after `joined`
            first = math.ceil(joined / timer.sim_step)
            got = _per_cycle(p.events)[:10]
            sees = Counter(n for n, _ in timer.schedule(joined, range(first - 1, first + 9)))
            want = [sees[n] for n in range(first - 1, first + 9)]
            assert got == want, (joined, got, want)
    finally:
        await _close(server, task, plays, [host, *players])


async def test_the_referee_speaks_before_the_sense_body() -> None:
    # rcssserver: the kick-off (and any change of the step) comes stamped with the new cycle
    # before its sense_body; the pitch sent it after, and Pyrus2D then decided twice a cycle
    server = PitchServer(World(ServerParams(half_time=30, kick_off_wait=2)), port=0, fast=True)
    task, players, plays = await _pair_joined(server)
    try:
        kick_off = "(hear {} referee kick_off_l)"
        msgs = players[0].messages

        def heard() -> int | None:
            return next((i for i, m in enumerate(msgs[:-1]) if m.startswith("(hear ")), None)

        await until(lambda: heard() is not None, 10.0, "no referee message")
        i = heard()
        assert i is not None
        t = msgs[i].split()[1]
        assert msgs[i] == kick_off.format(t)
        assert msgs[i + 1].startswith(f"(sense_body {t} "), msgs[i - 1 : i + 2]
    finally:
        await _close(server, task, plays, players)


async def test_the_summary_counts_apart_the_commands_of_the_wait_before_kick_off() -> None:
    # a synch-mode server steps through the wait as fast as its clients answer: a team that
    # answers faster sent more commands there, and the match's action mix took them for play
    server = PitchServer(World(ServerParams(half_time=30, kick_off_wait=5)), port=0, fast=True)
    task, players, plays = await _pair_joined(server, act="(turn 10)")
    try:
        await until(lambda: players[0].acts_under_way >= 5, 10.0, "no play after kick-off")
    finally:
        summary = await _close(server, task, plays, players)
    alpha = next(p for p in summary["players"] if p["team"] == "Alpha")
    waiting = players[0].events.count("think") - players[0].acts_under_way
    # a turn that comes after the server stopped waiting for its (done) lands a step late, so
    # one answering the last think of the wait may land in the kick-off
    assert 0 < alpha["commands"]["turn"] - alpha["play_commands"]["turn"] <= waiting
    assert alpha["play_commands"]["turn"] > 0


async def test_a_client_gone_silent_ends_a_synch_match_as_rcssserver_does() -> None:
    # a Pyrus2D player died on its own bug without a (bye): the pitch waited out every later
    # cycle's think timeout; rcssserver exits after more than 20 such cycles in a row
    world = World(ServerParams(half_time=300, kick_off_wait=2))
    server = PitchServer(world, port=0, fast=True, think_timeout=0.02, give_up_s=0.3)
    task, players, plays = await _pair_joined(server)
    try:
        await until(lambda: world.time > 5, 10.0, "no kick-off")
        players[1].dead = True  # Beta stops answering, and says nothing
        summary = await asyncio.wait_for(asyncio.shield(task), 30.0)
    finally:
        await _close(server, task, plays, players)
    assert summary["gave_up"] is not None, {
        k: summary[k] for k in ("time", "cycles", "finished", "play_mode")
    }
    assert summary["gave_up"].startswith("clients missed")
    assert not summary["finished"] and summary["time"] < 6000
    missed = int(summary["gave_up"].split()[2])
    assert missed > MAX_CYCLES_MISSED


async def test_error_replies_like_the_real_server() -> None:
    server, task = await _serve()
    a, b, third = Client(server.port), Client(server.port), Client(server.port)
    try:
        a.send("(dash 100)", to_main=True)
        assert await a.recv() == "(error unknown_command)"
        a.peer = None
        a.send("(init Alpha (version 9))")
        await a.until("(init l 1")
        a.send("(flyaway 3)")
        assert await a.until("(error") == "(error unknown_command)"
        a.send("(dash fast)")
        assert await a.until("(error") == "(error illegal_command_form)"
        b.send("(init Beta (version 9))")
        await b.until("(init r 1")
        third.send("(init Gamma (version 9))")
        assert await third.recv() == "(error no_more_team_or_player)"
        a.send("(score)")
        assert (await a.until("(score")).endswith(" 0 0)")
    finally:
        for c in (a, b, third):
            c.close()
        server.stop()
        summary = await task
        server.close()
    alpha = next(p for p in summary["players"] if p["team"] == "Alpha")
    assert alpha["errors"] == 2


async def test_garbage_flood_leaves_the_match_running() -> None:
    server, task = await _serve()
    c = Client(server.port)
    junk = Client(server.port)
    try:
        c.send("(init Alpha (version 9))")
        await c.until("(init l 1")
        for i in range(300):
            junk.send(bytes([i % 256]) * (i % 50 + 1), to_main=True)
            c.send(b"\xff\xfe((((" if i % 2 else b"))) (dash")
        c.send("(turn 30)")
        seen = await c.until("(sense_body")
        cycle_count = server.world.cycles
        await c.until("(sense_body")
        assert server.world.cycles > cycle_count and not task.done()
        assert seen
    finally:
        c.close()
        junk.close()
        server.stop()
        await task
        server.close()
    assert server.garbage >= 100  # every junk datagram that arrived was refused, none crashed
    assert server.internal_errors == []


def _mix(paths: list[Path]) -> Counter[str]:
    total: Counter[str] = Counter()
    for p in paths:
        total.update(summarise(p).commands)
    return total


@pytest.mark.slow
async def test_fast_krislet_match_scores_and_resembles_the_real_logs(tmp_path: Path) -> None:
    # two real players are enough for the mix (reading all ten costs half a minute)
    real = sorted(shared_path("rcss19-krislet-match2", "players").glob("*.lsf.gz"))[::5]
    # with noise, as the real server: noise-free, ten Krislets can lock in a pile round the
    # ball, each between it and the goal it attacks, turning 40 for hundreds of cycles
    summary = await play_match(
        TeamSpec("krislet", 5, "TeamA"),
        TeamSpec("krislet", 5, "TeamB"),
        cycles=1200,
        fast=True,
        noise=True,
        out=tmp_path,
    )
    assert summary["cycles"] >= 1200 and summary["players"] and len(summary["players"]) == 10
    assert sum(summary["score"]) > 0
    logs = sorted(tmp_path.glob("*.lsf"))
    assert len(logs) == 10
    for log in logs:
        cases, s = read_cases(log)
        assert cases and s.malformed == 0
    mine, theirs = _mix(logs), _mix(real)

    def share(c: Counter[str], k: str) -> float:
        return c[k] / (c["dash"] + c["turn"] + c["kick"])

    assert abs(share(mine, "dash") - share(theirs, "dash")) < 0.1
    assert abs(share(mine, "turn") - share(theirs, "turn")) < 0.1
    assert 0 < share(mine, "kick") < 0.02
    sense_bodies = sum(summarise(p).messages["sense_body"] for p in logs)
    assert (mine["dash"] + mine["turn"] + mine["kick"]) / sense_bodies == pytest.approx(
        0.5, abs=0.03
    )


def _positions(log: Path, until: int | None = None) -> list[tuple[float, float]]:
    out = []
    for e in LogReader(log):
        if isinstance(e.item, See) and (until is None or e.item.scene.time < until):
            me = locate(e.item.scene)
            if me is not None:
                out.append((me[0], me[1]))
    return out


async def test_basic_agents_show_their_pattern(tmp_path: Path) -> None:
    summary = await play_match(
        TeamSpec("linerun", 1, "Line"),
        TeamSpec("chaseball", 2, "Chase"),
        cycles=400,
        fast=True,
        out=tmp_path,
    )
    assert summary["players"][0]["errors"] == 0
    # (the first half: at half time the referee puts a player of the other half on a random
    # spot of its own, as rcssserver does)
    line = _positions(tmp_path / "Line_1.lsf", until=200)[20:]
    assert len(line) > 100
    # along y = 0 (a chaser may bump it off course for a while) ...
    assert sum(abs(y) for _, y in line) / len(line) < 4.0
    assert max(abs(y) for _, y in line) < 15.0
    xs = [x for x, _ in line]
    assert max(xs) > 20 and min(xs) < -20  # ... from one end to the other
    # the chaser stays on the ball: after the first seconds it is seldom more than 5 m away
    ball = [
        next((o.distance for o in e.item.scene.objects if o.name == "b"), None)
        for e in LogReader(tmp_path / "Chase_1.lsf")
        if isinstance(e.item, See)
    ]
    later = sorted(d if d is not None else 99.0 for d in ball[len(ball) // 3 :])
    assert later[len(later) // 2] < 5.0


async def test_square_run_visits_four_corners(tmp_path: Path) -> None:
    await play_match(
        TeamSpec("squarerun", 1, "Sq"),
        TeamSpec("linerun", 1, "Line"),
        cycles=800,
        fast=True,
        out=tmp_path,
    )
    pts = _positions(tmp_path / "Sq_1.lsf")
    corners = [(-30.0, -15.0), (0.0, -15.0), (0.0, 15.0), (-30.0, 15.0)]
    for cx, cy in corners:
        assert min(math.hypot(x - cx, y - cy) for x, y in pts) < 4.0
