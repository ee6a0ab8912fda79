"""`understudy experiment`: equal vs expert vs learned weights, the paper's Tables 2 and 3."""

from __future__ import annotations

import json
import sys
from collections.abc import Collection, Sequence
from pathlib import Path

import typer
from rich.console import Console
from rich.markdown import Markdown
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

from understudy.cases.case import Case
from understudy.cases.pairing import Pairing
from understudy.cli.argv import PRESENCE_HELP
from understudy.evaluate.offline import PAPER_ACTIONS
from understudy.evaluate.offline import load_cases as load_logged_cases
from understudy.learn.experiment import (
    ExperimentResult,
    ExperimentSettings,
    markdown_report,
    run_experiment,
)
from understudy.learn.expert import expert_weights
from understudy.learn.ga import GASettings
from understudy.learn.ga import Progress as GAProgress
from understudy.retrieve.similarity import Form, Matching, PairCost, Presence, Similarity

__all__ = ["experiment", "load_cases", "plot_fitness"]


def load_cases(
    paths: Sequence[Path],
    *,
    actions: Collection[str] | None = PAPER_ACTIONS,
    pairing: Pairing = Pairing.EACH_COMMAND,
) -> list[Case]:
    """Every case of these logs (of `actions`, paired by `pairing`), in order; malformed lines
    reported on stderr."""
    cases, summaries = load_logged_cases(paths, actions=actions, pairing=pairing)
    for s in summaries:
        if s.malformed:
            typer.echo(
                f"{s.path}: {s.malformed} malformed lines skipped, first at lines "
                f"{s.malformed_lines[:5]}",
                err=True,
            )
    return cases


def plot_fitness(result: ExperimentResult, path: Path) -> None:
    """The GA's best and mean validation fitness per generation, one colour per run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    for r in result.runs:
        (line,) = ax.plot(r.ga.best_per_generation, lw=1.2, label=f"seed {r.seed} best")
        ax.plot(r.ga.mean_per_generation, lw=0.6, ls="--", color=line.get_color())
    ax.set_xlabel("generation")
    ax.set_ylabel("global F on validation cases")
    ax.set_title("GA fitness (solid: best so far, dashed: generation mean)")
    if len(result.runs) <= 10:
        ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def experiment(
    train: list[Path] = typer.Option(..., exists=True, dir_okay=False, help="training logs"),
    test: list[Path] = typer.Option(..., exists=True, dir_okay=False, help="test logs"),
    runs: int = typer.Option(10, min=1, help="seeded runs"),
    base: int = typer.Option(350, min=1, help="case-base size per run"),
    validation: int = typer.Option(3000, min=1, help="validation cases per run (training logs)"),
    test_size: int = typer.Option(3000, "--test-size", min=1, help="test cases per run"),
    population: int = typer.Option(50, min=2),
    generations: int = typer.Option(1000, min=1),
    k: int = typer.Option(1, min=1, help="neighbours"),
    seed: int = typer.Option(0, help="seed of the first run; run r uses seed + r"),
    form: Form = typer.Option(Form.BOUNDED, help="similarity form"),
    matching: Matching = typer.Option(Matching.GREEDY, help="player matching"),
    pair: PairCost = typer.Option(Similarity().pair, help="a matched pair's cost"),
    presence: Presence = typer.Option(Similarity().presence, help=PRESENCE_HELP),
    expert: str = typer.Option("krislet", help="whose expert weights"),
    as_json: bool = typer.Option(False, "--json", help="print the result as one JSON object"),
    out: Path | None = typer.Option(None, file_okay=False, help="write report.md, JSON, PNG"),
) -> None:
    """Learn weights with the GA and compare them with equal and expert weights on test logs."""
    try:
        settings = ExperimentSettings(
            base=base,
            validation=validation,
            test=test_size,
            runs=runs,
            seed=seed,
            ga=GASettings(population=population, generations=generations, k=k),
            similarity=Similarity(form=form, matching=matching, pair=pair, presence=presence),
        )
        expert_w = expert_weights(expert)
    except ValueError as e:
        raise typer.BadParameter(str(e)) from None
    err = Console(stderr=True, quiet=as_json)
    train_cases = load_cases(train)
    test_cases = load_cases(test)
    err.print(f"{len(train_cases)} training cases, {len(test_cases)} test cases")
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("best F {task.fields[best]:.4f}"),
        TimeRemainingColumn(),
        console=err,
        transient=True,
        disable=as_json,
    ) as bar:
        task = bar.add_task("run 1", total=runs * generations, best=0.0)

        def progress(run: int, p: GAProgress) -> None:
            bar.update(
                task,
                completed=run * generations + p.generation,
                description=f"run {run + 1}/{runs}",
                best=p.best,
            )

        try:
            result = run_experiment(train_cases, test_cases, settings, expert_w, progress)
        except ValueError as e:
            typer.echo(f"error: {e}", err=True)
            raise typer.Exit(2) from None
    report = markdown_report(result)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "report.md").write_text(report, encoding="utf-8")
        (out / "experiment.json").write_text(json.dumps(result.to_json(), indent=2) + "\n")
        plot_fitness(result, out / "fitness.png")
        err.print(f"wrote {out / 'report.md'}, {out / 'experiment.json'}, {out / 'fitness.png'}")
    if as_json:
        sys.stdout.write(json.dumps(result.to_json(), indent=2) + "\n")
    else:
        Console().print(Markdown(report))
