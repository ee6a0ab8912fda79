"""The GA benchmark: the paper's full GA protocol, timed, next to direct k-NN fitness.

The batched GA computes the distance tensor once and scores a generation with one matrix
product; the reference runs the same GA (same seed, same operators) with `DirectKnn`, a k-NN
query per validation case per individual. The direct GA runs a few generations on a prefix of
the validation cases; its cost is linear in the number of cases (one independent query each),
so `direct_s_per_generation` scales the measurement to the full validation set, and the batched
GA is run over the same prefix to show that both give the same fitness history.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from understudy.evaluate.offline import load_cases
from understudy.learn.ga import GASettings, evolve
from understudy.learn.tensor import BatchedKnn, DirectKnn, DistanceTensor
from understudy.learn.training import sample_split
from understudy.retrieve.index import CaseIndex

__all__ = ["run_ga_bench"]


def run_ga_bench(
    train: Sequence[Path],
    test: Sequence[Path],
    *,
    base: int = 350,
    validation: int = 3000,
    test_size: int = 3000,
    population: int = 50,
    generations: int = 1000,
    direct_generations: int = 2,
    direct_cases: int = 100,
    seed: int = 0,
    stage: Callable[[str, int | None], None] = lambda _what, _total: None,
    generation: Callable[[int], None] = lambda _done: None,
) -> dict[str, Any]:
    """The full protocol on these logs, timed stage by stage, and the direct GA beside it.

    `stage(what, total)` says what runs now (with its number of steps, if known) and
    `generation(done)` counts the batched GA's generations. Raises ValueError when the logs
    hold too few cases for the split.
    """
    t0 = time.perf_counter()
    (train_cases, train_logs), (test_cases, test_logs) = load_cases(train), load_cases(test)
    load_s = time.perf_counter() - t0
    malformed = sum(s.malformed for s in (*train_logs, *test_logs))
    stage("the distance tensor", None)

    t0 = time.perf_counter()
    split = sample_split(
        len(train_cases),
        len(test_cases),
        base,
        validation,
        test_size,
        np.random.default_rng(seed),
    )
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
    stage("GA generations", generations)
    result = evolve(batched.fitness, settings, lambda p: generation(p.generation))
    stage("the direct GA, for comparison", None)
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
    late = vt.late[:n] if vt.late is not None else None
    sub = DistanceTensor(vt.terms[:, :n], vt.actual[:n], vt.base_kinds, vt.kind_names, late)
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
        "malformed_lines": malformed,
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
