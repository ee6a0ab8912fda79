"""`understudy bench ...`: benchmarks that print figures next to a plain reference."""

from __future__ import annotations

import json
import os
import re
from collections.abc import Callable
from enum import StrEnum
from pathlib import Path
from typing import Any

import typer
from rich.console import Console
from rich.table import Table

from understudy.cases.pairing import Pairing
from understudy.cli.argv import NECK_HELP, PRESENCE_HELP
from understudy.cli.progress import progress
from understudy.play.live import LatePolicy
from understudy.retrieve.similarity import Matching, PairCost, Presence, Similarity
from understudy.retrieve.weights import Weights
from understudy.reuse.adaptation import Reuse
from understudy.reuse.selection import NeckReuse, Vote

app = typer.Typer(help="Benchmarks (figures, never assertions).", no_args_is_help=True)

MIB_TO_MB = (1 << 20) / 1e6

# the shared Krislet logs beside the repository, the default data of the benchmarks
_DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "krislet-classic"


def _sizes(text: str) -> list[int]:
    try:
        sizes = [int(s.replace("_", "")) for s in text.split(",") if s.strip()]
    except ValueError:
        raise typer.BadParameter(f"sizes: comma-separated integers, not {text!r}") from None
    if not sizes or min(sizes) < 1:
        raise typer.BadParameter("sizes must be positive")
    return sizes


@app.command("retrieval")
def retrieval(
    sizes: str = typer.Option("10000,100000,1000000", help="case-base sizes, comma-separated"),
    queries: int = typer.Option(200, min=1, help="single queries per size and weight setting"),
    data: Path = typer.Option(_DATA, help="the Krislet logs (game1..3 folders)"),
    seed: int = typer.Option(0, help="seed for the jitter and the query sample"),
    pair: PairCost = typer.Option(Similarity().pair, help="a matched pair's cost"),
    presence: Presence = typer.Option(Similarity().presence, help=PRESENCE_HELP),
    as_json: bool = typer.Option(False, "--json", help="print one JSON list"),
) -> None:
    """k=1 greedy retrieval on case bases built from the real logs (game1-2; repeated with small
    jitter to reach a size), queried with held-out sees (game3), on one core; the reference
    similarity's µs per case is measured in the same run."""
    from understudy.benchmarks.retrieval import (
        WEIGHT_SETTINGS,
        load_cases,
        numpy_index_us_per_case,
        pin_to_one_core,
        run_retrieval,
    )

    wanted = _sizes(sizes)
    base_logs = sorted(data.glob("game[12]/*.lsf.gz"))
    query_logs = sorted(data.glob("game3/*.lsf.gz"))[:2]
    if not base_logs or not query_logs:
        raise typer.BadParameter(f"no Krislet logs under {data} (game1, game2, game3 folders)")
    err = Console(stderr=True, quiet=as_json)
    core = pin_to_one_core()
    with progress(as_json) as bar:
        stage = bar.add_task(
            f"pinned to core {core}; reading {len(base_logs)} + {len(query_logs)} logs", total=None
        )
        base = load_cases(base_logs)
        held = load_cases(query_logs)
        held_out = [c.scene for c in held]

        def say(m: str) -> None:
            err.print(m)
            bar.update(stage, description=m)

        sim = Similarity(matching=Matching.GREEDY, pair=pair, presence=presence)
        results = run_retrieval(
            base, held_out, wanted, queries=queries, seed=seed, similarity=sim, progress=say,
            query_contexts=[c.context for c in held],
        )  # fmt: skip
        bar.update(stage, description="the plain NumPy index, for comparison")
        plain = numpy_index_us_per_case(base, held_out, WEIGHT_SETTINGS["all"])
    err.print(
        f"the plain NumPy index (understudy.retrieve.index_numpy), 10,000 cases: "
        f"{plain:.3f} µs/case"
    )
    if as_json:
        typer.echo(json.dumps([r.to_json() for r in results], indent=2))
        return
    table = Table(
        "cases", "weights", "p50 ms", "p99 ms", "µs/case", "reference µs/case", "speed-up",
        "CPU p50 ms", "full scan µs/case", "7 terms µs/case", "live after cheap", "B/case",
        "verbatim µs", "adapted µs", "adapting adds",
        title=f"k=1 greedy retrieval, one core ({len(base):,} real cases, {queries} queries)",
    )  # fmt: skip
    for r in results:
        table.add_row(
            f"{r.size:,}",
            r.weights,
            f"{r.p50_ms:.2f}",
            f"{r.p99_ms:.2f}",
            f"{r.us_per_case:.4f}",
            f"{r.reference_us_per_case:.1f}",
            f"{r.reference_us_per_case / r.us_per_case:,.0f}×",
            f"{r.cpu_p50_ms:.2f}",
            f"{r.full_scan_us_per_case:.4f}",
            f"{r.all_types_us_per_case:.4f}",
            f"{r.live_after_cheap_terms:.1%}",
            f"{r.bytes_per_case:.0f}",
            f"{r.select_verbatim_us:.1f}",
            f"{r.select_adapted_us:.1f}",
            f"{r.adaptation_adds:.1%}",
        )
    Console(width=240).print(table)


