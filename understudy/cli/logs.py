"""`understudy logs ...`: look inside .lsf logs."""

from __future__ import annotations

import json
from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

from understudy.cases.compare_sees import compare_sees
from understudy.cases.from_game import fit_arrivals
from understudy.cases.from_game import from_game as rebuild_from_game
from understudy.cases.limits import LogTooLarge
from understudy.cases.pairing import Pairing, summarise
from understudy.cases.rcg import RcgFormatError
from understudy.cli.evaluate import PairingOpt
from understudy.cli.weights import resolve_weights
from understudy.evaluate.conflicts import find_conflicts, observe
from understudy.evaluate.phases import infer_arrivals
from understudy.soccer.scene import OBJECT_TYPES

app = typer.Typer(help="Inspect .lsf logs.", no_args_is_help=True)


@app.command("summary")
def summary(
    logs: list[Path] = typer.Argument(..., exists=True, dir_okay=False, help=".lsf or .lsf.gz"),
    pairing: Pairing = PairingOpt,
    as_json: bool = typer.Option(False, "--json", help="print one JSON list"),
) -> None:
    """Messages by kind, sees, commands by kind, cases, sees without a command, malformed lines."""
    try:
        results = [summarise(p, pairing=pairing) for p in logs]
    except LogTooLarge as e:
        typer.echo(f"error: {e}", err=True)
        raise typer.Exit(1) from None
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


def _arrivals(values: list[str], path: Path | None) -> dict[str, int]:
    out: dict[str, int] = {}
    if path is not None:
        data = json.loads(path.read_text())
        out.update({str(k): int(v) for k, v in data.items()})
    for v in values:
        name, _, ms = v.partition("=")
        if not ms.isdigit():
            raise typer.BadParameter(f"{v!r}: expected T_UNUM=MS")
        out[name] = int(ms)
    return out


@app.command("from-game")
def from_game(
    rcg: Path = typer.Argument(..., exists=True, dir_okay=False, help="GAME.rcg (text, gzip ok)"),
    rcl: Path | None = typer.Argument(
        None, exists=True, dir_okay=False, help="GAME.rcl: the players' commands"
    ),
    out: Path = typer.Option(..., "--out", help="folder for one TEAM_UNUM.lsf per player"),
    team: str | None = typer.Option(None, "--team", help="only this team's players"),
    player: str | None = typer.Option(None, "--player", help="only this player (T_UNUM)"),
    version: int | None = typer.Option(
        None, "--version", help="protocol version (default: each init's; 9)"
    ),
    arrival: list[str] = typer.Option(
        [],
        "--arrival",
        help="T_UNUM=MS: when in its connection cycle a "
        "player's init arrived (fixes its see phase)",
    ),
    arrivals: Path | None = typer.Option(
        None, "--arrivals", exists=True, dir_okay=False, help="JSON {T_UNUM: MS}"
    ),
    fit_to: Path | None = typer.Option(
        None,
        "--fit-to",
        exists=True,
        file_okay=False,
        help="folder of recorded TEAM_UNUM.lsf[.gz] of this "
        "match: fit those players' see phase to them",
    ),
    infer_phase: bool = typer.Option(
        True,
        "--infer-phase/--no-infer-phase",
        help="read each player's see phase off the records (the schedule under which its "
        "commands follow its sees best; a few rebuilds a player) where none is given or fitted",
    ),
    as_json: bool = typer.Option(False, "--json", help="print one JSON list"),
) -> None:
    """Rebuild each player's log from a match's game record and command log."""
    try:
        given = _arrivals(arrival, arrivals)
        how = dict.fromkeys(given, "given")
        fitted: dict[str, int] = {}
        if fit_to is not None and rcl is not None:
            recorded = {
                p.name.split(".")[0]: p
                for p in sorted(fit_to.iterdir())
                if p.name.endswith((".lsf", ".lsf.gz"))
            }
            fitted = fit_arrivals(rcg, rcl, recorded)
            how = {**dict.fromkeys(fitted, "fitted"), **how}
        inferred = {}
        if infer_phase and rcl is not None:
            inferred = {
                name: choice
                for name, choice in infer_arrivals(
                    rcg, rcl, team=team, player=player, version=version
                ).items()
                if name not in how
            }
        chosen = {**{n: c.arrival_ms for n, c in inferred.items()}, **fitted, **given}
        written = rebuild_from_game(
            rcg, rcl, out, team=team, player=player, version=version, arrivals=chosen
        )
    except (RcgFormatError, LogTooLarge) as e:
        typer.echo(f"error: {e}", err=True)
        raise typer.Exit(1) from None
    rows = []
    for w in written:
        name = f"{w.team}_{w.unum}"
        choice = inferred.get(name)
        said = how.get(name, "inferred" if choice else "likely")
        evidence: dict[str, object] = {"how": said}
        if choice is not None:
            evidence["trials"] = [t.to_json() for t in choice.trials]
        rows.append({**w.to_json(), "phase": chosen.get(name), "phase_evidence": evidence})
        if not as_json:
            phase = f"{chosen[name]} ms" if name in chosen else "the likeliest"
            typer.echo(
                f"{w.path}: {w.team} {w.unum}, {w.sees} sees, {w.commands} commands, "
                f"init arrival {phase} ({said})"
            )
    if as_json:
        typer.echo(json.dumps(rows, indent=2))


