"""The `understudy` console script: registers every subcommand group.

A run registers only the command it was asked for (all of them for `--help` or an unknown
name): importing every group costs some 4 s of CPU (the k-NN kernel, the report, the GA), and
a match starts a process per player, the pitch and each puppet, most of which need none of it.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from importlib import import_module
from typing import Any

import typer

from understudy.cli.argv import expand_aliases, expand_multi_value


def _group(module: str, attr: str = "app") -> Callable[[typer.Typer, str], None]:
    def add(app: typer.Typer, name: str) -> None:
        app.add_typer(getattr(import_module(f"understudy.cli.{module}"), attr), name=name)

    return add


def _command(module: str, attr: str) -> Callable[[typer.Typer, str], None]:
    def add(app: typer.Typer, name: str) -> None:
        app.command(name)(getattr(import_module(f"understudy.cli.{module}"), attr))

    return add


def _serve(app: typer.Typer, name: str) -> None:
    serve = import_module("understudy.cli.serve")
    serve.app.command("trainer")(import_module("understudy.cli.trainer").serve_trainer)
    app.add_typer(serve.app, name=name)


COMMANDS: dict[str, Callable[[typer.Typer, str], None]] = {
    "logs": _group("logs"),
    "bench": _group("bench"),
    "evaluate": _command("evaluate", "evaluate_command"),
    "pitch": _command("pitch", "pitch"),
    "agent": _command("pitch", "agent"),
    "match": _command("pitch", "match"),
    "import": _command("store", "import_logs"),
    "casebase": _group("store", "casebase_app"),
    "team": _group("store", "team_app"),
    "db": _group("store", "db_app"),
    "serve": _serve,
    "train": _command("trainer", "train_command"),
    "sweep": _command("sweep", "sweep_command"),
    "jobs": _group("trainer", "jobs_app"),
    "experiment": _command("experiment", "experiment"),
    "paper": _command("paper", "paper"),
    "proxy": _group("proxy"),
    "demo": _command("demo", "demo"),
}
"""Every top-level command, in the order `--help` lists them, and how to register it."""


def _root() -> None:
    """Learn a RoboCup player's behaviour by watching it, and play in its place."""


def build(only: str | None = None) -> typer.Typer:
    """The console script's app: every command, or only `only` when it names one."""
    app = typer.Typer(
        name="understudy",
        help="Learn a RoboCup player's behaviour by watching it, and play in its place.",
        no_args_is_help=True,
        add_completion=False,
    )
    # a callback keeps it a group: Typer runs an app of one command as that command itself
    app.callback()(_root)
    for name, register in COMMANDS.items():
        if only is None or only not in COMMANDS or name == only:
            register(app, name)
    return app


def __getattr__(name: str) -> Any:
    # `from understudy.cli.main import app`: the whole app, built on first use
    if name == "app":
        app = build()
        globals()["app"] = app
        return app
    raise AttributeError(name)


def main() -> None:
    args = expand_multi_value(expand_aliases(sys.argv[1:]))
    first = args[0] if args and not args[0].startswith("-") else None
    build(first)(args=args, prog_name="understudy")


if __name__ == "__main__":
    main()
