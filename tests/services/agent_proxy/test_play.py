"""Play: imitators learned from Krislet logs against Krislets on the pitch, through a real
retrieval service process, which is killed mid-match and started again."""

from __future__ import annotations

import asyncio
import contextlib
import json
from collections.abc import AsyncIterator, Callable, Iterator
from pathlib import Path

import pytest

from services.agent_proxy.app import case_base_paces, planner
from services.agent_proxy.imitator import Imitator
from services.agent_proxy.retrieval import Retrieval
from services.agent_proxy.settings import ProxySettings
from tests.conftest import pitch_match
from tests.services.agent_proxy.support import (
    PATTERN,
    SYNCH_BUDGET_MS,
    THINK_TIMEOUT,
    WARM_SEE,
    RawClient,
    RetrievalProcess,
    joined_imitator,
    match_against_krislets,
    play_settings,
    retrieval_service,
    running_pitch,
)
from tests.waiting import until
from understudy.cases.lsf import LogReader
from understudy.play.agents import make_agent
from understudy.play.agents.runner import AgentRunner
from understudy.play.live import LatePolicy, Moves, Occasion, safe_command
from understudy.protocol import Command, See, parse_see

PLAYERS = 3
# The pitch, the players and the test share one event loop here, on a machine that may be
# busy, so the synch budget and the pitch's think timeout are generous (support's): in fast
# mode they only bound a stall. The figures that matter are measured in real time.
STATS_KEYS = {
    "team",
    "unum",
    "sees",
    "queries",
    "p50_ms",
    "p99_ms",
    "deadline_misses",
    "late_sent",
    "fallbacks",
    "actions",
}


@pytest.fixture
def service(tmp_path: Path, small_logs: list[Path]) -> Iterator[RetrievalProcess]:
    """A retrieval process with one case base per uniform number, from TeamA 1-3's logs."""
    with retrieval_service(tmp_path) as s:
        s.setup_team("imitators")
        for unum, log in enumerate(small_logs[:PLAYERS], 1):
            assert log.name == f"TeamA_{unum}.lsf.gz"
            s.case_base(PATTERN.format(unum=unum), [log], WARM_SEE, "Imitators")
        yield s


def settings_for(
    service: RetrievalProcess, port: int, logs: list[Path], tmp: Path
) -> ProxySettings:
    return play_settings(
        service, port, tmp, PLAYERS, moves_from=str(logs[0].parent / "TeamA_{unum}.lsf.gz")
    )


# Known flake under CPU load (about 1 run in 6 here): now and then the match never kicks off,
# one of the six players' joins not registering; the cause is not found yet, so it gets reruns.
@pytest.mark.flaky(reruns=2)
async def test_a_fast_half(
    service: RetrievalProcess, small_logs: list[Path], tmp_path: Path
) -> None:
    """Every see is answered by the service in time; the originals' moves before kick-off."""
    async with running_pitch(cycles=300, players=2 * PLAYERS, think_timeout=THINK_TIMEOUT) as pitch:
        settings = settings_for(service, pitch.port, small_logs, tmp_path)
        summary, result = await match_against_krislets(pitch, settings, PLAYERS)
    assert summary["finished"], {k: summary.get(k) for k in ("time", "cycles", "play_mode")}
    assert summary["teams"] == ["Imitators", "Krislets"]
    assert json.loads((tmp_path / "stats.json").read_text()) == result
    assert not result["internal_errors"] and result["play_mode"] == "time_over"
    assert sorted(p["unum"] for p in result["players"]) == [1, 2, 3]
    for p in result["players"]:
        assert set(p) >= STATS_KEYS
        assert p["sees"] > 100
        # a see with nothing in sight is not queried: the safe command answers it
        empty = p["fallback_reasons"].get("empty_see", 0)
        assert p["answered"] == p["sees"] == p["queries"] + empty
        # the pitch sends a see due after synch_offset (60 ms into the cycle) once the cycle's
        # (done)s are in, as rcssserver's synch mode does, so its answer lands in the next
        # cycle: at most one of a normal view's two see phases (0/50, 20/70, 30/80, 40/90)
        assert p["deadline_misses"] <= p["sees"] // 2 + 1, p
        assert p["fallbacks"] == empty, p["fallback_reasons"]
        assert p["p99_ms"] is not None  # a latency is measured; its size is a benchmark figure
        assert p["actions"]["move"] >= 2  # before each half's kick-off
        assert set(p["actions"]) <= {"move", "dash", "turn", "kick"}
        # the kick-off move is the original's, from its log
        original = next(
            e.item
            for e in LogReader(small_logs[p["unum"] - 1])
            if isinstance(e.item, Command) and e.item.kind == "move"
        )
        own = list(LogReader(tmp_path / "play" / f"Imitators_{p['unum']}.lsf"))
        moves = [e.item for e in own if isinstance(e.item, Command) and e.item.kind == "move"]
        assert moves[0] == original
        # every see is followed by its command before the next see
        after_see = None
        for e in own:
            if isinstance(e.item, See):
                assert after_see is not False
                after_see = False
            elif isinstance(e.item, Command) and e.item.kind in ("dash", "turn", "kick"):
                after_see = True


