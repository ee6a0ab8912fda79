"""`understudy proxy record|shadow|play`: the agent proxy from the command line."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import typer

from understudy.cli.argv import NECK_HELP
from understudy.play.live import LatePolicy
from understudy.reuse.adaptation import Reuse
from understudy.reuse.selection import NeckReuse, Vote

app = typer.Typer(
    help="Record, shadow or play in a running match (the agent proxy).", no_args_is_help=True
)

Server = typer.Option("127.0.0.1:6000", "--server", help="rcssserver (or pitch) HOST:PORT")
Listen = typer.Option("127.0.0.1:6100", "--listen", help="where the players connect instead")
Out = typer.Option(None, "--out", help="one <Team>_<unum>.lsf per player here")
Retrieval = typer.Option("http://127.0.0.1:8000", "--retrieval", help="the retrieval service")
CaseBase = typer.Option(..., "--case-base", help="NAME, or a pattern such as Carleton_{unum}")
Weights = typer.Option(None, "--weights", help="a weight set's name, or seven numbers a,b,...")
Token = typer.Option(None, "--token", envvar="UNDERSTUDY_TOKEN", help="the team's API token")
K = typer.Option(5, "--k", help="neighbours per query")
ReuseOption = typer.Option(
    Reuse.ADAPTED,
    "--reuse",
    help="parameters carried over relative to the scene (adapted) or copied (verbatim, the paper)",
)
VoteOption = typer.Option(
    Vote.RANKED,
    "--vote",
    help="how the k neighbours' kinds count: by rank (nearer more), or majority (the paper)",
)
NeckOption = typer.Option(NeckReuse.VERBATIM, "--neck", help=NECK_HELP)
Stats = typer.Option(None, "--stats", help="write the JSON stats here at the end")
Every = typer.Option(10.0, "--report-every", help="seconds between progress lines")
ClientTimeout = typer.Option(30.0, "--client-timeout", help="a silent client's session closes")


def _run(**options: Any) -> None:
    from services.agent_proxy.app import run, run_process
    from services.agent_proxy.settings import ProxySettings

    try:
        settings = ProxySettings(**{k: v for k, v in options.items() if v is not None})
        if settings.mode != "record":
            from services.agent_proxy.app import case_base_namer

            case_base_namer(settings.case_base)
    except ValueError as e:
        raise typer.BadParameter(str(e)) from None
    result = run_process(run(settings))
    if settings.stats is None and "players" in result:
        typer.echo(json.dumps(result, indent=2))


@app.command("record")
def record(
    server: str = Server,
    listen: str = Listen,
    out: Path = typer.Option(..., "--out", help="one <Team>_<unum>.lsf per player here"),
    client_timeout: float = ClientTimeout,
) -> None:
    """A transparent LogServer: players connect to --listen, the server sees them as usual."""
    _run(mode="record", server=server, listen=listen, out=out, client_timeout_s=client_timeout)


@app.command("shadow")
def shadow(
    server: str = Server,
    listen: str = Listen,
    out: Path | None = Out,
    retrieval: str = Retrieval,
    case_base: str = CaseBase,
    weights: str | None = Weights,
    token: str | None = Token,
    k: int = K,
    reuse: Reuse = ReuseOption,
    vote: Vote = VoteOption,
    neck: NeckReuse = NeckOption,
    actions: str = typer.Option("kick,dash,turn", "--actions", help="the command kinds scored"),
    stats: Path | None = Stats,
    report_every: float = Every,
    client_timeout: float = ClientTimeout,
) -> None:
    """Record, and score the imitator's answer to every see against what the player did."""
    _run(
        mode="shadow",
        server=server,
        listen=listen,
        out=out,
        retrieval=retrieval,
        case_base=case_base,
        weights=weights,
        token=token,
        k=k,
        reuse=reuse,
        vote=vote,
        neck=neck,
        actions=actions,
        stats=stats,
        report_every_s=report_every,
        client_timeout_s=client_timeout,
    )


@app.command("play")
def play(
    server: str = Server,
    team: str = typer.Option(..., "--team"),
    players: int = typer.Option(11, "--players", help="how many imitators join"),
    goalie: bool = typer.Option(False, "--goalie", help="the first one is the goalie"),
    extras: bool = typer.Option(
        True,
        "--extras/--no-extras",
        help="send the answer's extras (neck, view, attention, say: a case base imported with"
        " --pairing answer) beside the body command in one datagram, or the body command alone",
    ),
    retrieval: str = Retrieval,
    case_base: str = CaseBase,
    weights: str | None = Weights,
    version: int = typer.Option(9, "--version", help="protocol version"),
    token: str | None = Token,
    k: int = K,
    reuse: Reuse = ReuseOption,
    vote: Vote = VoteOption,
    neck: NeckReuse = NeckOption,
    moves_from: str | None = typer.Option(
        None,
        "--moves-from",
        help="the originals' logs, e.g. logs/Carleton_{unum}.lsf.gz:"
        " each player's kick-off move (else a formation position)",
    ),
    log_dir: Path | None = typer.Option(None, "--log-dir", help="each imitator's .lsf"),
    margin_ms: float = typer.Option(10.0, "--margin-ms", help="kept free before the cycle ends"),
    query_timeout_ms: float = typer.Option(
        50.0, "--query-timeout-ms", help="a query's longest wait (real time)"
    ),
    late: LatePolicy = typer.Option(
        LatePolicy.SEND,
        "--late",
        help="real time: send an answer that lands in the next cycle, or the safe command",
    ),
    synch_budget_ms: float = typer.Option(
        40.0,
        "--synch-budget-ms",
        help="synch (fast) mode: the time a query has after"
        " the cycle starts; keep it under the server's think timeout",
    ),
    pace: str = typer.Option(
        "1",
        "--pace",
        help="at most one body command every N cycles, answering the latest see (1: every"
        " see), or auto: each player's original's pace, learned from its --moves-from log, else"
        " from its case base's logs",
    ),
    puppet: str | None = typer.Option(
        None,
        "--puppet",
        help="the original agent's command line with {host} {port} (and {team} {unum}), e.g."
        " 'understudy agent krislet --server {host}:{port}': one per imitator, fed what the"
        " imitator receives, its commands captured (never sent): live fidelity in --stats",
    ),
    puppet_logs: Path | None = typer.Option(
        None, "--puppet-logs", help="each puppet's output here (default: --log-dir)"
    ),
    aggregate: str | None = typer.Option(
        None,
        "--aggregate",
        help="with --puppet: the imitators' sees labelled with the puppets' answers, as .lsf"
        " logs for `understudy import`: a folder, or a pattern with {unum}",
    ),
    stats: Path | None = Stats,
    report_every: float = Every,
) -> None:
    """N imitating players join a match: for every see a retrieval query, a command in time."""
    if aggregate is not None and puppet is None:
        raise typer.BadParameter("--aggregate needs --puppet", param_hint="--aggregate")
    _run(
        mode="play",
        server=server,
        team=team,
        players=players,
        goalie=goalie,
        extras=extras,
        retrieval=retrieval,
        case_base=case_base,
        weights=weights,
        version=version,
        token=token,
        k=k,
        reuse=reuse,
        vote=vote,
        neck=neck,
        moves_from=moves_from,
        log_dir=log_dir,
        margin_ms=margin_ms,
        query_timeout_ms=query_timeout_ms,
        late=late,
        synch_budget_ms=synch_budget_ms,
        pace=pace,
        puppet=puppet,
        puppet_logs=puppet_logs,
        aggregate=aggregate,
        stats=stats,
        report_every_s=report_every,
    )
