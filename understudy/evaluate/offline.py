"""The paper's evaluation: cases from training logs, a base drawn from them, test cases drawn from
other logs, and how well k-NN retrieval reproduces the observed actions.

Which commands count: the paper scores kick, dash and turn. `actions` (default those three)
filters both the base and the test cases, so the `move` before kick-off, `turn_neck`, `say` and
the like neither become answers nor get scored; `actions=None` keeps every action kind.
"""

from __future__ import annotations

import random
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from understudy.cases.case import Case
from understudy.cases.context import head_angle
from understudy.cases.pairing import LogSummary, Pairing, read_cases
from understudy.evaluate.metrics import ActionScore, Metrics, score, score_presence
from understudy.protocol import Command
from understudy.retrieve.index import CaseIndex
from understudy.retrieve.knn import Neighbour
from understudy.retrieve.similarity import Similarity
from understudy.retrieve.weights import Weights
from understudy.reuse.adaptation import Adaptation, CaseAttributes, Reuse
from understudy.reuse.agreement import agree
from understudy.reuse.selection import (
    NeckReuse,
    Selection,
    Vote,
    adapt_extras,
    answer_case,
    head_aim,
    select_action,
)

__all__ = [
    "PAPER_ACTIONS",
    "AnswerScore",
    "CrossValidation",
    "Evaluation",
    "EvaluationSettings",
    "cross_validate",
    "evaluate",
    "load_cases",
    "parameter_agreement",
    "predict",
    "predict_extras",
    "sample",
]

PAPER_ACTIONS: tuple[str, ...] = ("kick", "dash", "turn")


@dataclass(frozen=True, slots=True)
class EvaluationSettings:
    """Everything that decides an evaluation's figures besides the data."""

    base_size: int | None = 350  # None: every training case
    test_size: int | None = 3000  # None: every test case
    k: int = 1
    similarity: Similarity = Similarity()  # noqa: RUF009 - frozen, so sharing is safe
    selection: Selection = Selection.NEAREST
    vote: Vote = Vote.RANKED
    reuse: Reuse = Reuse.ADAPTED
    actions: tuple[str, ...] | None = PAPER_ACTIONS
    pairing: Pairing = Pairing.EACH_COMMAND
    neck: NeckReuse = NeckReuse.VERBATIM  # how a reused answer's turn_neck is carried over
    seed: int = 0


@dataclass(frozen=True)
class AnswerScore:
    """`Pairing.ANSWER`: how well the commands beside the body command are reproduced."""

    extras: dict[str, ActionScore]  # per extra kind: its presence in the answer predicted
    exact: float  # the share of answers whose body kind and set of extra kinds are both right
    # per extra kind, the share of the answers holding one whose predicted answer holds one of
    # the same effect (`agree`; a turn_neck by the head angle it ends at)
    agreement: dict[str, float] = field(default_factory=dict)

    @classmethod
    def of(
        cls,
        queries: Sequence[Case],
        predicted: Sequence[Command],
        extras: Sequence[tuple[Command, ...]],
    ) -> AnswerScore:
        """The score of predicted answers (body commands and their extras) against the cases'."""
        actual = [{c.kind for c in q.extras} for q in queries]
        guessed = [{c.kind for c in e} for e in extras]
        hits = sum(
            q.action.kind == p.kind and a == g
            for q, p, a, g in zip(queries, predicted, actual, guessed, strict=True)
        )
        agreed: dict[str, list[bool]] = {}
        for q, e in zip(queries, extras, strict=True):
            head = head_angle(q.context)
            mine = {c.kind: c for c in e}
            for c in q.extras:
                p = mine.get(c.kind)
                agreed.setdefault(c.kind, []).append(
                    p is not None and agree(_effect(p, head), _effect(c, head))
                )
        return cls(
            score_presence(actual, guessed),
            hits / len(queries) if queries else 0.0,
            {k: sum(v) / len(v) for k, v in sorted(agreed.items())},
        )

    def to_json(self) -> dict[str, object]:
        return {
            "exact": self.exact,
            "extras": {
                k: {
                    "precision": v.precision,
                    "recall": v.recall,
                    "f1": v.f1,
                    "support": v.support,
                    "agreement": self.agreement.get(k),
                }
                for k, v in self.extras.items()
            },
        }


