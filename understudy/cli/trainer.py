"""`understudy serve trainer`, `understudy train` and `understudy jobs ...`."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Any

import httpx
import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from understudy.cases.pairing import Pairing
from understudy.cli.argv import PRESENCE_HELP
from understudy.cli.evaluate import ActionsOpt, PairingOpt, parse_actions
from understudy.cli.experiment import load_cases
from understudy.learn.ga import GASettings
from understudy.learn.ga import Progress as GAProgress
from understudy.learn.training import Cases, Plan, train
from understudy.retrieve.similarity import Form, Matching, PairCost, Presence, Similarity
from understudy.retrieve.weights import Weights

__all__ = ["jobs_app", "serve_trainer", "train_command"]

jobs_app = typer.Typer(help="Training jobs on a trainer service.", no_args_is_help=True)

UrlOpt = typer.Option(
    None, "--url", help="the trainer service (default: UNDERSTUDY_TRAINER_URL, else :8001)"
)
TokenOpt = typer.Option(None, "--token", help="a team token (default: UNDERSTUDY_TOKEN)")


def serve_trainer(
    host: str = typer.Option("127.0.0.1", "--host"),
    port: int = typer.Option(8001, "--port"),
    workers: int = typer.Option(1, "--workers", min=0, help="worker processes"),
    url: str | None = typer.Option(None, "--database-url"),
    lease_s: float = typer.Option(30.0, "--lease-s", help="requeue a job silent this long"),
) -> None:
    """The trainer service: the jobs API and its worker processes."""
    from services.trainer.serve import serve
    from services.trainer.settings import Settings
    from understudy.cli.store import database_url
    from understudy.store.engine import migrate

    db = database_url(url)
    settings = Settings(host=host, port=port, workers=workers, database_url=db, lease_s=lease_s)
    try:
        from services.trainer.serve import check_workers

        check_workers(settings)
    except ValueError as e:
        raise typer.BadParameter(str(e)) from None
    migrate(db)
    serve(settings)


def train_command(
    train_logs: list[Path] = typer.Option(
        ..., "--train", exists=True, dir_okay=False, help="training logs"
    ),
    test_logs: list[Path] | None = typer.Option(
        None, "--test", exists=True, dir_okay=False, help="test logs (default: a third split)"
    ),
    base: int = typer.Option(350, min=1),
    validation: int = typer.Option(3000, min=1),
    test_size: int = typer.Option(3000, "--test-size", min=1),
    population: int = typer.Option(50, min=2),
    generations: int = typer.Option(1000, min=1),
    k: int = typer.Option(1, min=1),
    seed: int = typer.Option(0),
    patience: int | None = typer.Option(None, min=1, help="early stopping"),
    form: Form = typer.Option(Form.BOUNDED),
    matching: Matching = typer.Option(Matching.GREEDY),
    pair: PairCost = typer.Option(Similarity().pair, help="a matched pair's cost"),
    presence: Presence = typer.Option(Similarity().presence, help=PRESENCE_HELP),
    features: bool = typer.Option(
        False, "--features", help="learn the context features' weights too (a genome of 12)"
    ),
    actions: str = ActionsOpt,
    pairing: Pairing = PairingOpt,
    as_json: bool = typer.Option(False, "--json"),
) -> None:
    """Learn weights locally from logs, with a progress bar; print them and their test scores."""
    try:
        plan = Plan(
            base, validation, test_size,
            GASettings(population=population, generations=generations, k=k, seed=seed,
                       patience=patience, features=features),
            Similarity(form=form, matching=matching, pair=pair, presence=presence),
        )  # fmt: skip
    except ValueError as e:
        raise typer.BadParameter(str(e)) from None
    kinds = parse_actions(actions)
    tr = load_cases(train_logs, actions=kinds, pairing=pairing)
    te = None if not test_logs else load_cases(test_logs, actions=kinds, pairing=pairing)
    cases = Cases([c.scene for c in tr], [c.action for c in tr], [c.context for c in tr])
    tcases = (
        None
        if te is None
        else Cases([c.scene for c in te], [c.action for c in te], [c.context for c in te])
    )
    err = Console(stderr=True)
    with Progress(
        TextColumn("generation {task.completed}/{task.total}"), BarColumn(),
        TextColumn("best F {task.fields[best]:.4f}"), TimeRemainingColumn(),
        console=err, transient=True, disable=as_json,
    ) as bar:  # fmt: skip
        task = bar.add_task("ga", total=generations, best=0.0)

        def progress(p: GAProgress) -> None:
            bar.update(task, completed=p.generation, best=p.best)

        try:
            t = train(cases, tcases, plan, {"equal": Weights.equal()}, progress)
        except ValueError as e:
            typer.echo(f"error: {e}", err=True)
            raise typer.Exit(2) from None
    out = {
        "pairing": str(pairing),
        "actions": "all" if kinds is None else list(kinds),
        "weights": {**t.weights.to_mapping(), **t.weights.feature_mapping()},
        "validation_fitness": t.ga.fitness,
        "generations": t.ga.generations,
        "stop_reason": t.ga.stop_reason,
        "test_metrics": {n: m.to_json() for n, m in t.test_metrics.items()},
    }
    if as_json:
        sys.stdout.write(json.dumps(out, indent=2) + "\n")
        return
    typer.echo(f"weights: {t.weights}  ({t.ga.generations} generations, {t.ga.stop_reason})")
    for name, m in t.test_metrics.items():
        typer.echo(f"{name:>8}: test accuracy {m.accuracy:.4f}, global F {m.global_f:.4f}")


def _client(url: str | None, token: str | None) -> httpx.Client:
    base = url or os.environ.get("UNDERSTUDY_TRAINER_URL") or "http://127.0.0.1:8001"
    tok = token or os.environ.get("UNDERSTUDY_TOKEN")
    if not tok:
        raise typer.BadParameter("a team token is needed: --token or UNDERSTUDY_TOKEN")
    return httpx.Client(base_url=base, headers={"Authorization": f"Bearer {tok}"}, timeout=30)


def _answer(r: httpx.Response) -> Any:
    if r.status_code >= 400:
        try:
            detail = r.json().get("detail", r.text)
        except ValueError:
            detail = r.text
        typer.echo(f"error {r.status_code}: {detail}", err=True)
        raise typer.Exit(1)
    return r.json()


@jobs_app.command("submit")
def submit(
    case_base: str = typer.Argument(..., help="the case base to learn from"),
    weight_set: str = typer.Option(..., "--weight-set", help="the weight set to write"),
    test_case_base: str | None = typer.Option(None, "--test-case-base"),
    base: int = typer.Option(350),
    validation: int = typer.Option(3000),
    test: int = typer.Option(3000, "--test-size"),
    ga: str = typer.Option("{}", "--ga", help='GA settings as JSON, e.g. {"generations": 200}'),
    seed: int = typer.Option(0),
    url: str | None = UrlOpt,
    token: str | None = TokenOpt,
) -> None:
    """Queue a job; print its id."""
    try:
        ga_settings = json.loads(ga)
    except ValueError as e:
        raise typer.BadParameter(f"--ga is not JSON: {e}") from None
    body = {
        "case_base": case_base, "test_case_base": test_case_base, "weight_set": weight_set,
        "split": {"base": base, "validation": validation, "test": test}, "ga": ga_settings,
        "seed": seed,
    }  # fmt: skip
    with _client(url, token) as c:
        typer.echo(_answer(c.post("/jobs", json=body))["id"])


@jobs_app.command("list")
def list_jobs(
    url: str | None = UrlOpt,
    token: str | None = TokenOpt,
    as_json: bool = typer.Option(False, "--json"),
) -> None:
    """The team's jobs, newest first."""
    with _client(url, token) as c:
        jobs = _answer(c.get("/jobs"))
    if as_json:
        typer.echo(json.dumps(jobs, indent=2))
        return
    table = Table("id", "status", "case base", "weight set", "generation", "best F", "eta s")
    for j in jobs:
        best = "" if j["best_fitness"] is None else f"{j['best_fitness']:.4f}"
        eta = "" if j["eta_s"] is None else f"{j['eta_s']:.0f}"
        table.add_row(j["id"], j["status"], j["case_base"], j["weight_set"],
                      f"{j['generation']}/{j['generations']}", best, eta)  # fmt: skip
    Console().print(table)


@jobs_app.command("show")
def show(job_id: str, url: str | None = UrlOpt, token: str | None = TokenOpt) -> None:
    """One job as JSON."""
    with _client(url, token) as c:
        typer.echo(json.dumps(_answer(c.get(f"/jobs/{job_id}")), indent=2))


@jobs_app.command("cancel")
def cancel(job_id: str, url: str | None = UrlOpt, token: str | None = TokenOpt) -> None:
    """Cancel a job (a running one stops at its worker's next heartbeat)."""
    with _client(url, token) as c:
        typer.echo(_answer(c.delete(f"/jobs/{job_id}"))["status"])
