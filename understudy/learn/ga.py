"""A genetic algorithm that learns the seven per-type weights, as in the paper.

An individual is a weight set (seven non-negative numbers summing to 1; twelve with
`features`, the context features' after the types'). Its fitness is the
global F (mean per-action F-measure) of k-NN classification of validation cases against the
base cases: a `Fitness` callable maps a population (P, 7) to (P,) fitnesses, and the batched one
(`understudy.learn.tensor.BatchedKnn.fitness`) scores a whole generation in one matrix product.

Each generation: score the individuals that changed, keep the `elitism` best unchanged, and fill
the rest with children of tournament-selected parents (uniform crossover, then Gaussian mutation
of each weight with probability `mutation_rate`, clipped at 0 and renormalised). The first
population is the equal weight set plus uniform draws from the simplex. The same seed and the
same fitness give the same weights.

The fitness scores at most `CHUNK` individuals a call: its memory grows with the individuals it
scores at once (a (P, queries) prediction and more), and between two calls a `stop` callable is
asked, so a cancel lands inside a generation however large the population.

>>> import numpy as np
>>> target = np.array([0.4, 0.2, 0.0, 0.0, 0.4, 0.0, 0.0])
>>> fit = lambda w: 1.0 - np.abs(w - target).sum(axis=1)
>>> r = evolve(fit, GASettings(population=20, generations=200, seed=1))
>>> r.fitness > 0.9, r.generations, r.stop_reason
(True, 200, 'completed')
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, fields

import numpy as np
import numpy.typing as npt

from understudy.retrieve.weights import FEATURES, Weights
from understudy.soccer.scene import OBJECT_TYPES

__all__ = [
    "CHUNK",
    "Fitness",
    "GAResult",
    "GASettings",
    "Progress",
    "ProgressCallback",
    "Stop",
    "evolve",
]

F64 = npt.NDArray[np.float64]
Fitness = Callable[[F64], F64]
N_TYPES = len(OBJECT_TYPES)
CHUNK = 64  # individuals per fitness call (the batched fitness is no slower per individual)


@dataclass(frozen=True, slots=True)
class GASettings:
    """The GA's settings; the defaults are the paper's (population 50, 1,000 generations)."""

    population: int = 50
    generations: int = 1000
    tournament: int = 3  # individuals drawn per tournament; the fittest is a parent
    crossover_rate: float = 0.9  # probability that a child mixes two parents (else copies one)
    mutation_rate: float = 0.15  # probability that each weight of a child is perturbed
    mutation_scale: float = 0.1  # standard deviation of the Gaussian perturbation
    elitism: int = 2  # the best individuals carried over unchanged
    patience: int | None = None  # early stopping: generations without improvement; None: never
    k: int = 1  # neighbours in the fitness's k-NN
    seed: int = 0
    features: bool = False  # learn the context features' weights too (a genome of 12, not 7)

    def __post_init__(self) -> None:
        problems = []
        if self.population < 2:
            problems.append("population must be at least 2")
        if self.generations < 1:
            problems.append("generations must be at least 1")
        if not 1 <= self.tournament <= max(1, self.population):
            problems.append("tournament must be between 1 and the population")
        for name in ("crossover_rate", "mutation_rate"):
            v = getattr(self, name)
            if not (math.isfinite(v) and 0.0 <= v <= 1.0):
                problems.append(f"{name} must be between 0 and 1")
        if not (math.isfinite(self.mutation_scale) and self.mutation_scale >= 0):
            problems.append("mutation_scale must be finite and non-negative")
        if not 0 <= self.elitism < self.population:
            problems.append("elitism must be at least 0 and less than the population")
        if self.patience is not None and self.patience < 1:
            problems.append("patience must be at least 1 (or None for no early stopping)")
        if self.k < 1:
            problems.append("k must be at least 1")
        if problems:
            raise ValueError("; ".join(problems))

    @property
    def genes(self) -> int:
        """The genome's length: the seven types, and the features when they are learned."""
        return N_TYPES + (len(FEATURES) if self.features else 0)

    def to_json(self) -> dict[str, object]:
        out = asdict(self)
        if not self.features:  # the shape of every job stored before there were features
            del out["features"]
        return out

    @classmethod
    def from_mapping(cls, m: Mapping[str, object]) -> GASettings:
        """Settings from a JSON object; unknown keys are an error, missing ones the default."""
        known = {f.name for f in fields(cls)}
        unknown = set(m) - known
        if unknown:
            raise ValueError(f"unknown GA settings {sorted(unknown)}; expected {sorted(known)}")
        ints = {"population", "generations", "tournament", "elitism", "patience", "k", "seed"}
        for key, v in m.items():
            if key == "patience" and v is None:
                continue
            if key == "features":
                if not isinstance(v, bool):
                    raise ValueError(f"GA setting features must be true or false, got {v!r}")
                continue
            ok = isinstance(v, int) if key in ints else isinstance(v, int | float)
            if not ok or isinstance(v, bool):
                kind = "an integer" if key in ints else "a number"
                raise ValueError(f"GA setting {key} must be {kind}, got {v!r}")
        return cls(**m)  # type: ignore[arg-type]