def _effect(c: Command, head: float | None) -> Command:
    """A turn_neck as the head angle it ends at (from `head`, where known): turns from other
    head angles that end at one angle have one effect."""
    if c.kind != "turn_neck" or head is None or not c.numbers:
        return c
    return Command("turn_neck", (head_aim(c.numbers[0], head),))


@dataclass(frozen=True)
class Evaluation:
    metrics: Metrics
    base_size: int
    test_size: int
    weights: Weights
    summaries: list[LogSummary] = field(default_factory=list)
    # the share of test cases whose predicted command has the actual one's effect (kind and
    # arguments, `reuse.agreement.agree`), over all and by the actual kind
    parameter_agreement: float = 0.0
    parameter_agreement_by_kind: dict[str, float] = field(default_factory=dict)
    reuse: Reuse = Reuse.ADAPTED
    adaptation: Adaptation = field(default_factory=Adaptation)
    answers: AnswerScore | None = None  # under `Pairing.ANSWER`
    vote: Vote = Vote.RANKED

    def to_json(self) -> dict[str, object]:
        out = self.metrics.to_json()
        if self.answers is not None:
            out["answers"] = self.answers.to_json()
        out["parameter_agreement"] = self.parameter_agreement
        out["parameter_agreement_by_kind"] = self.parameter_agreement_by_kind
        out["reuse"] = str(self.reuse)
        out["vote"] = str(self.vote)
        out["adaptation"] = self.adaptation.to_json()
        out["base_size"] = self.base_size
        out["test_size"] = self.test_size
        out["weights"] = {**self.weights.to_mapping(), **self.weights.feature_mapping()}
        return out


def load_cases(
    paths: Sequence[str | Path],
    *,
    actions: Collection[str] | None = PAPER_ACTIONS,
    pairing: Pairing = Pairing.EACH_COMMAND,
) -> tuple[list[Case], list[LogSummary]]:
    """Every case of the given logs, in log order, and each log's summary."""
    cases: list[Case] = []
    summaries = []
    for p in paths:
        c, s = read_cases(p, pairing=pairing, kinds=actions)
        cases.extend(c)
        summaries.append(s)
    return cases, summaries


def sample(cases: Sequence[Case], size: int | None, rng: random.Random) -> list[Case]:
    """A random sample in stored order (all cases when size is None or not smaller)."""
    if size is None or size >= len(cases):
        return list(cases)
    picked = sorted(rng.sample(range(len(cases)), size))
    return [cases[i] for i in picked]


def predict(
    index: CaseIndex,
    queries: Sequence[Case],
    weights: Weights,
    k: int = 1,
    selection: Selection = Selection.NEAREST,
    progress: Callable[[int], None] | None = None,
    adaptation: CaseAttributes | None = None,
    vote: Vote = Vote.RANKED,
) -> list[Command]:
    """The command the imitator would send for each query case (adapted when the adaptation of
    the index's cases is given, verbatim otherwise)."""
    chosen = _predictions(index, queries, weights, k, selection, progress, adaptation, vote)
    return [c for c, _ in chosen]


def _predictions(
    index: CaseIndex,
    queries: Sequence[Case],
    weights: Weights,
    k: int,
    selection: Selection,
    progress: Callable[[int], None] | None,
    adaptation: CaseAttributes | None,
    vote: Vote = Vote.RANKED,
) -> list[tuple[Command, list[Neighbour]]]:
    """`predict`'s commands, each with the neighbours it was chosen from."""
    out = []
    for i, q in enumerate(queries):
        nb = index.knn(q.scene, weights, k, q.context)
        adapt = adaptation.adapter(q.scene) if adaptation is not None else None
        out.append((select_action(nb, index.actions, selection, adapt, vote), nb))
        if progress is not None:
            progress(i + 1)
    return out


def predict_extras(
    base: Sequence[Case],
    predicted: Sequence[tuple[Command, list[Neighbour]]],
    queries: Sequence[Case],
    neck: NeckReuse = NeckReuse.VERBATIM,
) -> list[tuple[Command, ...]]:
    """The extras (`Case.extras`) reused with each predicted body command: those of the nearest
    neighbour of the predicted kind, the case whose answer the imitator would send, carried
    over to the query as `adapt_extras` does under `neck`."""
    actions = [c.action for c in base]
    out = []
    for q, (command, nb) in zip(queries, predicted, strict=True):
        i = answer_case(nb, actions, command)
        out.append(
            ()
            if i is None
            else adapt_extras(
                base[i].extras, head_angle(base[i].context), head_angle(q.context), neck
            )
        )
    return out


