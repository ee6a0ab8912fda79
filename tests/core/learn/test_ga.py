"""The GA: reproducible, reports and stops as asked, and learns on real data."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from understudy.cases.pairing import read_cases
from understudy.learn.ga import CHUNK, GASettings, Progress, evolve
from understudy.learn.tensor import BatchedKnn, DirectKnn, DistanceTensor
from understudy.learn.training import Cases, Plan, train
from understudy.retrieve.index import CaseIndex

TARGET = np.array([0.4, 0.2, 0.0, 0.05, 0.35, 0.0, 0.0])


def toy(w: np.ndarray) -> np.ndarray:  # type: ignore[type-arg]
    return np.asarray(1.0 - np.abs(w - TARGET).sum(axis=1))


def test_same_seed_same_weights_and_history() -> None:
    s = GASettings(population=12, generations=40, seed=11)
    a, b = evolve(toy, s), evolve(toy, s)
    assert a.weights == b.weights
    assert a.best_per_generation == b.best_per_generation
    assert a.mean_per_generation == b.mean_per_generation
    assert evolve(toy, GASettings(population=12, generations=40, seed=12)).weights != a.weights


def test_learns_a_known_optimum_and_never_forgets_the_best() -> None:
    r = evolve(toy, GASettings(population=30, generations=300, seed=2))
    assert r.fitness > 0.95
    assert np.abs(r.weights.as_array() - TARGET).sum() < 0.05
    assert all(np.diff(r.best_per_generation) >= 0)
    assert (
        r.fitness == r.best_per_generation[-1] == pytest.approx(toy(r.weights.as_array()[None])[0])
    )
    assert min(r.weights.values) >= 0 and sum(r.weights.values) == pytest.approx(1.0)


def test_first_generation_holds_equal_weights() -> None:
    seen: list[np.ndarray] = []  # type: ignore[type-arg]

    def fit(w: np.ndarray) -> np.ndarray:  # type: ignore[type-arg]
        seen.append(w.copy())
        return np.asarray(w[:, 0])

    evolve(fit, GASettings(population=5, generations=1))
    np.testing.assert_allclose(seen[0][0], np.full(7, 1 / 7))


def test_progress_every_generation_and_cancel() -> None:
    reports: list[Progress] = []

    def stop_at_5(p: Progress) -> bool:
        reports.append(p)
        return p.generation < 5

    r = evolve(toy, GASettings(population=8, generations=100), stop_at_5)
    assert r.stop_reason == "cancelled" and r.generations == 5
    assert [p.generation for p in reports] == [1, 2, 3, 4, 5]
    assert all(p.generations == 100 and p.eta_s >= 0 for p in reports)
    assert reports[-1].best == r.fitness


def test_a_stop_lands_inside_a_generation_and_scoring_is_chunked() -> None:
    sizes: list[int] = []

    def fit(w: np.ndarray) -> np.ndarray:  # type: ignore[type-arg]
        sizes.append(len(w))
        return toy(w)

    # asked before the generation, then between chunks: the third ask stops it
    asks = iter([False, False, True])
    r = evolve(fit, GASettings(population=1000, generations=5), stop=lambda: next(asks))
    assert sizes == [CHUNK, CHUNK] and r.stop_reason == "cancelled" and r.generations == 0
    whole = evolve(fit, GASettings(population=1000, generations=1))
    assert max(sizes) == CHUNK and whole.generations == 1  # never more than a chunk at once


def test_early_stopping() -> None:
    r = evolve(lambda w: np.zeros(len(w)), GASettings(population=6, generations=500, patience=7))
    assert r.stop_reason == "early-stopped"
    assert r.generations == 8  # the first, then seven without improvement


def test_unchanged_individuals_are_not_rescored() -> None:
    scored = 0

    def fit(w: np.ndarray) -> np.ndarray:  # type: ignore[type-arg]
        nonlocal scored
        scored += len(w)
        return toy(w)

    s = GASettings(population=20, generations=30, crossover_rate=0.5, mutation_rate=0.05)
    evolve(fit, s)
    assert scored < 20 * 30 - 2 * 29  # at least the elites are never rescored


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"population": 1}, "population"),
        ({"generations": 0}, "generations"),
        ({"tournament": 0}, "tournament"),
        ({"mutation_rate": 1.5}, "mutation_rate"),
        ({"crossover_rate": float("nan")}, "crossover_rate"),
        ({"mutation_scale": -1.0}, "mutation_scale"),
        ({"elitism": 50}, "elitism"),
        ({"patience": 0}, "patience"),
        ({"k": 0}, "k must"),
    ],
)
def test_nonsense_settings_are_refused(kwargs: dict[str, float], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        GASettings(**kwargs)  # type: ignore[arg-type]


def test_settings_from_json() -> None:
    s = GASettings(population=10, patience=None, mutation_scale=0.2)
    assert GASettings.from_mapping(s.to_json()) == s
    with pytest.raises(ValueError, match="unknown GA settings"):
        GASettings.from_mapping({"populaton": 10})
    with pytest.raises(ValueError, match="population must be an integer"):
        GASettings.from_mapping({"population": "many"})
    with pytest.raises(ValueError, match="mutation_rate must be a number"):
        GASettings.from_mapping({"mutation_rate": True})


def test_batched_and_direct_fitness_run_the_same_ga(krislet_logs_anywhere: list[Path]) -> None:
    cases, _ = read_cases(krislet_logs_anywhere[-5])
    base, val = cases[:200:2], cases[1:120:3]
    index = CaseIndex.build([c.scene for c in base], [c.action for c in base])
    actual = [c.action.kind for c in val]
    tensor = DistanceTensor.build(index, [c.scene for c in val], actual)
    s = GASettings(population=6, generations=3, seed=4)
    batched = evolve(BatchedKnn(tensor).fitness, s)
    direct = evolve(DirectKnn(index, [c.scene for c in val], actual).fitness, s)
    assert batched.weights == direct.weights
    assert batched.best_per_generation == direct.best_per_generation
    # and it learns: better than equal weights on the validation cases it was fitted to
    assert batched.fitness >= BatchedKnn(tensor).fitness(np.full((1, 7), 1 / 7))[0]


def test_features_lengthen_the_genome_and_only_then() -> None:
    seen: list[int] = []

    def fit(w: np.ndarray) -> np.ndarray:
        seen.append(w.shape[1])
        out: np.ndarray = -np.abs(w - np.eye(w.shape[1])[-1]).sum(axis=1)
        return out

    plain = GASettings(population=8, generations=20, seed=3)
    assert plain.genes == 7 and "features" not in plain.to_json()
    r = evolve(fit, plain)
    assert set(seen) == {7} and not r.weights.has_features
    seen.clear()
    with_features = GASettings(population=8, generations=20, seed=3, features=True)
    assert with_features.genes == 12
    assert GASettings.from_mapping(with_features.to_json()) == with_features
    r = evolve(fit, with_features)
    assert set(seen) == {12}
    assert r.weights.has_features and r.weights.feature_mapping()["memory"] > 0.5
    with pytest.raises(ValueError, match="features must be true or false"):
        GASettings.from_mapping({"features": 1})


def test_training_with_features_uses_the_cases_contexts(pitch_logs: list[Path]) -> None:
    cases, _ = read_cases(pitch_logs[0])
    data = Cases([c.scene for c in cases], [c.action for c in cases], [c.context for c in cases])
    assert data.pick([3, 1]).contexts == [cases[3].context, cases[1].context]
    ga = GASettings(population=6, generations=3, seed=2, features=True)
    trained = train(data, None, Plan(base=120, validation=150, test=150, ga=ga))
    assert len(trained.ga.best_per_generation) == 3
    assert set(trained.test_metrics) == {"learned"}
    # the same run without features learns seven weights from the same split
    plain = train(
        data, None, Plan(base=120, validation=150, test=150, ga=replace(ga, features=False))
    )
    assert not plain.weights.has_features and plain.split == trained.split
