"""The `understudy` console script: registers every subcommand group."""

from __future__ import annotations

import typer

from understudy.cli import logs, pitch

app = typer.Typer(
    name="understudy",
    help="Learn a RoboCup player's behaviour by watching it, and play in its place.",
    no_args_is_help=True,
    add_completion=False,
)
app.add_typer(logs.app, name="logs")
app.command("pitch")(pitch.pitch)
app.command("agent")(pitch.agent)
app.command("match")(pitch.match)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
