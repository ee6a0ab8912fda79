"""`understudy sweep`: weigh what a see does not show (the last action, the play mode) exactly."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from understudy.cases.pairing import Pairing
from understudy.cli.argv import PRESENCE_HELP
from understudy.cli.evaluate import ActionsOpt, PairingOpt, parse_actions
from understudy.cli.weights import resolve_weights
from understudy.evaluate.offline import load_cases
from understudy.learn.sweep import CATEGORICAL, sweep_features
from understudy.retrieve.similarity import PairCost, Presence, Similarity

__all__ = ["sweep_command"]


def sweep_command(
    train: list[Path] = typer.Option(..., exists=True, dir_okay=False, help="training logs"),
    weights: str = typer.Option("expert", help="the types' weights: equal | expert | w,... | FILE"),
    agent: str = typer.Option("krislet", help="whose expert weights 'expert' means"),
    feature: list[str] = typer.Option(
        list(CATEGORICAL), help=f"features swept, in turn: {', '.join(CATEGORICAL)}"
    ),
    pair: PairCost = typer.Option(Similarity().pair, help="a matched pair's cost"),
    presence: Presence = typer.Option(Similarity().presence, help=PRESENCE_HELP),
    actions: str = ActionsOpt,
    pairing: Pairing = PairingOpt,
    out: Path | None = typer.Option(None, help="write the weight set here (for --weights FILE)"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Weigh the last action and the play mode by the global F of 1-NN on held-out matches of
    the training logs, at every weight at once; print the curves and the weight set."""
    try:
        w = resolve_weights(weights, agent)
        for f in feature:
            if f not in CATEGORICAL:
                raise ValueError(f"--feature {f!r}: expected one of {', '.join(CATEGORICAL)}")
        cases, _ = load_cases(train, actions=parse_actions(actions), pairing=pairing)
        chosen, sweeps = sweep_features(cases, w, feature, Similarity(pair=pair, presence=presence))
    except ValueError as e:
        typer.echo(f"error: {e}", err=True)
        raise typer.Exit(2) from None
    result = {
        "weights": {**chosen.to_mapping(), **chosen.feature_mapping()},
        "sweeps": [s.to_json() for s in sweeps],
    }
    if out is not None:
        out.write_text(json.dumps(result, indent=2) + "\n")
    if as_json:
        typer.echo(json.dumps(result, indent=2))
        return
    for s in sweeps:
        verdict = (
            f"weight {s.weight:.4f}: held-out global F {s.baseline:.4f} -> {s.best:.4f}"
            if s.weight
            else f"weight 0: no gain over its absence beyond chance (F {s.baseline:.4f})"
        )
        typer.echo(f"{s.feature:>11}: {verdict} over {s.queries:,} cases")
    typer.echo(f"weights: {chosen}")
