"""`understudy import`, `casebase`, `team` and `db`: the case-base store from the command line.

Every command takes `--database-url` (default UNDERSTUDY_DATABASE_URL, else SQLite in the current
folder) and brings the schema up to date first.
"""

from __future__ import annotations

import asyncio
import json
import os
import sys
import tempfile
import time
from collections.abc import Awaitable, Callable
from dataclasses import replace
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import TypeVar

import typer

from understudy.cases.from_game import from_game as rebuild_from_game
from understudy.cases.limits import DEFAULT_LIMITS, KiB, LogTooLarge, MiB
from understudy.cases.pairing import Pairing
from understudy.cases.rcg import RcgFormatError
from understudy.cli.progress import progress
from understudy.store.engine import DEFAULT_URL, migrate
from understudy.store.pool import parse_pool
from understudy.store.records import FileReport, ImportFailed, IssuedToken, StoreError, TokenInfo
from understudy.store.repository import LogFile, Store

__all__ = ["casebase_app", "db_app", "import_logs", "team_app"]

T = TypeVar("T")

DatabaseUrl = typer.Option(
    None, "--database-url", help=f"default: UNDERSTUDY_DATABASE_URL, else {DEFAULT_URL}"
)
TeamOpt = typer.Option("local", "--team", help="the team that owns the case base")

casebase_app = typer.Typer(help="List, show and delete case bases.", no_args_is_help=True)
team_app = typer.Typer(help="Create teams and issue their API tokens.", no_args_is_help=True)
db_app = typer.Typer(help="The database schema.", no_args_is_help=True)


def database_url(option: str | None) -> str:
    return option or os.environ.get("UNDERSTUDY_DATABASE_URL") or DEFAULT_URL


def _run(url: str, job: Callable[[Store], Awaitable[T]]) -> T:
    migrate(url)

    async def main() -> T:
        store = Store.from_url(url)
        try:
            return await job(store)
        finally:
            await store.close()

    try:
        return asyncio.run(main())
    except ImportFailed as e:
        typer.echo(f"error: {e.message}; nothing was imported", err=True)
        raise typer.Exit(1) from None
    except StoreError as e:
        typer.echo(f"error: {e}", err=True)
        raise typer.Exit(1) from None


