"""The `understudy` console script: registers every subcommand group."""

from __future__ import annotations

import sys

import typer

from understudy.cli import (
    bench,
    demo,
    experiment,
    logs,
    pitch,
    proxy,
    serve,
    store,
    trainer,
)
from understudy.cli.argv import expand_multi_value
from understudy.cli.evaluate import evaluate_command

app = typer.Typer(
    name="understudy",
    help="Learn a RoboCup player's behaviour by watching it, and play in its place.",
    no_args_is_help=True,
    add_completion=False,
)
app.add_typer(logs.app, name="logs")
app.add_typer(bench.app, name="bench")
app.command("evaluate")(evaluate_command)
app.command("pitch")(pitch.pitch)
app.command("agent")(pitch.agent)
app.command("match")(pitch.match)
app.command("import")(store.import_logs)
app.add_typer(store.casebase_app, name="casebase")
app.add_typer(store.team_app, name="team")
app.add_typer(store.db_app, name="db")
serve.app.command("trainer")(trainer.serve_trainer)
app.add_typer(serve.app, name="serve")
app.command("train")(trainer.train_command)
app.add_typer(trainer.jobs_app, name="jobs")
app.command("experiment")(experiment.experiment)
app.add_typer(proxy.app, name="proxy")
app.command("demo")(demo.demo)


def main() -> None:
    app(args=expand_multi_value(sys.argv[1:]), prog_name="understudy")


if __name__ == "__main__":
    main()
