"""The `understudy` console script: registers every subcommand group."""

from __future__ import annotations

import typer

from understudy.cli import logs

app = typer.Typer(
    name="understudy",
    help="Learn a RoboCup player's behaviour by watching it, and play in its place.",
    no_args_is_help=True,
    add_completion=False,
)
app.add_typer(logs.app, name="logs")


def main() -> None:
    app()


if __name__ == "__main__":
    main()
