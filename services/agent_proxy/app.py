"""The agent proxy's lifecycle: build what a mode needs, run until stopped, report, write stats.

- record: a `RecordProxy` until SIGINT/SIGTERM (or `stop`).
- shadow: the same with a `Shadow` observer; its stats at the end.
- play: `players` imitators until the match is over or SIGINT/SIGTERM, which makes each send
  `(bye)`; then the stats.

Progress goes to stderr every `report_every_s` seconds (in record and shadow, a line of what
the limits on peers caught, when that changed); `--stats` gets one JSON object whose
`players` list has, per player, team, unum, sees, queries, p50_ms, p99_ms, deadline_misses,
late_sent (the service's answers sent after their cycle), fallbacks, actions (and for shadow
accuracy and per_action). In play with `--puppet`, each player has `live_fidelity`
(`understudy.play.fidelity`) and the object has the team's (`live_fidelity`, the players'
tallies together) and `puppets` (each program's pid, errors and aggregate log).
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import gc
import json
import signal
import sys
from collections.abc import Callable, Coroutine, Iterable, Mapping
from functools import partial
from pathlib import Path
from string import Formatter
from typing import Any, TypeVar

from services.agent_proxy.imitator import Imitator, PlayerPlan
from services.agent_proxy.puppet import Puppet
from services.agent_proxy.relay import PeerCounts, RecordProxy
from services.agent_proxy.retrieval import Retrieval, parse_weights_option
from services.agent_proxy.settings import ProxySettings, parse_addr
from services.agent_proxy.shadow import Shadow
from understudy.cases.pace import Pace, log_pace
from understudy.play.agents.runner import JOINED
from understudy.play.fidelity import LiveFidelity
from understudy.play.live import Moves, formation_move, original_moves

__all__ = ["aggregate_path", "case_base_namer", "planner", "run", "run_process"]


Say = Callable[[str], None]
T = TypeVar("T")


def _say(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def case_base_namer(pattern: str) -> Callable[[str, int], str]:
    """A case base per player from `NAME` or a pattern with `{unum}` (and `{team}`)."""
    fields = {f for _, f, _, _ in Formatter().parse(pattern) if f is not None}
    if not pattern or not fields <= {"unum", "team"}:
        raise ValueError(f"a case base is NAME or a pattern with {{unum}}/{{team}}: {pattern!r}")
    return lambda team, unum: pattern.format(team=team, unum=unum)


def aggregate_path(where: str, team: str, unum: int) -> Path:
    """A player's aggregate log: `where` with `{unum}`/`{team}` filled in, else
    `where/<team>_<unum>.lsf` (a folder).

    >>> aggregate_path("agg", "Understudy", 3).as_posix()
    'agg/Understudy_3.lsf'
    """
    fields = {f for _, f, _, _ in Formatter().parse(where) if f is not None}
    if fields:
        if not fields <= {"unum", "team"}:
            raise ValueError(f"an aggregate pattern names only {{unum}}/{{team}}: {where!r}")
        return Path(where.format(team=team, unum=unum))
    return Path(where) / f"{team}_{unum}.lsf"


def _puppet(settings: ProxySettings, unum: int) -> Puppet | None:
    if settings.puppet is None:
        return None
    logs = settings.puppet_logs or settings.log_dir
    return Puppet(
        settings.puppet,
        team=settings.team,
        unum=unum,
        log=logs / f"{settings.team}_{unum}.puppet.log" if logs is not None else None,
        aggregate=(
            partial(aggregate_path, settings.aggregate, settings.team)
            if settings.aggregate is not None
            else None
        ),
    )


def planner(
    settings: ProxySettings, say: Say = _say, paces: Mapping[str, Pace] | None = None
) -> Callable[[int], PlayerPlan]:
    """Each player's case base, moves and pace, from its uniform number (each worked out
    once): the moves its `--moves-from` log shows (`original_moves`), else its formation
    position in every pause. Under `--pace auto` the pace is learned from the player's
    `--moves-from` log, else it is its case base's in `paces` (what the service says its logs
    show), else 1."""
    name = case_base_namer(settings.case_base)
    auto = settings.pace == "auto"

    @functools.cache
    def plan(unum: int) -> PlayerPlan:
        moves = None
        case_base = name(settings.team, unum)
        pace = Pace(every=1 if auto else int(settings.pace))
        source = "no log: every see"
        if auto and paces is not None and case_base in paces:
            pace, source = paces[case_base], f"case base {case_base}'s logs"
        if settings.moves_from:
            path = Path(settings.moves_from.format(unum=unum, team=settings.team))
            if path.exists():
                moves = original_moves(path)
                if auto:
                    pace, source = log_pace([path]), str(path)
            if moves is None:
                say(f"no move in {path}; player {unum} takes its formation position")
        if auto:
            steady = (
                " (steady: in synch mode its latest see again if none came)" if pace.steady else ""
            )
            say(f"player {unum} keeps a pace of {pace.every} cycle(s){steady}, from {source}")
        return PlayerPlan(case_base, moves or Moves(formation_move(unum)), pace.every, pace.steady)

    return plan


async def case_base_paces(
    settings: ProxySettings, retrieval: Retrieval, unums: Iterable[int]
) -> dict[str, Pace]:
    """What the service says of the players' case bases' paces (`--pace auto` without a log);
    the ones it does not say are left out."""
    name = case_base_namer(settings.case_base)
    paces = {}
    for case_base in dict.fromkeys(name(settings.team, u) for u in unums):
        pace = await retrieval.pace(case_base)
        if pace is not None:
            paces[case_base] = pace
    return paces


def run_process(main: Coroutine[Any, Any, T]) -> T:
    """`main` as the whole life of a process that relays datagrams: uvloop when it is installed
    (it comes with uvicorn[standard]), and the start-up heap out of the collector's way."""
    # What the imports built (some 180,000 objects) lives as long as the process: frozen, a
    # full collection during a match walks only what the match made, not ~100 ms of start-up.
    gc.collect()
    gc.freeze()
    try:
        import uvloop
    except ImportError:
        return asyncio.run(main)
    return uvloop.run(main)