@app.command("compare-sees")
def compare_sees_command(
    real: Path = typer.Argument(..., exists=True, dir_okay=False, help="recorded .lsf"),
    synthesised: Path = typer.Argument(
        ..., exists=True, dir_okay=False, help="rebuilt .lsf of the same player"
    ),
    from_time: int = typer.Option(
        0, "--from-time", help="only sees at this time or later (1: leave out before kick-off)"
    ),
    as_json: bool = typer.Option(False, "--json"),
) -> None:
    """How many real sees have a synthesised twin with the same objects and the same values."""
    c = compare_sees(real, synthesised, from_time=from_time)
    if as_json:
        typer.echo(json.dumps(c.to_json(), indent=2))
        return
    typer.echo(
        f"{c.real_sees} real sees, {c.twins} twins: same objects "
        f"{c.same_objects_fraction:.2%}; values equal {c.values_equal_fraction:.2%}, "
        f"within one step {c.values_within_step_fraction:.2%}"
    )


@app.command("conflicts")
def conflicts(
    logs: list[Path] = typer.Argument(..., exists=True, dir_okay=False, help=".lsf or .lsf.gz"),
    weights: str = typer.Option(
        "equal",
        help="the inputs are the object types weighed above 0: equal | expert | w,... | FILE",
    ),
    agent: str = typer.Option("krislet", help="whose expert weights 'expert' means"),
    grid: float = typer.Option(
        0.0, min=0.0, help="metres: positions snapped to this grid (0: as the server sent them)"
    ),
    examples: int = typer.Option(5, min=0, max=20, help="input groups shown"),
    pairing: Pairing = PairingOpt,
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Cases whose inputs are the same but whose actions differ, by action, with examples, and
    what each context a see does not show (body, play mode, change values, last action, memory)
    leaves unexplained."""
    try:
        w = resolve_weights(weights, agent)
        observed = [o for p in logs for o in observe(p, pairing)[0]]
    except (ValueError, LogTooLarge) as e:
        typer.echo(f"error: {e}", err=True)
        raise typer.Exit(1) from None
    types = frozenset(t for t, v in zip(OBJECT_TYPES, w.values, strict=True) if v > 0)
    report = find_conflicts(observed, types, grid, examples)
    if as_json:
        typer.echo(json.dumps({"pairing": str(pairing), **report.to_json()}, indent=2))
        return
    table = Table("action", "cases", "conflicting", "share")
    for kind, (n, c) in sorted(report.by_action.items()):
        table.add_row(kind, f"{n:,}", f"{c:,}", f"{c / n:.1%}" if n else "-")
    table.add_row("all", f"{report.cases:,}", f"{report.conflicting:,}", f"{report.share:.1%}")
    Console().print(table)
    if report.unexplained:
        left = Table("context added", "still mispredicted", "of")
        for context, still in report.left_with.items():
            left.add_row(context, f"{still:,}", f"{report.unexplained:,}")
        Console().print(left)
    for example in report.examples:
        acts = ", ".join(f"{k} ×{n}" for k, n in example.actions)
        typer.echo(f"line {example.line}: {acts}\n  {example.see[:200]}")
    typer.echo(report.verdict())