def _default(games: str) -> list[Path]:
    return sorted(p for g in games for p in (_DATA / f"game{g}").glob("*.lsf.gz"))


@app.command("ga")
def ga(
    train: list[Path] | None = typer.Option(
        None,
        exists=True,
        dir_okay=False,
        help="training logs (default: shared Krislet game1, game2)",
    ),
    test: list[Path] | None = typer.Option(
        None, exists=True, dir_okay=False, help="test logs (default: shared Krislet game3)"
    ),
    base: int = typer.Option(350, min=1),
    validation: int = typer.Option(3000, min=1),
    test_size: int = typer.Option(3000, "--test-size", min=1),
    population: int = typer.Option(50, min=2),
    generations: int = typer.Option(1000, min=1),
    direct_generations: int = typer.Option(2, min=1, help="generations of the direct GA"),
    direct_cases: int = typer.Option(100, min=1, help="validation cases the direct GA scores"),
    seed: int = typer.Option(0),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Time the full protocol (350/3,000, population 50, 1,000 generations) end to end."""
    train = train or _default("12")
    test = test or _default("3")
    if not train or not test:
        raise typer.BadParameter("no logs: give --train and --test (shared Krislet logs absent)")
    from understudy.benchmarks.ga import run_ga_bench

    with progress(as_json) as bar:
        task = bar.add_task("reading the logs", total=None)
        try:
            out = run_ga_bench(
                train,
                test,
                base=base,
                validation=validation,
                test_size=test_size,
                population=population,
                generations=generations,
                direct_generations=direct_generations,
                direct_cases=direct_cases,
                seed=seed,
                stage=lambda what, total: bar.update(task, description=what, total=total),
                generation=lambda done: bar.update(task, completed=done),
            )
        except ValueError as e:
            raise typer.BadParameter(str(e)) from None
    if out["malformed_lines"]:
        typer.echo(f"{out['malformed_lines']} malformed lines skipped in the logs", err=True)
    if as_json:
        typer.echo(json.dumps(out, indent=2))
        return
    s = out["stages_s"]
    typer.echo(
        f"full protocol {out['full_protocol_s']:.1f} s (tensor {s['tensor']:.1f}, prepare "
        f"{s['prepare']:.2f}, GA {s['ga']:.1f}, test {s['test']:.1f}; logs read in "
        f"{out['load_logs_s']:.1f} s)\n"
        f"per generation: batched {out['batched_s_per_generation'] * 1e3:.1f} ms, direct "
        f"{out['direct_s_per_generation']:.1f} s (measured on {out['direct_measured']['cases']} "
        f"cases), ratio {out['speedup']:.0f}x\n"
        f"learned {Weights.from_mapping(out['weights'])} -> test accuracy "
        f"{out['test_accuracy']:.4f}, global F {out['test_global_f']:.4f}"
    )


@app.command("serve")
def serve(
    cases: int = typer.Option(100_000, help="cases in the served case base"),
    seconds: float = typer.Option(10.0, help="length of each load phase"),
    clients: int = typer.Option(22, help="concurrent keep-alive clients (one match: 22)"),
    rate: float = typer.Option(10.0, help="requests per second per client in the match load"),
    workers: int | None = typer.Option(
        None, min=1, help="server processes [default: one per core]"
    ),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """A real uvicorn process, a case base from the shared logs, and an HTTP load generator:
    first a match's load (clients × rate), then as fast as it goes."""
    from understudy.benchmarks.serve import run_bench

    with progress(as_json) as bar:
        stage = bar.add_task(f"a {cases:,}-case base, then {clients} clients", total=None)
        result = run_bench(
            cases=cases,
            seconds=seconds,
            clients=clients,
            rate=rate,
            workers=workers,
            log=lambda m: bar.update(stage, description=m),
        )
    if as_json:
        typer.echo(json.dumps(result))
        return
    for phase in ("one_match", "max"):
        p = result[phase]
        floor = p.get("machine_wakeup") or {}
        typer.echo(
            f"{phase}: p50 {p['p50_ms']:.2f} ms, p99 {p['p99_ms']:.2f} ms, "
            f"{p['rps']:.0f} req/s, {p['errors']} errors; server CPU "
            f"{p['server_cpu_ms_per_request'] or 0:.2f} ms a request; a sleeping "
            f"process woke p99 {floor.get('p99_ms', float('nan')):.2f} ms late meanwhile"
        )
    typer.echo(f"cases: {result['cases']}, workers: {result['workers']}")


@app.command("import")
def import_speed(
    logs: list[Path] = typer.Argument(..., exists=True, dir_okay=False),
    url: str | None = typer.Option(None, "--database-url"),
    as_json: bool = typer.Option(False, "--json"),
) -> None:
    """Cases per second into the database: parsing, the bulk insert, and a plain reference."""
    import asyncio

    from understudy.benchmarks.importing import bench_import
    from understudy.cli.store import database_url
    from understudy.store.engine import migrate

    db = database_url(url)
    migrate(db)
    result = asyncio.run(bench_import(db, logs))
    if as_json:
        typer.echo(json.dumps(result))
        return
    typer.echo(
        f"{result['database']}: {result['cases']} cases; parse "
        f"{result['parse_cases_per_s']:,.0f}/s, bulk insert "
        f"{result['insert_cases_per_s']:,.0f}/s, reference insert "
        f"{result['reference_insert_cases_per_s']:,.0f}/s"
    )


@app.command("parse")
def parse(
    logs: list[Path] = typer.Argument(None, help="logs to read sees from (default: game1)"),
    limit: int = typer.Option(20000, min=1, help="sees to parse"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """See messages parsed per second on one core: the fast parser against the reference."""
    from understudy.benchmarks.parse import run_parse_bench
    from understudy.benchmarks.retrieval import pin_to_one_core

    paths = logs or sorted((_DATA / "game1").glob("*.lsf.gz"))
    if not paths:
        raise typer.BadParameter(f"no logs given and none under {_DATA / 'game1'}")
    pin_to_one_core()
    r = run_parse_bench(paths, limit=limit)
    if as_json:
        typer.echo(json.dumps(r.to_json()))
        return
    typer.echo(
        f"{r.sees} sees ({r.objects_per_see:.1f} objects each): {r.sees_per_s:,.0f} sees/s, "
        f"reference parser {r.reference_sees_per_s:,.0f} sees/s "
        f"({r.sees_per_s / r.reference_sees_per_s:.1f}x)"
    )


def _progress(as_json: bool) -> Callable[[str], None]:
    """Where a match benchmark's progress lines go: stderr, or nowhere under --json."""
    return (lambda _: None) if as_json else (lambda m: typer.echo(m, err=True))


def _emit(result: dict[str, Any], out: Path | None) -> None:
    """A match benchmark's JSON result: on stdout, and in `out` when given."""
    text = json.dumps(result, indent=2)
    if out is not None:
        out.write_text(text)
    typer.echo(text)


def _krislet_weights(weights: str) -> Weights:
    """`--weights`: expert (Krislet's), equal, or seven (or twelve) numbers."""
    from understudy.learn.expert import expert_weights

    w = {"expert": expert_weights("krislet"), "equal": Weights.equal()}.get(weights)
    try:
        return w if w is not None else Weights.parse(weights)
    except ValueError as e:
        raise typer.BadParameter(str(e), param_hint="--weights") from None


class Bases(StrEnum):
    """`bench play --bases` (`understudy.benchmarks.play.BASES`)."""

    PLAYER = "player"
    TEAM = "team"


@app.command("play")
def play(
    players: int = typer.Option(5, help="imitators, and Krislets on the other side"),
    cycles: int = typer.Option(6000, help="match length in cycles of 100 ms (6000: a full match)"),
    cases: int | None = typer.Option(None, help="repeat each case base to this many cases"),
    baseline: bool = typer.Option(True, help="also play the original Krislet team"),
    weights: str = typer.Option(
        "expert",
        help="the imitators' weights: expert (Krislet's), equal, or seven numbers a,b,... (twelve"
        " with the context features', as `understudy sweep` writes them)",
    ),
    matches: int = typer.Option(1, min=1, help="matches of each team (noise and seeds vary)"),
    fast: bool = typer.Option(False, "--fast", help="synch mode: no waiting for the clock"),
    puppet: bool = typer.Option(
        True, help="each imitator's puppet, the built-in Krislet: live fidelity"
    ),
    reuse: Reuse = typer.Option(
        Reuse.ADAPTED, help="the imitators' reuse: adapted, or verbatim (the paper's)"
    ),
    vote: Vote = typer.Option(
        Vote.RANKED, help="how the imitators' k neighbours vote: by rank, or majority (the paper's)"
    ),
    late: LatePolicy = typer.Option(
        LatePolicy.SEND, help="the imitators' late answers: send, or the safe command"
    ),
    rcssserver: Path | None = typer.Option(
        None,
        "--rcssserver",
        help="play on a real rcssserver, this binary, started for each match (default: the pitch)",
    ),
    keep: Path | None = typer.Option(
        None, help="copy each match's folder here: player logs, proxy stats, server logs"
    ),
    as_json: bool = typer.Option(False, "--json", help="print only the JSON result"),
    out: Path | None = typer.Option(None, help="write the JSON result here"),
    game_log: Path | None = typer.Option(
        None,
        "--game-log",
        help="each match's .rcg and .rcl under this folder (default with --out: OUT-games/)",
    ),
    bases: Bases = typer.Option(
        Bases.PLAYER,
        help="the imitators' case bases: player (each its uniform number's logs) or team (one"
        " base of every player's logs)",
    ),
    logs: Path | None = typer.Option(
        None,
        help="learn from the player logs in this folder (TEAM_UNUM.lsf, any subfolder) instead of"
        " the shared Krislet games: say the built-in Krislet's, recorded by understudy match",
    ),
    pace: str = typer.Option(
        "auto",
        help="the imitators' pace (proxy play --pace): auto, each its original's, learned from"
        " its logs; or N, at most one body command every N cycles (1: every see)",
    ),
) -> None:
    """Matches on the pitch, or with --rcssserver on a real server: imitators (one case base
    per uniform number, or with --bases team one for all, from the shared Krislet games)
    against Krislets, and the original
    Krislet team against the same Krislets; deadline misses, latency, live fidelity, per
    imitator its see phase and fallbacks, and per team goals for and against (95 % interval),
    action mix, share of play within 1 m of the ball, distance to it, kicks, kicks toward its
    own goal."""
    from services.agent_proxy.settings import PACE_PATTERN
    from understudy.benchmarks.play import run_bench

    _check_binary(rcssserver)
    if not re.fullmatch(PACE_PATTERN, pace):
        raise typer.BadParameter("auto, or 1 to 99 cycles", param_hint="--pace")
    chosen = _krislet_weights(weights)
    if game_log is None and out is not None:
        game_log = out.with_name(f"{out.stem}-games")
    result = run_bench(
        players=players,
        cycles=cycles,
        cases=cases,
        baseline=baseline,
        weights=chosen,
        matches=matches,
        fast=fast,
        puppet=puppet,
        reuse=str(reuse),
        vote=str(vote),
        late=str(late),
        rcssserver=rcssserver,
        keep=keep,
        game_logs=game_log,
        bases=str(bases),
        logs=logs,
        pace=pace,
        log=_progress(as_json),
    )
    if not as_json:
        _print_imitators(result)
    _emit(result, out)


def _check_binary(rcssserver: Path | None) -> None:
    if rcssserver is not None and not (rcssserver.is_file() and os.access(rcssserver, os.X_OK)):
        raise typer.BadParameter(f"not an executable: {rcssserver}", param_hint="--rcssserver")


def _print_imitators(result: dict[str, Any]) -> None:
    """The first imitation match per imitator, its fallbacks by see phase and the teams' kicks
    toward their own goals, as tables on stderr."""
    err = Console(stderr=True, width=160)
    imitation = result.get("imitation")
    if imitation is None:
        return

    def share(x: float | None) -> str:
        return "-" if x is None else f"{x:.3f}"

    players = Table(
        "unum", "see phase ms", "sees", "fallbacks", "late sent", "kind", "kind+params",
        title=f"imitators on {result['server']} ({result['mode']}, {result['cycles']} cycles)",
    )  # fmt: skip
    for p in imitation["players"]:
        f = p.get("live_fidelity") or {}
        phase = p.get("see_phase_ms")
        players.add_row(
            str(p["unum"]),
            "-" if phase is None else f"{phase:.1f}",
            f"{p['sees']:,}",
            f"{p['fallbacks']:,}",
            f"{p['late_sent']:,}",
            share(f.get("kind")),
            share(f.get("kind_params")),
        )
    err.print(players)
    phases = Table("see phase ms", "players", "sees", "fallbacks", "share", title="by see phase")
    for phase, g in imitation["fallbacks_by_see_phase"].items():
        s = g["share"]
        phases.add_row(
            phase,
            str(g["players"]),
            f"{g['sees']:,}",
            f"{g['fallbacks']:,}",
            "-" if s is None else f"{s:.2%}",
        )
    err.print(phases)
    kicks = Table(
        "team", "kicks", "toward own goal", "of those in play_on", title="kicks toward own goal"
    )
    for name, t in result["teams"].items():
        k = t.get("own_goal_kicks") or {}
        kicks.add_row(
            name,
            str(k.get("kicks", 0)),
            str(k.get("toward_own_goal", 0)),
            str(k.get("toward_own_goal_in_play", 0)),
        )
    err.print(kicks)


@app.command("dagger")
def dagger(
    rounds: int = typer.Option(3, min=1, help="rounds of play then import"),
    players: int = typer.Option(3, help="imitators, and Krislets on the other side"),
    cycles: int = typer.Option(1000, help="each round's match length in cycles (fast mode)"),
    weights: str = typer.Option(
        "expert",
        help="the imitators' weights: expert (Krislet's), equal, or seven numbers a,b,... (twelve"
        " with the context features', as `understudy sweep` writes them)",
    ),
    rcssserver: Path | None = typer.Option(
        None, "--rcssserver", help="play the rounds on a real rcssserver, this binary"
    ),
    bases: Bases = typer.Option(
        Bases.PLAYER, help="player (a case base per uniform number) or team (one for all)"
    ),
    logs: Path | None = typer.Option(
        None, help="start from the player logs in this folder (TEAM_UNUM.lsf) instead of the shared"
    ),
    puppet: str | None = typer.Option(
        None,
        help="the original's program instead of the built-in Krislet, as `proxy play --puppet`"
        " takes it ('CMD ... {host} {port} {team} {unum}'); its logs in --logs",
    ),
    pairing: Pairing = typer.Option(
        Pairing.EACH_COMMAND, help="how the logs' and the labelled sees' commands make cases"
    ),
    goalie: bool = typer.Option(False, "--goalie", help="the first imitator is the goalie"),
    version: int = typer.Option(9, help="the imitators' protocol version (Pyrus2D: 18)"),
    think_timeout: float | None = typer.Option(
        None,
        min=0.001,
        max=60.0,
        help="the pitch's wait for every (done), seconds; the imitators' synch budget follows"
        " it (Pyrus2D needs rcssserver's 1.25)",
    ),
    neck: NeckReuse = typer.Option(NeckReuse.VERBATIM, help=NECK_HELP),
    as_json: bool = typer.Option(False, "--json", help="print only the JSON result"),
    out: Path | None = typer.Option(None, help="write the JSON result here"),
) -> None:
    """DAgger rounds on the pitch (or a real rcssserver): imitators play a fast match with the
    original (the built-in Krislet, or `--puppet`'s program) as each one's puppet, their sees
    labelled with its answers are imported into their case bases, and they play again; each
    round's live fidelity and case base sizes."""
    from understudy.benchmarks.dagger import run_rounds
    from understudy.benchmarks.play import BASES, originals

    _check_binary(rcssserver)
    chosen = _krislet_weights(weights)
    sources, moves = originals(logs)
    result = run_rounds(
        rounds=rounds,
        players=players,
        cycles=cycles,
        weights=chosen,
        sources=sources,
        moves=moves,
        case_base=BASES[str(bases)],
        rcssserver=rcssserver,
        puppet=puppet,
        pairing=pairing,
        proxy_args=[
            *(["--goalie"] if goalie else []),
            *("--version", str(version)),
            *(["--synch-budget-ms", str(1000 * think_timeout)] if think_timeout else []),
            *("--neck", str(neck)),
        ],
        think_timeout=think_timeout,
        log=_progress(as_json),
    )
    _emit(result, out)


@app.command("proxy")
def proxy(
    clients: int = typer.Option(22, help="simulated players (a match: 22)"),
    seconds: float = typer.Option(10.0, help="length of each phase"),
    period_ms: float = typer.Option(20.0, help="each client sends a datagram this often"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """The delay the record proxy adds: round trips to a UDP echo peer (its own process), direct,
    through a bare relay (the plain reference) and through `understudy proxy record` (its own
    process, writing its logs), in turns."""
    from understudy.benchmarks.proxy import run_bench

    r = run_bench(clients=clients, seconds=seconds, period_ms=period_ms)
    if as_json:
        typer.echo(json.dumps(r))
        return
    for phase, label in (("direct", "direct"), ("bare", "bare relay"), ("proxied", "proxied")):
        f = r[phase]
        busy = (
            ""
            if f["cpu_pressure"] is None
            else f", a task waited for a CPU {100 * f['cpu_pressure']:.0f} % of the time"
        )
        typer.echo(
            f"{label}: round trip p50 {f['p50_ms']:.3f} ms, p99 {f['p99_ms']:.3f} ms "
            f"({f['rounds']} rounds, {f['lost']} lost{busy})"
        )
    b = r["bare"]
    typer.echo(
        f"added one way (a relay's round trip minus the direct one sent the same instant, "
        f"halved): the proxy p50 {r['added_one_way_p50_ms']:.3f} ms, "
        f"p99 {r['added_one_way_p99_ms']:.3f} ms; a bare relay "
        f"p50 {b['added_one_way_p50_ms']:.3f} ms, p99 {b['added_one_way_p99_ms']:.3f} ms "
        f"({r['clients']} clients, {r['logs_written']} logs written, {r['clock']} clock)"
    )
    if r["cpu_us_per_datagram"] is not None:
        typer.echo(
            f"CPU time per datagram: the proxy {r['cpu_us_per_datagram']:.1f} us, "
            f"a bare relay {b['cpu_us_per_datagram']:.1f} us"
        )


@app.command("abuse")
def abuse(
    bomb_mib: int = typer.Option(1024, min=1, help="the gzip bomb's size once inflated, MiB"),
    tiny_lines: int = typer.Option(5_000_000, min=1, help="lines in the tiny-lines log"),
    flood_seconds: float = typer.Option(10.0, help="length of each phase of the batch flood"),
    flood_cases: int = typer.Option(20_000, help="cases in each team's case base"),
    udp_ports: int = typer.Option(1000, min=1, help="source ports in the UDP session flood"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """The attacks of the hardening issue, each on a real service process: a gzip bomb and a
    tiny-lines log uploaded (peak memory above the idle service; target under 100 MB), a
    batch flood beside another team's single-query client (its p99 against its idle p99;
    target within 5x), and a UDP flood of source ports and a hoarder beside a real player
    (its init reply: target always; what the proxy kept in memory and on disk)."""
    from understudy.benchmarks.bomb import run_bomb
    from understudy.benchmarks.flood import run_flood
    from understudy.benchmarks.udp_flood import run_udp_flood
    from understudy.benchmarks.wakeup import WakeupProbe

    say = _progress(as_json)
    say(f"uploads: a {bomb_mib} MiB one-line bomb, {tiny_lines:,} tiny lines")
    out: dict[str, Any] = {"uploads": run_bomb(inflated_mib=bomb_mib, tiny_lines=tiny_lines)}
    say("the batch flood")
    with WakeupProbe(2 * flood_seconds) as probe:
        out["flood"] = run_flood(cases=flood_cases, seconds=flood_seconds, log=say)
    out["flood"]["machine_wakeup"] = probe.result.to_json() if probe.result else None
    say(f"the UDP flood: {udp_ports} source ports and a hoarder, then a real player")
    out["udp"] = run_udp_flood(ports=udp_ports)
    peak = max(out["uploads"][k]["peak_rss_above_idle_mib"] for k in ("bomb", "tiny_lines"))
    out["targets"] = {
        "bomb_peak_rss_under_100_mb": peak * MIB_TO_MB < 100,
        "flood_p99_within_5x": out["flood"]["p99_ratio"] <= 5,
        "real_player_got_its_init_reply": out["udp"]["init_reply"],
    }
    if as_json:
        typer.echo(json.dumps(out, indent=2))
        return
    u = out["uploads"]
    for name in ("bomb", "tiny_lines", "reference"):
        r = u[name]
        typer.echo(
            f"{name}: {r['file_bytes']:,} B uploaded -> {r['status']} in {r['seconds']:.2f} s "
            f"({r['server_cpu_s']:.2f} s server CPU), peak RSS +{r['peak_rss_above_idle_mib']} "
            f"MiB over the idle {u['idle_rss_mib']} MiB, +{r['rss_after_above_idle_mib']} MiB "
            f"after{': ' + r['detail'] if r['detail'] else ''}"
        )
    f = out["flood"]
    typer.echo(
        f"flood: the other team's p99 {f['flooded']['p99_ms']:.1f} ms beside it vs "
        f"{f['idle']['p99_ms']:.1f} ms idle ({f['p99_ratio']:.2f}x); the flood got "
        f"{f['flood']['refused_413']} x 413, {f['flood']['refused_429']} x 429, "
        f"{f['flood']['answered']} answered; meanwhile a sleeping process woke p99 "
        f"{(f['machine_wakeup'] or {}).get('p99_ms', float('nan')):.1f} ms, p99.9 "
        f"{(f['machine_wakeup'] or {}).get('p999_ms', float('nan')):.1f} ms late"
    )
    d = out["udp"]
    reply = f"in {d['init_reply_s'] * 1e3:.1f} ms" if d["init_reply"] else "NONE"
    rss = d["proxy_rss_delta_bytes"]
    typer.echo(
        f"udp: {d['ports']} source ports and a hoarder ({d['hoarder_datagrams']} x "
        f"{d['hoarder_bytes']} B); the real player's init reply {reply} "
        f"({d['init_tries']} tries); the proxy held at most {d['proxy_held_bytes_peak']:,} B "
        f"for peers (RSS +{(rss or 0) / 1e6:.1f} MB), {d['unidentified_files']} unidentified "
        f"logs, {d['unidentified_disk_bytes']:,} B on disk; one {d['reflection']['init_bytes']}"
        f" B init got {d['reflection']['bytes_back']} B back "
        f"(x{d['reflection']['factor']:.2f})"
    )
    typer.echo(f"targets: {out['targets']}")
