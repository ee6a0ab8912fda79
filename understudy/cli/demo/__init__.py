"""`understudy demo`: the whole system end to end, every part a real process on 127.0.0.1.

The steps are `understudy.report.demo.plan`'s, one module each, run in order by `demo`: the practice
pitch (or a real rcssserver with `--server`), the record and shadow proxies, the Krislet agents, the
trainer and retrieval services and the imitators, each started as its own `understudy ...` process
with its output in `OUT/processes/`, and stopped at the end (left up with `--keep-running`).
"""

from __future__ import annotations

import contextlib
import json
import signal
import time
from collections.abc import Iterator
from pathlib import Path

import typer
from rich.console import Console

from understudy.cli.demo.evaluate import evaluate
from understudy.cli.demo.import_logs import import_logs
from understudy.cli.demo.play import play
from understudy.cli.demo.processes import DemoFailed
from understudy.cli.demo.record import record
from understudy.cli.demo.report import report
from understudy.cli.demo.run import DemoRun
from understudy.cli.demo.serve import serve
from understudy.cli.demo.train import train
from understudy.report.demo import TEAM, DemoSettings

__all__ = ["demo"]


@contextlib.contextmanager
def _interrupts() -> Iterator[None]:
    """SIGTERM as Ctrl-C, so the processes are stopped either way."""

    def raise_interrupt(*_: object) -> None:
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, raise_interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def demo(
    out: Path = typer.Option(
        Path("demo-out"),
        "--out",
        file_okay=False,
        help="the output folder: logs, database, report.html, plots",
    ),
    players: int = typer.Option(5, "--players", help="Krislets a side"),
    cycles: int = typer.Option(
        2000, "--cycles", help="the recorded match's cycles (fast mode on the pitch)"
    ),
    play_cycles: int = typer.Option(
        1000, "--play-cycles", help="the imitation match's cycles (real time: 100 ms each)"
    ),
    matches: int = typer.Option(
        3, "--matches", help="fast matches of each team against the sparring team (0: none)"
    ),
    match_cycles: int = typer.Option(600, "--match-cycles", help="each of those matches' cycles"),
    population: int = typer.Option(20, "--population", help="the GA's population"),
    generations: int = typer.Option(50, "--generations", help="the GA's generations"),
    base: int = typer.Option(350, "--base", help="case-base size for training and evaluation"),
    validation: int = typer.Option(1500, "--validation", help="the GA's validation cases"),
    test: int = typer.Option(1500, "--test", help="test cases"),
    k: int = typer.Option(1, "--k", help="neighbours (GA, evaluation and imitators)"),
    seed: int = typer.Option(0, "--seed"),
    server: str | None = typer.Option(
        None, "--server", help="HOST:PORT of a real rcssserver (default: the practice pitch)"
    ),
    keep_running: bool = typer.Option(
        False, "--keep-running", help="leave the services up and print their URLs"
    ),
    match_timeout: float = typer.Option(
        1800.0, "--match-timeout", help="seconds a match may take (a real server's)"
    ),
    as_json: bool = typer.Option(False, "--json", help="print only the figures, as JSON"),
) -> None:
    """Record Krislets, learn to imitate them, play the imitators against them: end to end."""
    try:
        settings = DemoSettings(
            out=out,
            players=players,
            cycles=cycles,
            play_cycles=play_cycles,
            matches=matches,
            match_cycles=match_cycles,
            population=population,
            generations=generations,
            base=base,
            validation=validation,
            test=test,
            k=k,
            seed=seed,
            server=server,
            keep_running=keep_running,
            match_timeout_s=match_timeout,
        )
    except ValueError as e:
        raise typer.BadParameter(str(e)) from None
    console = Console(quiet=as_json, highlight=False, soft_wrap=True)
    run = DemoRun(settings, console, as_json)
    console.print(
        f"[bold]Understudy demo[/bold]: watch Krislets play, learn to imitate them, "
        f"play in their place. Output: {run.out}"
    )
    try:
        with _interrupts():
            run.prepare()
            record(run)
            train_cases, test_cases = import_logs(run)
            learned = train(run)
            evaluate(run, train_cases, test_cases, learned)
            url, shadow_url = serve(run)
            play(run, url, shadow_url, learned)
            report(run, train_cases, test_cases, learned)
            console.print(
                f"\n[bold]done[/bold] in {time.perf_counter() - run.started:.0f} s:"
                f" open {run.out / 'report.html'}"
            )
            if keep_running:
                _keep_running(run, console)
    except DemoFailed as e:
        run.procs.stop_all()
        typer.echo(f"error: {e}", err=True)
        raise typer.Exit(1) from None
    except KeyboardInterrupt:
        run.procs.stop_all()
        typer.echo("interrupted: every process the demo started is stopped", err=True)
        raise typer.Exit(130) from None
    run.procs.stop_all()
    if as_json:
        typer.echo(json.dumps(run.figures, indent=2, default=str))


def _keep_running(run: DemoRun, console: Console) -> None:
    keep = {p.name for p in run.procs if p.name in ("retrieval", "trainer")}
    for p in run.procs:
        if p.name not in keep:
            run.procs.stop(p)
    r, t = run.urls["retrieval"], run.urls["trainer"]
    console.print(
        f"\nthe services stay up (Ctrl-C stops them):\n"
        f"  pages      {r}/ui/?token={run.token}\n"
        f"  retrieval  {r}  (API docs {r}/docs)\n"
        f"  trainer    {t}  (API docs {t}/docs)\n"
        f"  token      {run.token}  (team {TEAM!r}; export UNDERSTUDY_TOKEN=...)\n"
        f"  database   {run.db}"
    )
    while all(p.alive() for p in run.procs if p.name in keep):
        time.sleep(0.5)
    raise DemoFailed(
        "a service stopped: "
        + ", ".join(f"{p.name} ({p.log})" for p in run.procs if p.name in keep and not p.alive())
    )