def _install_signals(stop: Callable[[], None]) -> None:
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        with contextlib.suppress(NotImplementedError, RuntimeError, ValueError):
            loop.add_signal_handler(sig, stop)


def _line(p: dict[str, Any]) -> str:
    acc = f" accuracy {p['accuracy']:.3f} F {p['global_f']:.3f}" if "accuracy" in p else ""
    p99 = "-" if p["p99_ms"] is None else f"{p['p99_ms']:.1f}"
    return (
        f"  {p['team']}_{p['unum']}: sees {p['sees']} queries {p['queries']} p99 {p99} ms "
        f"misses {p['deadline_misses']} late sent {p['late_sent']} fallbacks {p['fallbacks']}{acc}"
    )


async def _report(every: float, players: Callable[[], list[dict[str, Any]]], say: Say) -> None:
    while True:
        await asyncio.sleep(every)
        for p in players():
            say(_line(p))


def _peers_line(c: PeerCounts) -> str:
    """What the record proxy's limits on peers caught, in one line."""
    return (
        f"  peers: {c.peers_seen} seen, evicted {c.unidentified_evicted} unidentified "
        f"{c.unverified_evicted} unverified; datagrams refused {c.refused_datagrams}, "
        f"dropped {c.dropped_before_answer} before the server answered "
        f"{c.dropped_waiting} waiting {c.dropped_withheld} withheld, withheld "
        f"{c.withheld_datagrams}, unlogged {c.unlogged_datagrams}; unidentified logs "
        f"{c.unidentified_logs} ({c.unidentified_log_bytes} B) dropped "
        f"{c.unidentified_logs_dropped}; held {c.held_bytes} B (peak {c.held_bytes_peak} B)"
    )


async def _report_peers(every: float, counts: PeerCounts, say: Say) -> None:
    """`_peers_line` every `every` seconds when something other than the bytes held changed."""
    said: dict[str, int] = {}
    while True:
        await asyncio.sleep(every)
        now = {k: v for k, v in counts.to_json().items() if not k.startswith("held_bytes")}
        if now != said and any(v for k, v in now.items() if k != "peers_seen"):
            say(_peers_line(counts))
            said = now


async def run(
    settings: ProxySettings,
    *,
    stop: asyncio.Event | None = None,
    ready: Callable[[int], None] | None = None,
    say: Say = _say,
    signals: bool = True,
) -> dict[str, Any]:
    """Run one mode until it ends or `stop` is set; the stats (also written to `stats`)."""
    stop = stop or asyncio.Event()
    if signals:
        _install_signals(stop.set)
    if settings.mode == "play":
        result = await _play(settings, stop, ready, say)
    else:
        result = await _relay(settings, stop, ready, say)
    if settings.stats is not None:
        settings.stats.parent.mkdir(parents=True, exist_ok=True)
        settings.stats.write_text(json.dumps(result, indent=2))
    return result


def _retrieval(settings: ProxySettings) -> Retrieval:
    token = settings.token.get_secret_value() if settings.token is not None else None
    return Retrieval.connect(
        settings.retrieval,
        token,
        k=settings.k,
        weights=parse_weights_option(settings.weights),
        reuse=settings.reuse,
        vote=settings.vote,
        neck=settings.neck,
    )