# Seen failing 4 times in about 14 runs while other test suites loaded the machine (2026-12-13),
# before and after the relay changes; which assertion was not recorded, so it gets reruns too.
@pytest.mark.flaky(reruns=2)
async def test_the_service_killed_mid_match(
    service: RetrievalProcess, small_logs: list[Path], tmp_path: Path
) -> None:
    """SIGKILL the service: fallbacks, in time; the match and the players go on; they recover
    when it comes back."""
    async with running_pitch(
        cycles=100_000, players=2 * PLAYERS, think_timeout=THINK_TIMEOUT
    ) as pitch:
        settings = settings_for(service, pitch.port, small_logs, tmp_path)
        retrieval = Retrieval.connect(service.url, service.token)
        assert await retrieval.warm()
        imitators = [
            Imitator(
                team="Imitators",
                server=("127.0.0.1", pitch.port),
                retrieval=retrieval,
                plan=planner(settings, lambda _: None),
                synch_budget_s=SYNCH_BUDGET_MS / 1000,
            )
            for _ in range(PLAYERS)
        ]
        tasks = []
        for im in imitators:
            tasks.append(asyncio.ensure_future(im.run()))
            await until(lambda: len(pitch.clients) == len(tasks))
        krislets = [
            AgentRunner(make_agent("krislet", seed=i), team="Krislets", port=pitch.port)
            for i in range(PLAYERS)
        ]
        opponents = [asyncio.ensure_future(k.run()) for k in krislets]
        match = asyncio.ensure_future(pitch.run())

        def served() -> list[int]:
            return [im.stats.answered - sum(im.stats.fallbacks.values()) for im in imitators]

        def failed() -> list[int]:
            return [sum(im.stats.fallbacks.values()) for im in imitators]

        await until(lambda: min(served()) >= 20)
        service.kill()
        at_kill = pitch.world.cycles
        await until(lambda: min(failed()) >= 20)
        assert not match.done() and pitch.world.cycles > at_kill
        before = served()
        await asyncio.to_thread(service.start)
        await until(lambda: min(s - b for s, b in zip(served(), before, strict=True)) >= 20)
        for im in imitators:
            im.stop()
        stats = await asyncio.gather(*tasks)
        for k in krislets:
            k.stop()
        await asyncio.gather(*opponents)
        pitch.stop()
        summary = await match
        await retrieval.close()
    assert not summary["internal_errors"]
    for im, s in zip(imitators, stats, strict=True):
        assert not im.internal_errors
        assert s.answered == s.sees
        assert s.deadline_misses <= s.sees // 2 + 1  # see test_a_fast_half
        assert set(s.fallbacks) <= {"unavailable", "transport", "timeout", "empty_see"}
        assert s.fallbacks["unavailable"] + s.fallbacks["transport"] >= 20
        # the players played on: commands for every see, the safe ones while it was down
        assert sum(v for k, v in s.actions.items() if k != "move") == s.answered


