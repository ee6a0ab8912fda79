"""`understudy logs ...`: look inside .lsf logs."""

from __future__ import annotations

import json
from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

from understudy.pairing import Pairing, summarise

app = typer.Typer(help="Inspect .lsf logs.", no_args_is_help=True)


@app.command("summary")
def summary(
    logs: list[Path] = typer.Argument(..., exists=True, dir_okay=False, help=".lsf or .lsf.gz"),
    pairing: Pairing = typer.Option(Pairing.EACH_COMMAND, help="how commands pair with sees"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON list"),
) -> None:
    """Messages by kind, sees, commands by kind, cases, sees without a command, malformed lines."""
    results = [summarise(p, pairing=pairing) for p in logs]
    if as_json:
        typer.echo(json.dumps([r.to_json() for r in results], indent=2))
        return
    table = Table(
        "log", "player", "messages", "sees", "commands", "cases", "sees w/o cmd", "malformed"
    )
    for r in results:
        cmds = ", ".join(f"{k} {v}" for k, v in sorted(r.commands.items()))
        table.add_row(
            Path(r.path).name,
            str(r.player),
            str(sum(r.messages.values())),
            str(r.sees),
            cmds,
            str(r.cases),
            str(r.sees_without_command),
            str(r.malformed),
        )
    Console().print(table)
    for r in results:
        if r.malformed:
            typer.echo(
                f"{r.path}: {r.malformed} malformed lines, first: {r.malformed_lines[:5]}", err=True
            )