async def _relay(
    settings: ProxySettings, stop: asyncio.Event, ready: Callable[[int], None] | None, say: Say
) -> dict[str, Any]:
    retrieval = _retrieval(settings) if settings.mode == "shadow" else None
    shadow = None
    if retrieval is not None:
        if not await retrieval.warm():
            say(f"the retrieval service at {settings.retrieval} does not answer")
        kinds = [k.strip() for k in settings.actions.split(",") if k.strip()] or None
        shadow = Shadow(retrieval, case_base_namer(settings.case_base), kinds=kinds)
    proxy = RecordProxy(
        parse_addr(settings.server),
        listen=parse_addr(settings.listen),
        out=settings.out,
        observer=shadow,
        client_timeout=settings.client_timeout_s,
        limits=settings.peer_limits(),
    )
    port = await proxy.start()
    say(
        f"{settings.mode}: listening on {settings.listen.rpartition(':')[0]}:{port}, "
        f"relaying to {settings.server}"
    )
    if ready is not None:
        ready(port)
    reporters = [asyncio.ensure_future(_report_peers(settings.report_every_s, proxy.counts, say))]
    if shadow is not None:
        reporters.append(
            asyncio.ensure_future(
                _report(settings.report_every_s, lambda: [p.to_json() for p in shadow.order], say)
            )
        )
    try:
        await stop.wait()
    finally:
        for reporter in reporters:
            reporter.cancel()
        proxy.close()
        say(_peers_line(proxy.counts))
        if shadow is not None:
            await shadow.drain()
        if retrieval is not None:
            await retrieval.close()
    result: dict[str, Any] = {"mode": settings.mode, "proxy": proxy.summary()}
    if shadow is not None:
        result["players"] = shadow.to_json()["players"]
        for p in result["players"]:
            say(_line(p))
    return result


async def _play(
    settings: ProxySettings, stop: asyncio.Event, ready: Callable[[int], None] | None, say: Say
) -> dict[str, Any]:
    retrieval = _retrieval(settings)
    if not await retrieval.warm():
        say(
            f"the retrieval service at {settings.retrieval} does not answer; the players "
            "start anyway and fall back until it does"
        )
    unums = range(1, settings.players + 1)
    paces = await case_base_paces(settings, retrieval, unums) if settings.pace == "auto" else {}
    plan = planner(settings, say, paces)
    for unum in unums:
        plan(unum)  # the logs are read before the match, not in the middle of a join
    server = parse_addr(settings.server)
    imitators = [
        Imitator(
            team=settings.team,
            server=server,
            retrieval=retrieval,
            plan=plan,
            version=settings.version,
            goalie=settings.goalie and i == 0,
            extras=settings.extras,
            margin_s=settings.margin_ms / 1000,
            synch_budget_s=settings.synch_budget_ms / 1000,
            query_timeout_s=settings.query_timeout_ms / 1000,
            late=settings.late,
            join_timeout=settings.join_timeout_s,
            log=settings.log_dir / f"{settings.team}_{i + 1}.lsf" if settings.log_dir else None,
            puppet=_puppet(settings, i + 1),
        )
        for i in range(settings.players)
    ]
    # the puppets start together (a program takes seconds), then the players join in order
    puppets = [im.puppet for im in imitators if im.puppet is not None]
    await asyncio.gather(*(p.start(settings.join_timeout_s) for p in puppets))
    for pup in puppets:
        if pup.error is not None:
            say(f"puppet {pup.unum}: {pup.error}; its player plays without one")
        elif pup.version is not None and pup.version != settings.version:
            say(
                f"puppet {pup.unum} asked for protocol {pup.version:g}; it gets the player's "
                f"messages, in version {settings.version} (--version)"
            )
    tasks = []
    for im in imitators:
        tasks.append(asyncio.ensure_future(im.run()))
        await asyncio.sleep(0.02)  # join in order, so the n-th imitator is likely unum n
    if ready is not None:
        ready(server[1])

    async def all_joined() -> None:
        await asyncio.gather(*(im.joined.wait() for im in imitators))
        say(f"play: {len(imitators)} {JOINED}")

    joined = asyncio.ensure_future(all_joined())
    reporter = asyncio.ensure_future(
        _report(settings.report_every_s, lambda: [im.stats.to_json() for im in imitators], say)
    )
    stopper = asyncio.ensure_future(stop.wait())
    everyone: asyncio.Future[Any] = asyncio.gather(*tasks)
    try:
        await asyncio.wait([everyone, stopper], return_when=asyncio.FIRST_COMPLETED)
        for im in imitators:
            im.stop()
        await asyncio.gather(*tasks, return_exceptions=True)
    finally:
        stopper.cancel()
        reporter.cancel()
        joined.cancel()
        await retrieval.close()
    players = [im.stats.to_json() for im in imitators]
    for p in players:
        say(_line(p))
    first = imitators[0]
    fidelity: dict[str, Any] = {}
    if puppets:
        fidelity = {
            "live_fidelity": LiveFidelity.combined(p.fidelity for p in puppets).to_json(),
            "puppets": [p.to_json() for p in puppets],
        }
        f = fidelity["live_fidelity"]
        fell = f["by_source"]["fallback"]
        say(
            f"live fidelity against the puppets: kind {f['kind']} kind+params "
            f"{f['kind_params']} over {f['paired']} sees ({f['original_silent']} unanswered); "
            f"{fell['count']} of them answered by the safe command (kind {fell['kind']})"
        )
    return {
        "mode": "play",
        "team": settings.team,
        "side": first.side,
        "score": first.state.score,
        "play_mode": first.state.play_mode,
        "refused": [im.refused for im in imitators if im.refused],
        "internal_errors": [e for im in imitators for e in im.internal_errors][:10],
        "players": players,
        **fidelity,
    }
