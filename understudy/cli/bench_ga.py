"""`understudy bench ga`: the paper's full GA protocol, timed, next to direct k-NN fitness.

The batched GA computes the distance tensor once and scores a generation with one matrix
product; the reference runs the same GA (same seed, same operators) with `DirectKnn`, a k-NN
query per validation case per individual. The direct GA runs a few generations on a prefix of
the validation cases; its cost is linear in the number of cases (one independent query each),
so `direct_s_per_generation` scales the measurement to the full validation set, and the batched
GA is run over the same prefix to show that both give the same fitness history.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import typer
from rich.progress import Progress, TaskID

from understudy.cli.experiment import load_cases
from understudy.cli.progress import progress
from understudy.learn.ga import GASettings, evolve
from understudy.learn.tensor import BatchedKnn, DirectKnn, DistanceTensor
from understudy.learn.training import sample_split
from understudy.retrieve.index import CaseIndex
from understudy.retrieve.weights import Weights

__all__ = ["ga"]

_SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "krislet-classic"


def _default(games: str) -> list[Path]:
    return sorted(p for g in games for p in (_SHARED / f"game{g}").glob("*.lsf.gz"))


def ga(
    train: list[Path] | None = typer.Option(
        None,
        exists=True,
        dir_okay=False,
        help="training logs (default: shared Krislet game1, game2)",
    ),
    test: list[Path] | None = typer.Option(
        None, exists=True, dir_okay=False, help="test logs (default: shared Krislet game3)"
    ),
    base: int = typer.Option(350, min=1),
    validation: int = typer.Option(3000, min=1),
    test_size: int = typer.Option(3000, "--test-size", min=1),
    population: int = typer.Option(50, min=2),
    generations: int = typer.Option(1000, min=1),
    direct_generations: int = typer.Option(2, min=1, help="generations of the direct GA"),
    direct_cases: int = typer.Option(100, min=1, help="validation cases the direct GA scores"),
    seed: int = typer.Option(0),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Time the full protocol (350/3,000, population 50, 1,000 generations) end to end."""
    train = train or _default("12")
    test = test or _default("3")
    if not train or not test:
        raise typer.BadParameter("no logs: give --train and --test (shared Krislet logs absent)")
    with progress(as_json) as bar:
        stage = bar.add_task("reading the logs", total=None)
        out = _run(
            train,
            test,
            base,
            validation,
            test_size,
            population,
            generations,
            direct_generations,
            direct_cases,
            seed,
            bar,
            stage,
        )
    if as_json:
        typer.echo(json.dumps(out, indent=2))
        return
    s = out["stages_s"]
    typer.echo(
        f"full protocol {out['full_protocol_s']:.1f} s (tensor {s['tensor']:.1f}, prepare "
        f"{s['prepare']:.2f}, GA {s['ga']:.1f}, test {s['test']:.1f}; logs read in "
        f"{out['load_logs_s']:.1f} s)\n"
        f"per generation: batched {out['batched_s_per_generation'] * 1e3:.1f} ms, direct "
        f"{out['direct_s_per_generation']:.1f} s (measured on {out['direct_measured']['cases']} "
        f"cases), ratio {out['speedup']:.0f}x\n"
        f"learned {Weights.from_mapping(out['weights'])} -> test accuracy "
        f"{out['test_accuracy']:.4f}, global F {out['test_global_f']:.4f}"
    )


def _run(
    train: list[Path],
    test: list[Path],
    base: int,
    validation: int,
    test_size: int,
    population: int,
    generations: int,
    direct_generations: int,
    direct_cases: int,
    seed: int,
    bar: Progress,
    stage: TaskID,
) -> dict[str, Any]:
    t0 = time.perf_counter()
    train_cases, test_cases = load_cases(train), load_cases(test)
    load_s = time.perf_counter() - t0
    bar.update(stage, description="the distance tensor")

    t0 = time.perf_counter()
    try:
        split = sample_split(
            len(train_cases),
            len(test_cases),
            base,
            validation,
            test_size,
            np.random.default_rng(seed),
        )
    except ValueError as e:
        raise typer.BadParameter(str(e)) from None
    b = [train_cases[i] for i in split.base]
    index = CaseIndex.build([c.scene for c in b], [c.action for c in b])
    val = [train_cases[i] for i in split.validation]
    val_scenes, val_kinds = [c.scene for c in val], [c.action.kind for c in val]
    vt = DistanceTensor.build(index, val_scenes, val_kinds)
    tensor_s = time.perf_counter() - t0

    t0 = time.perf_counter()
    batched = BatchedKnn(vt)
    prepare_s = time.perf_counter() - t0

    settings = GASettings(population=population, generations=generations, seed=seed)
    bar.update(stage, description="GA generations", total=generations)
    result = evolve(batched.fitness, settings, lambda p: bar.update(stage, completed=p.generation))
    bar.update(stage, description="the direct GA, for comparison", total=None)
    ga_s = result.elapsed_s

    t0 = time.perf_counter()
    tst = [test_cases[i] for i in split.test]
    tt = DistanceTensor.build(index, [c.scene for c in tst], [c.action.kind for c in tst])
    test_metrics = BatchedKnn(tt).metrics(result.weights.as_array())
    test_s = time.perf_counter() - t0

    # the same GA, direct fitness, on a prefix of the validation cases
    n = min(direct_cases, len(val))
    short = GASettings(population=population, generations=direct_generations, seed=seed)
    direct = evolve(DirectKnn(index, val_scenes[:n], val_kinds[:n]).fitness, short)
    sub = DistanceTensor(vt.terms[:, :n], vt.actual[:n], vt.base_kinds, vt.kind_names)
    again = evolve(BatchedKnn(sub).fitness, short)
    direct_per_gen = direct.elapsed_s / direct.generations * (len(val) / n)
    batched_per_gen = ga_s / result.generations
    out = {
        "full_protocol_s": tensor_s + prepare_s + ga_s + test_s,
        "batched_s_per_generation": batched_per_gen,
        "direct_s_per_generation": direct_per_gen,
        "speedup": direct_per_gen / batched_per_gen,
        "stages_s": {"tensor": tensor_s, "prepare": prepare_s, "ga": ga_s, "test": test_s},
        "load_logs_s": load_s,
        "direct_measured": {
            "cases": n,
            "generations": direct.generations,
            "elapsed_s": direct.elapsed_s,
            "same_history_as_batched": direct.best_per_generation == again.best_per_generation
            and direct.weights == again.weights,
        },
        "protocol": {
            "base": base,
            "validation": len(val),
            "test": len(tst),
            "population": population,
            "generations": result.generations,
            "seed": seed,
        },
        "kept_cases_per_query": batched.distances_kept(),
        "validation_fitness": result.fitness,
        "test_accuracy": test_metrics.accuracy,
        "test_global_f": test_metrics.global_f,
        "weights": result.weights.to_mapping(),
    }
    return out
