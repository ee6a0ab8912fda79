"""`understudy evaluate`: the paper's evaluation of an imitator on logs."""

from __future__ import annotations

import json
from pathlib import Path

import typer
from rich.console import Console
from rich.progress import Progress
from rich.table import Table

from understudy.cases.pairing import Pairing
from understudy.cli.argv import NECK_HELP, PRESENCE_HELP
from understudy.cli.weights import resolve_weights
from understudy.evaluate.offline import (
    PAPER_ACTIONS,
    CrossValidation,
    Evaluation,
    EvaluationSettings,
    cross_validate,
    evaluate,
    load_cases,
)
from understudy.retrieve.similarity import Form, Matching, PairCost, Presence, Similarity
from understudy.reuse.adaptation import Reuse
from understudy.reuse.selection import NeckReuse, Selection, Vote

__all__ = ["ActionsOpt", "PairingOpt", "evaluate_command", "parse_actions"]


def _size(text: str) -> int | None:
    if text == "all":
        return None
    try:
        n = int(text)
    except ValueError:
        raise typer.BadParameter(f"expected a number or 'all', got {text!r}") from None
    if n < 1:
        raise typer.BadParameter("must be at least 1")
    return n


def parse_actions(text: str) -> tuple[str, ...] | None:
    """The kinds an `--actions` value names (None: 'all')."""
    if text == "all":
        return None
    return tuple(a.strip() for a in text.split(",") if a.strip())


# shared by the commands that read cases from logs (evaluate, train, logs conflicts), so that
# one log gives the same cases under each
ActionsOpt = typer.Option(",".join(PAPER_ACTIONS), help="kinds kept and scored, or 'all'")
PairingOpt = typer.Option(
    Pairing.EACH_COMMAND,
    help="how commands pair with sees: each-command (every action command with the latest see"
    " before it), first-command (only the first after each see), answer (a case per see from its"
    " first datagram: the body command, with the neck, view, attention and say beside it)",
)


def evaluate_command(
    train: list[Path] = typer.Option(..., exists=True, dir_okay=False, help="training logs"),
    test: list[Path] = typer.Option([], exists=True, dir_okay=False, help="test logs"),
    base_size: str = typer.Option("350", help="cases drawn for the base, or 'all'"),
    test_size: str = typer.Option("3000", help="test cases drawn, or 'all'"),
    weights: str = typer.Option("equal", help="equal | expert | w_ball,...,w_unknown | FILE"),
    agent: str = typer.Option("krislet", help="whose expert weights 'expert' means"),
    k: int = typer.Option(1, min=1, max=64, help="neighbours"),
    matching: Matching = typer.Option(Matching.GREEDY, help="how players are paired"),
    form: Form = typer.Option(Similarity().form, help="the similarity form"),
    penalty: float = typer.Option(Similarity().penalty, help="unmatched penalty (summed form)"),
    falloff: float = typer.Option(Similarity().falloff, help="distance at which it halves (m)"),
    pair: PairCost = typer.Option(Similarity().pair, help="a matched pair's cost"),
    presence: Presence = typer.Option(Similarity().presence, help=PRESENCE_HELP),
    selection: Selection = typer.Option(Selection.NEAREST, help="action parameters from"),
    vote: Vote = typer.Option(
        Vote.RANKED, help="how the k neighbours' kinds count: by rank, or majority (the paper)"
    ),
    reuse: Reuse = typer.Option(
        Reuse.ADAPTED, help="parameters carried over relative to the scene, or verbatim (paper)"
    ),
    actions: str = ActionsOpt,
    pairing: Pairing = PairingOpt,
    neck: NeckReuse = typer.Option(NeckReuse.VERBATIM, help=NECK_HELP),
    seed: int = typer.Option(0, help="sampling seed"),
    cv: bool = typer.Option(False, "--cv", help="leave-one-log-out over all given logs"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Accuracy, per-action precision/recall/F1, global F and the confusion matrix."""
    try:
        w = resolve_weights(weights, agent)
        settings = EvaluationSettings(
            base_size=_size(base_size),
            test_size=_size(test_size),
            k=k,
            similarity=Similarity(
                form=form,
                matching=matching,
                penalty=penalty,
                falloff=falloff,
                pair=pair,
                presence=presence,
            ),
            selection=selection,
            vote=vote,
            reuse=reuse,
            actions=parse_actions(actions),
            pairing=pairing,
            neck=neck,
            seed=seed,
        )
    except ValueError as e:
        raise typer.BadParameter(str(e)) from None
    if not cv and not test:
        raise typer.BadParameter("give --test logs, or --cv for leave-one-log-out")
    with Progress(disable=as_json, transient=True) as bar:
        task = bar.add_task("retrieving", total=None)

        def tick(i: int) -> None:
            bar.update(task, completed=i)

        try:
            if cv:
                result: Evaluation | CrossValidation = cross_validate(
                    [*train, *test], w, settings, tick
                )
            else:
                tr, _ = load_cases(train, actions=settings.actions, pairing=pairing)
                te, _ = load_cases(test, actions=settings.actions, pairing=pairing)
                bar.update(task, total=min(len(te), settings.test_size or len(te)))
                result = evaluate(tr, te, w, settings, tick)
        except ValueError as e:
            typer.echo(f"error: {e}", err=True)
            raise typer.Exit(2) from None
    if as_json:
        typer.echo(json.dumps(result.to_json(), indent=2))
        return
    _print(result)


def _print(result: Evaluation | CrossValidation) -> None:
    console = Console()
    if isinstance(result, CrossValidation):
        j = result.to_json()
        console.print(
            f"leave-one-log-out over {len(result.folds)} logs: accuracy "
            f"{j['accuracy_mean']:.4f} ± {j['accuracy_std']:.4f}, global F "
            f"{j['global_f_mean']:.4f} ± {j['global_f_std']:.4f}"
        )
        return
    m = result.metrics
    console.print(
        f"base {result.base_size} cases, test {result.test_size} cases, weights {result.weights}"
    )
    console.print(
        f"accuracy {m.accuracy:.4f}   global F {m.global_f:.4f}   parameter agreement "
        f"{result.parameter_agreement:.4f} ({result.reuse} reuse)"
    )
    table = Table("action", "precision", "recall", "F1", "support", "parameters agree")
    for kind, s in m.per_action.items():
        pa = result.parameter_agreement_by_kind.get(kind)
        table.add_row(
            kind, f"{s.precision:.3f}", f"{s.recall:.3f}", f"{s.f1:.3f}", str(s.support),
            "" if pa is None else f"{pa:.3f}",
        )  # fmt: skip
    console.print(table)
    if result.answers is not None:
        console.print(
            f"answers: body kind and every extra kind right in {result.answers.exact:.4f}"
        )
        extras = Table(
            "beside the body command", "precision", "recall", "F1", "support", "effect agrees"
        )
        for kind, s in result.answers.extras.items():
            agreed = result.answers.agreement.get(kind)
            extras.add_row(
                kind, f"{s.precision:.3f}", f"{s.recall:.3f}", f"{s.f1:.3f}", str(s.support),
                "" if agreed is None else f"{agreed:.3f}",
            )  # fmt: skip
        console.print(extras)
    for rule in result.adaptation.rules:
        console.print(f"adapts: {rule.describe()}")
    labels = sorted({p for row in m.confusion.values() for p in row})
    conf = Table("actual \\ predicted", *labels)
    for actual, row in m.confusion.items():
        conf.add_row(actual, *(str(row.get(p, 0)) for p in labels))
    console.print(conf)