@contextlib.asynccontextmanager
async def joined_player(
    service: RetrievalProcess, late: LatePolicy = LatePolicy.SEND
) -> AsyncIterator[tuple[Imitator, RawClient, Retrieval]]:
    """One imitator of TeamA_1's case base, joined in play to a raw client as its server; it
    leaves on exit (its stats then final)."""
    retrieval = Retrieval.connect(service.url, service.token)
    assert await retrieval.warm()
    try:
        async with joined_imitator(retrieval, "TeamA_1", late=late) as (im, server):
            yield im, server, retrieval
    finally:
        await retrieval.close()


async def test_the_imitator_keeps_its_context(service: RetrievalProcess) -> None:
    """What the imitator sends with each query: its body sense, the play mode, the command it
    sent last and where it last saw the ball (the shadow's test checks the same tracker
    against the import)."""
    async with joined_player(service) as (im, server, _):
        port = ("127.0.0.1", server.port)
        body = "(sense_body 0 (view_mode high normal) (stamina 7000 1 0) (speed 0.3 4) "
        im.datagram_received(f"{body}(head_angle 10))".encode() + b"\x00", port)
        im.datagram_received(WARM_SEE.encode() + b"\x00", port)
        await until(lambda: im.stats.answered == 1)
        sent = im.context.last_action
        im.datagram_received(b"(see 1 ((f c) 5 -3))\x00", port)
        context = im.context.now()
    assert sent is not None and sent.kind in ("dash", "turn", "kick")
    assert context.play_mode == "play_on"
    assert context.body is not None and (context.body.stamina, context.body.speed) == (7000, 0.3)
    assert [(m.name, m.distance, m.age) for m in context.memory] == [
        ("b", 10.0, 1),
        ("g r", 40.0, 1),
    ]


async def test_sees_that_arrive_together_make_one_query(service: RetrievalProcess) -> None:
    """Two sees in one turn of the loop: the first is queried, the second finds the query out
    and gets the safe command (one query at a time at the service, as the stats say)."""
    async with joined_player(service) as (im, server, _):
        for _ in range(2):
            im.datagram_received(WARM_SEE.encode() + b"\x00", ("127.0.0.1", server.port))
        await until(lambda: im.stats.answered == 2)
    stats = im.stats
    assert stats.queries == 1 and dict(stats.fallbacks) == {"busy": 1}, stats.fallbacks
    assert not im.internal_errors


@pytest.mark.parametrize("late", list(LatePolicy))
async def test_an_answer_that_lands_in_the_next_cycle(
    service: RetrievalProcess, late: LatePolicy
) -> None:
    """A see with no time left in its cycle (a 5 ms step, a 10 ms margin), and the next cycle
    starts before the service can answer: `send` sends the service's answer late (late_sent,
    not a fallback), `fallback` the safe command (no_time) without asking."""
    async with joined_player(service, late) as (im, server, retrieval):
        expected = {
            LatePolicy.SEND: (
                await retrieval.answer("TeamA_1", WARM_SEE, "Imitators", "l", 5.0)
            ).command,
            LatePolicy.FALLBACK: safe_command(parse_see(WARM_SEE, "Imitators")),
        }[late]
        here = ("127.0.0.1", server.port)
        im.datagram_received(b"(server_param (simulator_step 5))\x00", here)
        # in one turn of the loop: the query cannot be answered before the next cycle starts
        for msg in ("(sense_body 1 (view_mode high normal))", WARM_SEE, "(sense_body 2)"):
            im.datagram_received(msg.encode() + b"\x00", here)
        await until(lambda: im.stats.answered == 1)
        sent, _ = await server.get()
    stats = im.stats
    assert sent.rstrip(b"\x00").decode() == expected.text()
    counts = (stats.queries, stats.deadline_misses, stats.late_sent, dict(stats.fallbacks))
    if late is LatePolicy.SEND:
        assert counts == (1, 1, 1, {})
    else:  # sent at once, in its cycle
        assert counts == (0, 0, 0, {"no_time": 1})
    assert stats.to_json()["late_sent"] == stats.late_sent
    assert not im.internal_errors