def import_logs(
    logs: list[Path] = typer.Argument(..., exists=True, dir_okay=False, help=".lsf or .lsf.gz"),
    case_base: str = typer.Option(..., "--case-base", help="created when missing"),
    team: str = TeamOpt,
    url: str | None = DatabaseUrl,
    force: bool = typer.Option(False, "--force", help="import files already imported"),
    jobs: int = typer.Option(
        min(2, os.cpu_count() or 1), "--jobs", help="processes that parse logs"
    ),
    from_game: bool = typer.Option(
        False,
        "--from-game",
        help="LOGS are a match's GAME.rcg [GAME.rcl]: rebuild each "
        "player's log from them and import those",
    ),
    player: str | None = typer.Option(None, "--player", help="with --from-game: only T_UNUM"),
    game_dir: Path | None = typer.Option(
        None, "--game-out", help="with --from-game: keep the rebuilt .lsf here"
    ),
    actions: str = typer.Option(
        "all", "--actions", help="the action kinds kept, e.g. kick,dash,turn (default all)"
    ),
    max_log_mib: int = typer.Option(
        DEFAULT_LIMITS.max_bytes // MiB,
        "--max-log-mib",
        min=1,
        help="refuse a log larger than this once decompressed (a whole match is ~7 MiB)",
    ),
    max_line_kib: int = typer.Option(
        DEFAULT_LIMITS.max_line // KiB,
        "--max-line-kib",
        min=1,
        help="refuse a log with a longer line (a see is at most ~3 KiB)",
    ),
    max_lines: int = typer.Option(
        DEFAULT_LIMITS.max_lines, "--max-lines", min=1, help="refuse a log with more lines"
    ),
    pairing: Pairing = typer.Option(
        Pairing.EACH_COMMAND,
        "--pairing",
        help="how commands pair with sees; answer: a see's first datagram, its body command"
        " the action and the neck, view, attention and say beside it kept as the case's extras",
    ),
) -> None:
    """Import player logs into a case base: all of them in one transaction, or none."""
    start = time.perf_counter()
    if from_game:
        with tempfile.TemporaryDirectory(prefix="understudy-game-") as tmp:
            logs = _rebuild(logs, game_dir or Path(tmp), player)
            import_logs(
                logs,
                case_base,
                team,
                url,
                force,
                jobs,
                from_game=False,
                actions=actions,
                max_log_mib=max_log_mib,
                max_line_kib=max_line_kib,
                max_lines=max_lines,
                pairing=pairing,
            )
        return
    kinds = None if actions == "all" else [a.strip() for a in actions.split(",") if a.strip()]
    limits = replace(
        DEFAULT_LIMITS,
        max_bytes=max_log_mib * MiB,
        max_line=max_line_kib * KiB,
        max_lines=max_lines,
    )

    bar = progress()
    task = bar.add_task(f"importing {len(logs)} logs", total=len(logs))

    def show(r: FileReport) -> None:
        detail = f"{r.cases} cases" if r.status == "imported" else r.message
        typer.echo(f"{r.status} {r.file_name}: {detail}")
        sys.stdout.flush()
        bar.advance(task)

    async def job(store: Store) -> list[FileReport]:
        t = await store.ensure_team(team)
        cb = await store.ensure_case_base(t.id, case_base)
        files = [LogFile(p, p.name) for p in logs]
        if jobs > 1 and len(files) > 1:
            with parse_pool(jobs) as pool:
                return await store.import_logs(
                    cb.id,
                    files,
                    force=force,
                    executor=pool,
                    progress=show,
                    kinds=kinds,
                    limits=limits,
                    pairing=pairing,
                )
        return await store.import_logs(
            cb.id, files, force=force, progress=show, kinds=kinds, limits=limits, pairing=pairing
        )

    with bar:
        reports = _run(database_url(url), job)
    n = sum(r.cases for r in reports if r.status == "imported")
    dt = time.perf_counter() - start
    typer.echo(
        f"committed {n} cases from {sum(r.status == 'imported' for r in reports)} files "
        f"into {team}/{case_base} in {dt:.1f} s ({n / dt:,.0f} cases/s)"
    )


def _rebuild(files: list[Path], out: Path, player: str | None) -> list[Path]:
    if not 1 <= len(files) <= 2:
        typer.echo("error: --from-game takes GAME.rcg and optionally GAME.rcl", err=True)
        raise typer.Exit(2)
    try:
        written = rebuild_from_game(
            files[0], files[1] if len(files) > 1 else None, out, player=player
        )
    except (RcgFormatError, LogTooLarge, OSError) as e:
        typer.echo(f"error: {e}", err=True)
        raise typer.Exit(1) from None
    return [w.path for w in written]


@casebase_app.command("list")
def list_case_bases(
    team: str = TeamOpt,
    url: str | None = DatabaseUrl,
    as_json: bool = typer.Option(False, "--json"),
) -> None:
    """A team's case bases: name, version, cases."""

    async def job(store: Store) -> list[dict[str, object]]:
        t = await store.team(team)
        return [
            {"name": c.name, "version": c.version, "cases": c.cases}
            for c in await store.case_bases(t.id)
        ]

    rows = _run(database_url(url), job)
    if as_json:
        typer.echo(json.dumps(rows))
        return
    for r in rows:
        typer.echo(f"{r['name']}\tversion {r['version']}\t{r['cases']} cases")


@casebase_app.command("show")
def show_case_base(name: str, team: str = TeamOpt, url: str | None = DatabaseUrl) -> None:
    """A case base: version, cases per action kind, the imported files."""

    async def job(store: Store) -> dict[str, object]:
        t = await store.team(team)
        d = await store.case_base_detail(t.id, name)
        return {
            "name": name,
            "version": d.case_base.version,
            "cases": d.case_base.cases,
            "kinds": d.kinds,
            "imports": [
                {
                    "file": i.file_name,
                    "sha256": i.sha256,
                    "player": i.player,
                    "cases": i.cases,
                    "malformed": i.malformed,
                }
                for i in d.imports
            ],
        }

    typer.echo(json.dumps(_run(database_url(url), job), indent=2))