def parameter_agreement(
    actual: Sequence[Command], predicted: Sequence[Command]
) -> tuple[float, dict[str, float]]:
    """The share of predictions with the actual command's effect, over all and by actual kind.

    >>> a = [Command("turn", (30.0,)), Command("dash", (50.0,))]
    >>> parameter_agreement(a, [Command("turn", (30.4,)), Command("dash", (80.0,))])
    (0.5, {'dash': 0.0, 'turn': 1.0})
    """
    if len(actual) != len(predicted):
        raise ValueError("one prediction per case")
    hits: dict[str, list[int]] = {}
    for a, p in zip(actual, predicted, strict=True):
        hits.setdefault(a.kind, []).append(int(agree(p, a)))
    total = sum(sum(h) for h in hits.values())
    by_kind = {k: sum(h) / len(h) for k, h in sorted(hits.items())}
    return (total / len(actual) if actual else 0.0), by_kind


def evaluate(
    train: Sequence[Case],
    test: Sequence[Case],
    weights: Weights,
    settings: EvaluationSettings = EvaluationSettings(),
    progress: Callable[[int], None] | None = None,
) -> Evaluation:
    """Draw the base from `train` and the test cases from `test`, retrieve, reuse, and score.

    Under adapted reuse the adaptation is learned from the base alone.
    """
    rng = random.Random(settings.seed)
    base = sample(train, settings.base_size, rng)
    queries = sample(test, settings.test_size, rng)
    if not base:
        raise ValueError("no training cases (check the logs and the action kinds)")
    if not queries:
        raise ValueError("no test cases (check the logs and the action kinds)")
    scenes, actions = [c.scene for c in base], [c.action for c in base]
    # the features' table only where they weigh: the base costs what it did without them
    contexts = [c.context for c in base] if weights.has_features else None
    index = CaseIndex.build(scenes, actions, settings.similarity, contexts)
    adapted = None
    if settings.reuse is Reuse.ADAPTED:
        adapted = CaseAttributes.learn(scenes, actions)
    chosen = _predictions(
        index, queries, weights, settings.k, settings.selection, progress, adapted, settings.vote
    )
    predicted = [c for c, _ in chosen]
    truth = [q.action for q in queries]
    metrics = score([a.kind for a in truth], [p.kind for p in predicted])
    agreement, by_kind = parameter_agreement(truth, predicted)
    answers = None
    if settings.pairing is Pairing.ANSWER:
        answers = AnswerScore.of(
            queries, predicted, predict_extras(base, chosen, queries, settings.neck)
        )
    return Evaluation(
        metrics, len(base), len(queries), weights,
        parameter_agreement=agreement, parameter_agreement_by_kind=by_kind,
        reuse=settings.reuse,
        adaptation=adapted.adaptation if adapted is not None else Adaptation(),
        answers=answers, vote=settings.vote,
    )  # fmt: skip


@dataclass(frozen=True)
class CrossValidation:
    folds: list[tuple[str, Evaluation]]

    def to_json(self) -> dict[str, object]:
        acc = np.array([e.metrics.accuracy for _, e in self.folds])
        gf = np.array([e.metrics.global_f for _, e in self.folds])
        return {
            "accuracy_mean": float(acc.mean()),
            "accuracy_std": float(acc.std()),
            "global_f_mean": float(gf.mean()),
            "global_f_std": float(gf.std()),
            "folds": [{"test_log": name, **e.to_json()} for name, e in self.folds],
        }


def cross_validate(
    logs: Sequence[str | Path],
    weights: Weights,
    settings: EvaluationSettings = EvaluationSettings(),
    progress: Callable[[int], None] | None = None,
) -> CrossValidation:
    """Leave-one-log-out: each log in turn is the test set, the others the training set."""
    if len(logs) < 2:
        raise ValueError("cross-validation needs at least two logs")
    per_log = [load_cases([p], actions=settings.actions, pairing=settings.pairing)[0] for p in logs]
    folds = []
    for i, p in enumerate(logs):
        train = [c for j, cs in enumerate(per_log) if j != i for c in cs]
        folds.append((str(p), evaluate(train, per_log[i], weights, settings, progress)))
    return CrossValidation(folds)