async def test_the_players_reuse_is_the_services_reuse_setting(
    service: RetrievalProcess, small_logs: list[Path]
) -> None:
    """`--reuse` reaches the service: each setting answers what `POST /retrieve` answers with
    it, and on sees with the ball off-centre the two differ (adapted turns follow this see)."""
    import httpx

    from understudy.cases.pairing import read_cases

    # another player's sees: the case base's own would find themselves, at distance 0
    sees = [c.see_text for c in read_cases(small_logs[-1])[0] if c.action.kind == "turn"][:30]
    name = PATTERN.format(unum=1)
    answers: dict[str, list[Command]] = {}
    for reuse in ("adapted", "verbatim"):
        retrieval = Retrieval.connect(service.url, service.token, k=1, reuse=reuse)
        try:
            got = [(await retrieval.answer(name, s, "Imitators", "l", 5.0)).command for s in sees]
        finally:
            await retrieval.close()
        for s, cmd in zip(sees, got, strict=True):
            r = httpx.post(
                service.url + "/retrieve",
                headers=service.headers,
                json={
                    "case_base": name,
                    "see": s,
                    "team": "Imitators",
                    "side": "l",
                    "k": 1,
                    "reuse": reuse,
                },
            )
            assert r.status_code == 200, r.text
            assert cmd.text() == r.json()["action"]["command"]
        answers[reuse] = got
    assert answers["adapted"] != answers["verbatim"]


async def test_the_imitator_moves_in_the_pauses_its_original_moved_in() -> None:
    """Krislet moves before the first kick-off alone; a formation player in every pause. The
    imitator follows its `Moves`: here none after a goal, one at half time."""
    spot = Command("move", (-14.0, 4.0))
    moves = Moves(Command("move", (-10.0, 0.0)), ((Occasion.AFTER_GOAL, None),))
    moves = Moves(moves.start, (*moves.later, (Occasion.HALF_TIME, spot)))
    retrieval = Retrieval.connect("http://127.0.0.1:9", "unused: no see is sent")
    try:
        async with joined_imitator(retrieval, "TeamA_1", moves=moves) as (im, server):
            here = ("127.0.0.1", server.port)
            for msg in (
                "(hear 40 referee goal_l_1)",
                "(hear 40 referee kick_off_r)",
                "(hear 50 referee half_time)",
                "(hear 50 referee before_kick_off)",
            ):
                im.datagram_received(msg.encode() + b"\x00", here)
            # the first move to come is the half time's: none went out after the goal
            data, _ = await server.get()
            assert data.rstrip(b"\x00").decode() == spot.text()
            assert im.stats.actions["move"] == 1
    finally:
        await retrieval.close()


BALL_ASIDE = "(see 2 ((b) 10 30) ((f c) 5 27) ((g r) 40 40))"
BALL_AHEAD = "(see 2 ((b) 10 0) ((f c) 5 -3) ((g r) 40 10))"


@contextlib.asynccontextmanager
async def paced_player(
    service: RetrievalProcess, pace: int = 2, steady: bool = False
) -> AsyncIterator[tuple[Imitator, Callable[[str], None], Callable[[], list[str]], Retrieval]]:
    """One imitator of TeamA_1's case base with a pace of 2 cycles (or `pace`, `steady`),
    joined to a raw client: a way to send it the server's messages, and the commands it has
    sent so far (no init, no move)."""
    retrieval = Retrieval.connect(service.url, service.token)
    assert await retrieval.warm()
    try:
        async with joined_imitator(retrieval, "TeamA_1", pace=pace, steady=steady) as (
            im,
            server,
        ):
            here = ("127.0.0.1", server.port)

            def send(msg: str) -> None:
                im.datagram_received(msg.encode() + b"\x00", here)

            def sent() -> list[str]:
                texts = [d.rstrip(b"\x00").decode() for d, _ in server.received]
                return [t for t in texts if not t.startswith(("(init", "(move"))]

            yield im, send, sent, retrieval
    finally:
        await retrieval.close()


