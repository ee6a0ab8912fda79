"""`understudy bench ...`: benchmarks that print machine-readable figures."""

from __future__ import annotations

import json
from pathlib import Path

import typer

app = typer.Typer(help="Benchmarks.", no_args_is_help=True)


@app.command("serve")
def serve(
    cases: int = typer.Option(100_000, help="cases in the served case base"),
    seconds: float = typer.Option(10.0, help="length of each load phase"),
    clients: int = typer.Option(22, help="concurrent keep-alive clients (one match: 22)"),
    rate: float = typer.Option(10.0, help="requests per second per client in the match load"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """A real uvicorn process, a case base from the shared logs, and an HTTP load generator:
    first a match's load (clients × rate), then as fast as it goes."""
    from services.retrieval.loadtest import run_bench

    result = run_bench(cases=cases, seconds=seconds, clients=clients, rate=rate,
                       log=lambda m: typer.echo(m, err=True))
    if as_json:
        typer.echo(json.dumps(result))
        return
    for phase in ("one_match", "max"):
        p = result[phase]
        typer.echo(f"{phase}: p50 {p['p50_ms']:.2f} ms, p99 {p['p99_ms']:.2f} ms, "
                   f"{p['rps']:.0f} req/s, {p['errors']} errors")
    typer.echo(f"cases: {result['cases']}")


@app.command("import")
def import_speed(
    logs: list[Path] = typer.Argument(..., exists=True, dir_okay=False),
    url: str | None = typer.Option(None, "--database-url"),
    as_json: bool = typer.Option(False, "--json"),
) -> None:
    """Cases per second into the database: parsing, the bulk insert, and a plain reference."""
    import asyncio

    from understudy.cli.store import database_url
    from understudy.store.benchmark import bench_import
    from understudy.store.engine import migrate

    db = database_url(url)
    migrate(db)
    result = asyncio.run(bench_import(db, logs))
    if as_json:
        typer.echo(json.dumps(result))
        return
    typer.echo(f"{result['database']}: {result['cases']} cases; parse "
               f"{result['parse_cases_per_s']:,.0f}/s, bulk insert "
               f"{result['insert_cases_per_s']:,.0f}/s, reference insert "
               f"{result['reference_insert_cases_per_s']:,.0f}/s")
