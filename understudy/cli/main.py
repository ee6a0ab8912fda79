"""The `understudy` console script: registers every subcommand group."""

from __future__ import annotations

import sys

import typer

from understudy.cli import bench_ga, experiment, logs
from understudy.cli.greedy import spread

app = typer.Typer(
    name="understudy",
    help="Learn a RoboCup player's behaviour by watching it, and play in its place.",
    no_args_is_help=True,
    add_completion=False,
)
app.add_typer(logs.app, name="logs")
app.command("experiment")(experiment.experiment)

bench = typer.Typer(help="Benchmarks: machine-readable timings against a plain reference.")
bench.command("ga")(bench_ga.ga)
app.add_typer(bench, name="bench")


def main() -> None:
    app(args=spread(sys.argv[1:]))


if __name__ == "__main__":
    main()
