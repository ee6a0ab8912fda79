"""One weight-learning run: split the cases, learn weights on validation cases, score on test.

The GA's fitness sees only the validation cases, drawn (disjoint from the case base) from the
training cases; the reported metrics are on test cases it never saw: drawn from a separate test
set when there is one, otherwise a third disjoint part of the training cases. The trainer
service, `understudy train` and each run of `understudy experiment` all go through `train`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from understudy.cases.context import CaseContext
from understudy.evaluate.metrics import Metrics
from understudy.learn.ga import GAResult, GASettings, ProgressCallback, Stop, evolve
from understudy.learn.tensor import BatchedKnn, DistanceTensor
from understudy.protocol import Command
from understudy.retrieve.index import CaseIndex
from understudy.retrieve.similarity import Similarity
from understudy.retrieve.weights import Weights
from understudy.soccer.scene import Scene

__all__ = ["Cases", "Plan", "Split", "Trained", "sample_split", "train"]


@dataclass(frozen=True, slots=True)
class Cases:
    """Scenes and the actions that answered them, in storage order."""

    scenes: Sequence[Scene]
    actions: Sequence[Command]
    contexts: Sequence[CaseContext | None] | None = None  # None: not known (no features)

    def __post_init__(self) -> None:
        if len(self.scenes) != len(self.actions):
            raise ValueError("one action per scene")
        if self.contexts is not None and len(self.contexts) != len(self.scenes):
            raise ValueError("one context per scene")

    def __len__(self) -> int:
        return len(self.scenes)

    def pick(self, positions: Sequence[int]) -> Cases:
        ctx = self.contexts
        return Cases(
            [self.scenes[i] for i in positions],
            [self.actions[i] for i in positions],
            None if ctx is None else [ctx[i] for i in positions],
        )

    def known_contexts(self) -> Sequence[CaseContext | None]:
        """The contexts, every one unknown (None) where the cases came without them."""
        return self.contexts if self.contexts is not None else [None] * len(self.scenes)

    def kinds(self) -> list[str]:
        return [a.kind for a in self.actions]


@dataclass(frozen=True, slots=True)
class Split:
    """Positions of the base and validation cases (in the training cases) and of the test
    cases (in the test cases, or in the training cases when there are no separate ones)."""

    base: tuple[int, ...]
    validation: tuple[int, ...]
    test: tuple[int, ...]


def sample_split(
    n_train: int,
    n_test: int | None,
    base: int,
    validation: int,
    test: int,
    rng: np.random.Generator,
) -> Split:
    """Draw base, validation (and, without separate test cases, test) cases, disjoint, each
    sorted in storage order.

    >>> s = sample_split(10, 5, 3, 4, 2, np.random.default_rng(0))
    >>> len(s.base), len(s.validation), len(s.test), set(s.base) & set(s.validation)
    (3, 4, 2, set())
    >>> sample_split(10, None, 3, 4, 4, np.random.default_rng(0))
    Traceback (most recent call last):
    ...
    ValueError: base 3 + validation 4 + test 4 cases is more than the 10 training cases
    """
    if base < 1 or validation < 1 or test < 1:
        raise ValueError("base, validation and test sizes must be at least 1")
    own = n_test is None
    need = base + validation + (test if own else 0)
    if need > n_train:
        parts = f"base {base} + validation {validation}" + (f" + test {test}" if own else "")
        raise ValueError(f"{parts} cases is more than the {n_train} training cases")
    if n_test is not None and test > n_test:
        raise ValueError(f"test {test} cases is more than the {n_test} test cases")
    pick = rng.permutation(n_train)
    v_end = base + validation
    tests = (
        pick[v_end : v_end + test] if n_test is None else rng.choice(n_test, test, replace=False)
    )
    return Split(
        tuple(sorted(int(i) for i in pick[:base])),
        tuple(sorted(int(i) for i in pick[base:v_end])),
        tuple(sorted(int(i) for i in tests)),
    )


@dataclass(frozen=True, slots=True)
class Plan:
    """What one run does: sizes, the GA's settings (its seed seeds the split too), similarity."""

    base: int = 350
    validation: int = 3000
    test: int = 3000
    ga: GASettings = field(default_factory=GASettings)
    similarity: Similarity = field(default_factory=Similarity)

    def to_json(self) -> dict[str, object]:
        s = self.similarity
        return {
            "base": self.base,
            "validation": self.validation,
            "test": self.test,
            "ga": self.ga.to_json(),
            "similarity": {
                "form": str(s.form),
                "matching": str(s.matching),
                "penalty": s.penalty,
                "falloff": s.falloff,
                "pair": str(s.pair),
                "presence": str(s.presence),
            },
        }


@dataclass(frozen=True, slots=True)
class Trained:
    ga: GAResult
    split: Split
    test_metrics: dict[str, Metrics]  # weight set name -> metrics on the test cases

    @property
    def weights(self) -> Weights:
        return self.ga.weights


def train(
    cases: Cases,
    test_cases: Cases | None,
    plan: Plan,
    compare: dict[str, Weights] | None = None,
    progress: ProgressCallback | None = None,
    stop: Stop | None = None,
) -> Trained:
    """Learn weights; score them (as "learned") and any weight sets to compare on the test;
    a run `stop` cut short scores nothing on the test (no test_metrics)."""
    rng = np.random.default_rng(plan.ga.seed)
    split = sample_split(
        len(cases),
        None if test_cases is None else len(test_cases),
        plan.base,
        plan.validation,
        plan.test,
        rng,
    )
    base = cases.pick(split.base)
    features = plan.ga.features
    index = CaseIndex.build(
        base.scenes, base.actions, plan.similarity, base.known_contexts() if features else None
    )
    val = cases.pick(split.validation)
    tst = (cases if test_cases is None else test_cases).pick(split.test)
    vt = DistanceTensor.build(
        index, val.scenes, val.kinds(), val.known_contexts() if features else None
    )
    ga = evolve(BatchedKnn(vt, plan.ga.k).fitness, plan.ga, progress, stop)
    if stop is not None and ga.stop_reason == "cancelled":
        return Trained(ga, split, {})  # nobody waits for the test's tensor of a stopped run
    tt = DistanceTensor.build(
        index, tst.scenes, tst.kinds(), tst.known_contexts() if features else None
    )
    scorer = BatchedKnn(tt, plan.ga.k)
    weights = {**(compare or {}), "learned": ga.weights}
    return Trained(ga, split, {n: scorer.metrics(tt.row(w)) for n, w in weights.items()})
