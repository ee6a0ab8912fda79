"""`understudy pitch`, `agent` and `match`: the practice pitch and its players."""

from __future__ import annotations

import asyncio
import json
import signal
import sys
from pathlib import Path

import typer

from understudy.pitch.params import ServerParams
from understudy.pitch.server import PitchServer
from understudy.pitch.world import World
from understudy.play.agents import AGENTS, make_agent
from understudy.play.agents.runner import JOINED, AgentRunner
from understudy.play.match import parse_team_spec, play_match

__all__ = ["agent", "match", "pitch"]


def pitch(
    port: int = typer.Option(6000, help="the player port (0: a free one, printed)"),
    host: str = typer.Option("127.0.0.1", help="address to bind"),
    fast: bool = typer.Option(False, "--fast", help="synch mode: a cycle as soon as all are done"),
    think_timeout: float = typer.Option(
        0.1,
        min=0.001,
        max=60.0,
        help="with --fast, the seconds a cycle waits for every (done) (rcssserver's: 1.25)",
    ),
    cycles: int = typer.Option(6000, help="match length in cycles (two halves)"),
    players: int = typer.Option(0, help="kick off as soon as this many players joined"),
    noise: bool = typer.Option(False, "--noise", help="the server's random choices and noise"),
    summary: Path | None = typer.Option(None, help="write the JSON summary here at the end"),
    game_log: Path | None = typer.Option(
        None, "--game-log", help="write the server's .rcg and .rcl into this folder"
    ),
) -> None:
    """Serve an rcssserver-compatible match until it ends or is stopped (Ctrl-C)."""

    async def serve() -> dict[str, object]:
        world = World(ServerParams(half_time=cycles / 20.0), expected_players=players or None)
        server = PitchServer(
            world,
            host=host,
            port=port,
            fast=fast,
            think_timeout=think_timeout,
            noise=noise,
            game_log=game_log,
        )
        bound = await server.start()
        typer.echo(f"pitch listening on {host}:{bound}", err=True)
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, server.stop)
        try:
            result = await server.run()
            if server.gave_up is not None:
                typer.echo(f"pitch: match ended early: {server.gave_up}", err=True)
        finally:
            server.close()
        if server.game_logs is not None:
            result["game_logs"] = server.game_logs
        return result

    result = asyncio.run(serve())
    text = json.dumps(result, indent=2)
    if summary is not None:
        summary.write_text(text)
    typer.echo(text)


def agent(
    name: str = typer.Argument(..., help=f"one of: {', '.join(sorted(AGENTS))}"),
    server: str = typer.Option("127.0.0.1:6000", help="host:port of the pitch or rcssserver"),
    team: str = typer.Option("Understudy", help="team name"),
    num: int = typer.Option(1, help="how many players of this agent to start"),
    version: int = typer.Option(9, help="protocol version"),
    log_dir: Path | None = typer.Option(None, help="write one .lsf per player here"),
    seed: int = typer.Option(0, help="seed for agents that draw random numbers"),
    hold: bool = typer.Option(
        False,
        "--hold",
        help="start, then join only once a line (or the end) comes on standard input: a harness"
        " lets both teams join together, so that neither waits longer for the kick-off",
    ),
) -> None:
    """Play reference agents against a pitch or a real rcssserver, unchanged; says "N players
    joined" on stderr once all have."""
    host, _, port_text = server.rpartition(":")
    try:
        policies = [make_agent(name, seed=seed + i) for i in range(num)]
        port = int(port_text)
    except (KeyError, ValueError) as e:
        raise typer.BadParameter(str(e)) from e

    async def play() -> list[dict[str, object]]:
        runners = [
            AgentRunner(
                p,
                team=team,
                host=host or "127.0.0.1",
                port=port,
                version=version,
                log=log_dir / f"{team}_{i + 1}.lsf" if log_dir else None,
            )
            for i, p in enumerate(policies)
        ]
        if hold:
            await asyncio.to_thread(sys.stdin.readline)

        async def announce() -> None:
            await asyncio.gather(*(r.joined.wait() for r in runners))
            print(f"agent: {len(runners)} {JOINED}", file=sys.stderr, flush=True)

        announcer = asyncio.ensure_future(announce())
        results = await asyncio.gather(*(r.run() for r in runners))
        announcer.cancel()  # a player refused at init never joins
        return [vars(r) for r in results]

    typer.echo(json.dumps(asyncio.run(play()), indent=2))


def match(
    left: str = typer.Option("krislet:5", help="AGENT:COUNT for the left team"),
    right: str = typer.Option("krislet:5", help="AGENT:COUNT for the right team"),
    left_team: str = typer.Option("TeamA", help="the left team's name"),
    right_team: str = typer.Option("TeamB", help="the right team's name"),
    cycles: int = typer.Option(6000, help="match length in cycles (two halves)"),
    fast: bool = typer.Option(False, "--fast", help="synch mode: no waiting for the clock"),
    out: Path | None = typer.Option(None, help="directory for the .lsf logs and summary.json"),
    version: int = typer.Option(9, help="protocol version the agents speak"),
    seed: int = typer.Option(0, help="seed for the agents and the server's noise"),
    noise: bool = typer.Option(
        True, "--noise/--no-noise", help="the server's movement noise and random choices"
    ),
    as_json: bool = typer.Option(False, "--json", help="print the summary object"),
    client_logs: bool = typer.Option(
        False, "--client-logs", help="log on the client side instead of through the record proxy"
    ),
    game_log: Path | None = typer.Option(
        None, "--game-log", help="the pitch writes the server's .rcg and .rcl into this folder"
    ),
) -> None:
    """Start a pitch and both teams, play, write one .lsf per player and the summary.

    The logs are recorded through the record proxy (`understudy proxy record`) between the
    players and the pitch, as a LogServer would write them."""
    try:
        specs = parse_team_spec(left, left_team), parse_team_spec(right, right_team)
        for s in specs:
            make_agent(s.agent)
    except (KeyError, ValueError) as e:
        raise typer.BadParameter(str(e)) from e
    relay = None
    if out is not None and not client_logs:
        from services.agent_proxy.relay import RecordProxy

        def relay(port: int) -> RecordProxy:
            return RecordProxy(("127.0.0.1", port), listen=("127.0.0.1", 0), out=out)

    summary = asyncio.run(
        play_match(
            *specs,
            cycles=cycles,
            fast=fast,
            out=out,
            version=version,
            seed=seed,
            noise=noise,
            relay=relay,
            game_log=game_log,
        )
    )
    if as_json:
        typer.echo(json.dumps(summary, indent=2))
        return
    score = summary["score"]
    typer.echo(f"{left_team} {score[0]} - {score[1]} {right_team} after {summary['cycles']} cycles")
    for p in summary["players"]:
        typer.echo(
            f"  {p['team']} {p['unum']} ({p['side']}): {p['commands']} "
            f"errors {p['errors']}  {p['log'] or ''}"
        )
    if summary.get("game_logs"):
        typer.echo(f"  game logs: {summary['game_logs']['rcg']} {summary['game_logs']['rcl']}")