@casebase_app.command("delete")
def delete_case_base(name: str, team: str = TeamOpt, url: str | None = DatabaseUrl) -> None:
    """Delete a case base and its cases."""

    async def job(store: Store) -> None:
        t = await store.team(team)
        await store.delete_case_base(t.id, name)

    _run(database_url(url), job)
    typer.echo(f"deleted {team}/{name}")


@team_app.command("create")
def create_team(name: str, url: str | None = DatabaseUrl) -> None:
    """Create a team."""

    async def job(store: Store) -> None:
        await store.create_team(name)

    _run(database_url(url), job)
    typer.echo(f"created team {name}")


_UNITS = {"s": 1, "m": 60, "h": 3600, "d": 86400}


def _duration(text: str) -> timedelta:
    """`--expires-in`: a number and a unit, s, m, h or d (30d, 12h, 90m, 3600s)."""
    unit = text[-1:].lower()
    try:
        n = float(text[:-1])
    except ValueError:
        n = float("nan")
    if unit not in _UNITS or not 0 < n * _UNITS.get(unit, 0) < 100 * 365 * 86400:
        raise typer.BadParameter(
            f"a positive number and a unit (s, m, h or d) under 100 years, like 30d, not {text!r}",
            param_hint="--expires-in",
        )
    return timedelta(seconds=n * _UNITS[unit])


@team_app.command("token")
def issue_token(
    name: str,
    label: str = typer.Option("", help="what the token is for"),
    expires_in: str | None = typer.Option(
        None,
        "--expires-in",
        help="how long it works: 30d, 12h, 90m, 3600s (default: until revoked)",
    ),
    url: str | None = DatabaseUrl,
) -> None:
    """Issue a new API token for a team and print it (only its hash is kept); its id, which
    `team revoke` takes, goes to stderr."""
    expires_at = None if expires_in is None else datetime.now(UTC) + _duration(expires_in)

    async def job(store: Store) -> IssuedToken:
        return await store.new_token(name, label, expires_at=expires_at)

    issued = _run(database_url(url), job)
    typer.echo(issued.token)
    until = "until revoked" if expires_at is None else f"until {expires_at:%Y-%m-%d %H:%M:%S} UTC"
    typer.echo(f"token {issued.info.id} of team {name}, in force {until}", err=True)


@team_app.command("tokens")
def list_tokens(
    name: str, url: str | None = DatabaseUrl, as_json: bool = typer.Option(False, "--json")
) -> None:
    """A team's tokens: id, label, when issued, when they expire, whether revoked."""

    async def job(store: Store) -> list[TokenInfo]:
        return await store.tokens(name)

    rows = [
        {
            "id": t.id,
            "label": t.label,
            "created_at": t.created_at.isoformat(),
            "expires_at": None if t.expires_at is None else t.expires_at.isoformat(),
            "revoked_at": None if t.revoked_at is None else t.revoked_at.isoformat(),
        }
        for t in _run(database_url(url), job)
    ]
    if as_json:
        typer.echo(json.dumps(rows))
        return
    for r in rows:
        state = f"revoked {r['revoked_at']}" if r["revoked_at"] else f"expires {r['expires_at']}"
        typer.echo(f"{r['id']}\t{r['label'] or '-'}\tissued {r['created_at']}\t{state}")


@team_app.command("revoke")
def revoke_token(
    name: str,
    token_id: int = typer.Argument(..., help="the token's id (`understudy team tokens NAME`)"),
    url: str | None = DatabaseUrl,
) -> None:
    """Revoke one of a team's tokens: refused everywhere from now on (within the services'
    lookup TTL)."""

    async def job(store: Store) -> None:
        await store.revoke_token(name, token_id)

    _run(database_url(url), job)
    typer.echo(f"revoked token {token_id} of team {name}")


@db_app.command("upgrade")
def upgrade(
    url: str | None = DatabaseUrl,
    revision: str = typer.Option("head", help="the revision to upgrade to"),
) -> None:
    """Run the migrations up to a revision."""
    migrate(database_url(url), revision)
    typer.echo("schema up to date")