async def test_a_paced_player_answers_its_latest_see_once_its_pace_allows(
    service: RetrievalProcess,
) -> None:
    """Real time, a pace of 2: every see waits for a cycle's start, as the original's timer
    decides then on its latest see; a later see replaces a held one (`paced`: the original
    leaves it unanswered), and the cycle after an answer answers nothing."""
    async with paced_player(service) as (im, send, sent, retrieval):
        send("(sense_body 1 (view_mode high normal))")
        send(WARM_SEE)
        assert im.stats.queries == 0  # held, not answered as it comes
        send("(sense_body 2)")
        await until(lambda: im.stats.answered == 1)
        send(BALL_ASIDE)
        send(BALL_AHEAD)
        send("(sense_body 3)")
        assert (im.stats.answered, im.stats.queries, im.stats.paced) == (1, 1, 1)
        send("(sense_body 4)")
        await until(lambda: im.stats.answered == 2)
        ahead = await retrieval.answer("TeamA_1", BALL_AHEAD, "Imitators", "l", 5.0)
        aside = await retrieval.answer("TeamA_1", BALL_ASIDE, "Imitators", "l", 5.0)
        commands = sent()
    assert ahead.command.text() != aside.command.text()  # the test tells the two apart
    assert len(commands) == 2 and commands[1] == ahead.command.text()
    assert im.stats.to_json()["pace"] == 2 and im.stats.to_json()["paced"] == 1
    assert not im.internal_errors


async def test_in_synch_mode_a_held_see_is_answered_at_the_think_of_its_cycle(
    service: RetrievalProcess,
) -> None:
    """Synch mode, a pace of 2: the see of the cycle after a command waits, and is answered at
    the `(think)` two cycles after that command, before its `(done)`: the cycle's sees are in
    by then, as a timer-driven original reads its latest see."""
    async with paced_player(service) as (im, send, sent, retrieval):
        send("(sense_body 1 (view_mode high normal))")
        send(WARM_SEE)
        send("(think)")
        await until(lambda: sent().count("(done)") == 1)
        send("(sense_body 2)")
        send(BALL_ASIDE)
        send("(think)")
        await until(lambda: sent().count("(done)") == 2)
        assert im.stats.answered == 1
        send("(sense_body 3)")
        send("(think)")
        await until(lambda: sent().count("(done)") == 3)
        aside = await retrieval.answer("TeamA_1", BALL_ASIDE, "Imitators", "l", 5.0)
        commands = sent()
    body = [c for c in commands if c != "(done)"]
    assert len(body) == 2 and body[1] == aside.command.text()
    # one body command every second cycle, each before its cycle's done
    assert [c == "(done)" for c in commands] == [False, True, True, False, True]
    assert im.stats.paced == 0 and not im.internal_errors


@pytest.mark.parametrize("steady", [True, False])
async def test_a_steady_player_acts_every_cycle_of_its_pace_on_its_latest_see(
    service: RetrievalProcess, steady: bool
) -> None:
    """Synch mode, a pace of 1 and a see every second cycle, as Pyrus2D plays protocol 18: a
    steady original (a timer) acts in the cycles between its sees too, and the imitator answers
    its latest see again there; a see-driven one answers its sees only."""
    async with paced_player(service, pace=1, steady=steady) as (im, send, sent, retrieval):
        for cycle in range(1, 5):
            send(f"(sense_body {cycle} (view_mode high normal))")
            if cycle % 2:
                send(BALL_AHEAD if cycle == 1 else BALL_ASIDE)
            send("(think)")
            await until(lambda n=cycle: sent().count("(done)") == n)  # type: ignore[misc]
        ahead = await retrieval.answer("TeamA_1", BALL_AHEAD, "Imitators", "l", 5.0)
        aside = await retrieval.answer("TeamA_1", BALL_ASIDE, "Imitators", "l", 5.0)
        commands = sent()
    body = [c for c in commands if c != "(done)"]
    if steady:
        assert body == [ahead.command.text()] * 2 + [aside.command.text()] * 2
        assert [c == "(done)" for c in commands] == [False, True] * 4
        assert im.stats.again == 2
    else:
        assert body == [ahead.command.text(), aside.command.text()]
        assert im.stats.again == 0
    assert not im.internal_errors


async def test_in_real_time_a_steady_player_answers_its_new_sees_only(
    service: RetrievalProcess,
) -> None:
    """Real time: a cycle's start cannot tell whether its see is still to come, so the latest
    see is not answered again there."""
    async with paced_player(service, pace=1, steady=True) as (im, send, sent, retrieval):
        send("(sense_body 1 (view_mode high normal))")
        send(BALL_AHEAD)
        await until(lambda: im.stats.answered == 1)
        send("(sense_body 2)")
        send("(sense_body 3)")
        send(BALL_ASIDE)
        await until(lambda: im.stats.answered == 2)
        aside = await retrieval.answer("TeamA_1", BALL_ASIDE, "Imitators", "l", 5.0)
        commands = sent()
    assert im.stats.again == 0 and commands[-1] == aside.command.text()
    assert not im.internal_errors