@dataclass(frozen=True, slots=True)
class Progress:
    """What the GA reports after scoring each generation (1-based)."""

    generation: int
    generations: int
    best: float  # the best fitness so far
    mean: float  # this generation's mean fitness
    weights: Weights  # the best so far
    elapsed_s: float

    @property
    def eta_s(self) -> float:
        """Seconds left at the pace so far, if it runs all its generations."""
        return self.elapsed_s / self.generation * (self.generations - self.generation)


# Return False to cancel; anything else (None included) goes on.
ProgressCallback = Callable[[Progress], bool | None]
# Asked before each fitness call (and each generation): True cancels the run there.
Stop = Callable[[], bool]


@dataclass(frozen=True, slots=True)
class GAResult:
    weights: Weights
    fitness: float
    best_per_generation: tuple[float, ...]
    mean_per_generation: tuple[float, ...]
    stop_reason: str  # "completed", "early-stopped" or "cancelled"
    settings: GASettings
    elapsed_s: float

    @property
    def generations(self) -> int:
        return len(self.best_per_generation)

    def to_json(self) -> dict[str, object]:
        return {
            "weights": self.weights.to_mapping(),
            "fitness": self.fitness,
            "generations": self.generations,
            "best_per_generation": list(self.best_per_generation),
            "mean_per_generation": list(self.mean_per_generation),
            "stop_reason": self.stop_reason,
            "settings": self.settings.to_json(),
            "elapsed_s": self.elapsed_s,
        }


def _normalise(w: F64, fallback: F64) -> F64:
    total = w.sum(axis=1, keepdims=True)
    dead = total[:, 0] <= 0
    w = np.where(dead[:, None], fallback, w)
    return np.asarray(w / w.sum(axis=1, keepdims=True), dtype=np.float64)


def _score(fitness: Fitness, pop: F64, fit: F64, stop: Stop) -> bool:
    """Score the individuals not scored yet, `CHUNK` at a time; False where `stop` cut it."""
    if stop():
        return False
    todo = np.flatnonzero(np.isnan(fit))
    for i in range(0, len(todo), CHUNK):
        if i and stop():
            return False
        part = todo[i : i + CHUNK]
        fit[part] = fitness(pop[part])
    return True


def evolve(
    fitness: Fitness,
    settings: GASettings = GASettings(),
    progress: ProgressCallback | None = None,
    stop: Stop | None = None,
) -> GAResult:
    """Run the GA: the best weight set found for this fitness, and how the search went."""
    s = settings
    rng = np.random.default_rng(s.seed)
    start = time.perf_counter()
    n = s.genes
    pop = np.vstack([np.full((1, n), 1.0 / n), rng.dirichlet(np.ones(n), s.population - 1)])
    fit = np.full(s.population, np.nan)
    best_hist: list[float] = []
    mean_hist: list[float] = []
    best_w = pop[0]
    best_f = -np.inf
    since = 0
    reason = "completed"
    for g in range(1, s.generations + 1):
        if not _score(fitness, pop, fit, stop or (lambda: False)):
            reason = "cancelled"
            break
        i = int(np.argmax(fit))  # first of equal bests
        if fit[i] > best_f:
            best_f, best_w, since = float(fit[i]), pop[i].copy(), 0
        else:
            since += 1
        best_hist.append(best_f)
        mean_hist.append(float(fit.mean()))
        if progress is not None:
            report = Progress(
                g,
                s.generations,
                best_f,
                mean_hist[-1],
                Weights.of(best_w.tolist()),
                time.perf_counter() - start,
            )
            if progress(report) is False:
                reason = "cancelled"
                break
        if g == s.generations:
            break
        if s.patience is not None and since >= s.patience:
            reason = "early-stopped"
            break
        pop, fit = _next_generation(pop, fit, s, rng)
    return GAResult(
        Weights.of(best_w.tolist()),
        best_f,
        tuple(best_hist),
        tuple(mean_hist),
        reason,
        s,
        time.perf_counter() - start,
    )


def _next_generation(
    pop: F64, fit: F64, s: GASettings, rng: np.random.Generator
) -> tuple[F64, F64]:
    n = s.population
    order = np.argsort(-fit, kind="stable")
    elite = order[: s.elitism]
    children = n - s.elitism
    # tournaments: each row draws `tournament` contestants; the fittest (first on ties) wins
    contestants = rng.integers(0, n, size=(2, children, s.tournament))
    winners = np.take_along_axis(contestants, fit[contestants].argmax(axis=2)[..., None], 2)[..., 0]
    a, b = pop[winners[0]], pop[winners[1]]
    cross = rng.random(children) < s.crossover_rate
    genes = pop.shape[1]
    mask = rng.random((children, genes)) < 0.5
    kids = np.where(cross[:, None] & mask, b, a)
    mutate = rng.random((children, genes)) < s.mutation_rate
    noise = rng.normal(0.0, s.mutation_scale, size=(children, genes))
    kids = np.clip(kids + np.where(mutate, noise, 0.0), 0.0, None)
    # a child identical to its first parent keeps it exactly, and its fitness: no rescoring
    unchanged = ~(cross & (mask & (a != b)).any(axis=1)) & ~mutate.any(axis=1)
    kids = np.where(unchanged[:, None], a, _normalise(kids, a))
    kid_fit = np.where(unchanged, fit[winners[0]], np.nan)
    return np.vstack([pop[elite], kids]), np.concatenate([fit[elite], kid_fit])