def test_a_pace_is_a_whole_number_of_cycles_or_auto() -> None:
    for bad in ("0", "1.5", "100", "fast"):
        with pytest.raises(ValueError, match="pace"):
            ProxySettings(mode="play", pace=bad)


def test_a_vote_is_ranked_or_majority() -> None:
    assert ProxySettings(mode="play", vote="majority").vote == "majority"
    with pytest.raises(ValueError, match="vote"):
        ProxySettings(mode="play", vote="loudest")


async def test_pace_auto_without_a_log_keeps_its_case_base_s_pace(
    service: RetrievalProcess,
) -> None:
    # the case bases of the built-in Krislet's logs: the service says their pace (2); one it
    # does not know leaves the player at every see
    settings = ProxySettings(mode="play", case_base=PATTERN, pace="auto")
    retrieval = Retrieval.connect(service.url, service.token)
    try:
        paces = await case_base_paces(settings, retrieval, [1, 2, 9])
        assert await retrieval.pace("no-such-base") is None
    finally:
        await retrieval.close()
    # the built-in Krislet acts on a timer: steady, every 2 cycles
    assert {n: (p.every, p.steady) for n, p in paces.items()} == {
        "TeamA_1": (2, True),
        "TeamA_2": (2, True),
    }
    said: list[str] = []
    plan = planner(settings, said.append, paces)
    assert (plan(1).pace, plan(1).steady, plan(9).pace, plan(9).steady) == (2, True, 1, False)
    assert "case base TeamA_1's logs" in said[0] and "every see" in said[1]


def test_pace_auto_learns_each_player_s_pace_from_its_log() -> None:
    # the project's recorded match: the built-in Krislet, on its 200 ms timer
    moves = str(pitch_match()[0]).replace("TeamA_1", "TeamA_{unum}")
    said: list[str] = []
    settings = ProxySettings(mode="play", case_base=PATTERN, pace="auto", moves_from=moves)
    plan = planner(settings, said.append)
    assert [plan(u).pace for u in (1, 2)] == [2, 2]
    assert plan(1) is plan(1)  # read once
    assert "player 1 keeps a pace of 2 cycle(s) (steady" in said[0]
    given = planner(ProxySettings(mode="play", case_base=PATTERN, pace="3"))(1)
    assert (given.pace, given.steady) == (3, False)


async def test_the_players_vote_is_the_services_vote_setting(
    service: RetrievalProcess, small_logs: list[Path]
) -> None:
    """`--vote` reaches the service: each setting answers what `POST /retrieve` answers with
    it, and on some of another player's sees the two votes of 5 neighbours differ."""
    import httpx

    from understudy.cases.pairing import read_cases

    sees = [c.see_text for c in read_cases(small_logs[-1])[0]][:1024]  # a batch's most
    name = PATTERN.format(unum=1)
    answers: dict[str, list[str]] = {}
    for vote in ("ranked", "majority"):
        r = httpx.post(
            service.url + "/retrieve/batch",
            headers=service.headers,
            json={
                "case_base": name,
                "k": 5,
                "vote": vote,
                "queries": [{"see": s, "team": "Imitators", "side": "l"} for s in sees],
            },
            timeout=60,
        )
        assert r.status_code == 200, r.text
        answers[vote] = [a["action"]["command"] for a in r.json()["results"]]
    differ = [i for i, (a, b) in enumerate(zip(*answers.values(), strict=True)) if a != b][:5]
    assert differ, "no see where the two votes differ: the check below would prove nothing"
    for vote in ("ranked", "majority"):
        retrieval = Retrieval.connect(service.url, service.token, k=5, vote=vote)
        try:
            for i in differ:
                got = (await retrieval.answer(name, sees[i], "Imitators", "l", 5.0)).command
                assert got.text() == answers[vote][i]
        finally:
            await retrieval.close()
