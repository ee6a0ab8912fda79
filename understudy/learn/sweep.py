"""One categorical context feature's weight, learned exactly: held-out global F at every weight.

A categorical feature (`last_action`'s kind, `play_mode`) adds 0 to a case's distance where it
shares the query's value and 1 where it does not. Under the weight set `(1 - f) · w + f` (the
given types' weights `w`, the feature at `f`), the 1-NN of a query is therefore one of two
cases: the nearest that shares the query's value (distance `d_s` under `w`) or the nearest that
does not (`d_o`). The first wins once `d_s - d_o < f / (1 - f)` (presence ranks first, as in
retrieval). So two searches per query, one in the cases that share its value and one in the
rest, give its prediction at every `f` at once, and the held-out global F is a step function of
`f` with one step per query: the sweep reads it whole, where a GA would sample it with noise.

Held out means by match: the cases are split in two folds of whole matches
(`folds_by_match`), and each fold's cases are the queries against a base of the other's, so a
case is never answered by a see of its own match. The chosen weight is the middle of the lowest
interval of `f` with the highest held-out F whose gain over the feature's absence holds in
`CONFIDENCE` of bootstrap resamplings of the queries, and 0 where there is none: a feature that
explains nothing weighs nothing, and a gain carried by a kick or two is chance.

Why it matters: the classic Krislet of the shared logs turns ±40° in answer to every see after
a kick that still shows the ball at its feet and the goal (55 of 55), where the same see after
a dash or a turn makes it kick; the rcssserver 19 match's Java Krislet kicks again. No see
tells the two apart; the last action does, and whether it does is a property of the build the
logs came from, so it is learned from them (the README has the figures).
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Hashable, Sequence
from dataclasses import dataclass
from pathlib import PurePath
from typing import Final

import numpy as np
import numpy.typing as npt

from understudy.cases.case import Case
from understudy.evaluate.metrics import global_f_confusion
from understudy.retrieve.features import feature_values
from understudy.retrieve.index import CaseIndex
from understudy.retrieve.similarity import Similarity, presence, presence_accepted
from understudy.retrieve.weights import FEATURES, Weights

__all__ = [
    "BOOTSTRAP",
    "CATEGORICAL",
    "CONFIDENCE",
    "Sweep",
    "folds_by_match",
    "sweep_feature",
    "sweep_features",
    "with_feature",
]

BOOTSTRAP: Final = 200
CONFIDENCE: Final = 0.95
"""A weight's gain counts where it holds in this share of the bootstrap resamplings."""
CANDIDATES: Final = 5  # the best steps tried, in turn, before the feature is left at 0

CATEGORICAL: Final = ("last_action", "play_mode")
"""The context features whose term is 0 or 1 (same value or not): those the sweep is exact for."""


@dataclass(frozen=True, slots=True)
class Sweep:
    """The held-out global F of 1-NN as a function of one categorical feature's weight.

    `steps[0]` is the F at weight 0 and up to `bounds[1]`; `steps[i]` the F for every weight
    above `bounds[i]` up to `bounds[i + 1]` (the last step: every weight above its bound).
    """

    feature: str
    bounds: tuple[float, ...]
    steps: tuple[float, ...]
    weight: float  # the chosen weight (0: the feature explains nothing)
    queries: int
    folds: tuple[tuple[float, float], ...]  # each step's F on each fold's queries

    @property
    def baseline(self) -> float:
        """The F without the feature (weight 0)."""
        return self.steps[0]

    @property
    def best(self) -> float:
        """The F at the chosen weight."""
        return self.at(self.weight)

    def at(self, weight: float) -> float:
        """The F at one weight of the feature."""
        return self.steps[bisect.bisect_left(self.bounds, weight, 1) - 1]

    def to_json(self) -> dict[str, object]:
        return {
            "feature": self.feature,
            "weight": self.weight,
            "global_f_without": self.baseline,
            "global_f_with": self.best,
            "queries": self.queries,
            "curve": [
                {"from": b, "global_f": f, "by_fold": list(g)}
                for b, f, g in zip(self.bounds, self.steps, self.folds, strict=True)
            ],
        }


def folds_by_match(cases: Sequence[Case]) -> tuple[list[Case], list[Case]]:
    """Two folds of whole matches, or of whole logs when they all come from one match, or the
    two halves of the cases when there is one log.

    A match is a folder (`understudy match`, the proxy and the shared data keep one match's
    logs together): the players of one match share its play modes and its moments, so folds
    of logs within a match would answer one player's see from a teammate's of the same instant.
    Folds alternate the sorted folders (or logs).

    >>> from understudy.protocol import Command, parse_see
    >>> c = [Case(parse_see("(see 0 ((b) 1 0))"), Command("dash", (1.0,)), source=s)
    ...      for s in ("m1/a", "m1/b", "m2/a", "m3/c")]
    >>> [[x.source for x in f] for f in folds_by_match(c)]
    [['m1/a', 'm1/b', 'm3/c'], ['m2/a']]
    >>> [[x.source for x in f] for f in folds_by_match(c[:2])]
    [['m1/a'], ['m1/b']]
    """
    for unit in (lambda c: str(PurePath(c.source).parent), lambda c: c.source):
        groups = sorted({unit(c) for c in cases})
        if len(groups) >= 2:
            first = set(groups[::2])
            return [c for c in cases if unit(c) in first], [
                c for c in cases if unit(c) not in first
            ]
    half = len(cases) // 2
    return list(cases[:half]), list(cases[half:])


def with_feature(weights: Weights, feature: str, weight: float) -> Weights:
    """`weights` with `feature` at `weight` of the total and the rest scaled to `1 - weight`.

    >>> w = with_feature(Weights.from_mapping({"ball": 1}), "last_action", 0.25)
    >>> w.to_mapping()["ball"], w.feature_mapping()["last_action"]
    (0.75, 0.25)
    """
    if not 0 <= weight < 1:
        raise ValueError(f"a feature's weight is in [0, 1): {weight}")
    slot = FEATURES.index(feature)
    rest = list(weights.features or (0.0,) * len(FEATURES))
    rest[slot] = 0.0
    base = Weights.of([*weights.values, *rest])
    scaled = [v * (1 - weight) for v in (*base.values, *(base.features or (0.0,) * len(FEATURES)))]
    scaled[len(base.values) + slot] = weight
    return Weights.of(scaled)


def _value(case: Case, feature: str) -> Hashable:
    v = feature_values(case.scene, case.context)
    return v.action if feature == "last_action" else v.play_mode


@dataclass(frozen=True, slots=True)
class _Choice:
    """One query's 1-NN kind at weight 0 and above its threshold (in `t = f / (1 - f)`)."""

    actual: str
    at_zero: str
    above: str  # the kind of the nearest case sharing the query's value
    threshold: float  # `above` is the answer for every t above it (inf: never)


def _choice(actual: str, same: tuple[int, float, int, str] | None,
            other: tuple[int, float, int, str] | None) -> _Choice:  # fmt: skip
    """From the two candidates, each (late, distance, position in the base, kind)."""
    if other is None or same is None:
        only = same or other
        assert only is not None  # a fold's base is never empty
        return _Choice(actual, only[3], only[3], math.inf)
    if same[0] != other[0]:
        kind = same[3] if same[0] < other[0] else other[3]
        return _Choice(actual, kind, kind, math.inf)
    gap = same[1] - other[1]
    if gap < 0:
        return _Choice(actual, same[3], same[3], math.inf)
    # at weight 0 the nearer, an exact tie going to the case stored first; any t above the gap
    # makes the case sharing the value the nearer
    zero = same[3] if gap == 0 and same[2] < other[2] else other[3]
    return _Choice(actual, zero, same[3], gap)


def _choices(base: Sequence[Case], queries: Sequence[Case], weights: Weights,
             feature: str, similarity: Similarity) -> list[_Choice]:  # fmt: skip
    groups: dict[Hashable, list[int]] = {}
    for i, c in enumerate(base):
        groups.setdefault(_value(c, feature), []).append(i)
    indexes = [
        (
            v,
            CaseIndex.build(
                [base[i].scene for i in ids],
                [base[i].action for i in ids],
                similarity,
                [base[i].context for i in ids] if weights.has_features else None,
            ),
            ids,
        )
        for v, ids in groups.items()
    ]
    out = []
    for q in queries:
        accept = presence_accepted(q.scene, similarity.presence)
        mine = _value(q, feature)
        same: tuple[int, float, int, str] | None = None
        other: tuple[int, float, int, str] | None = None
        for v, index, ids in indexes:
            nb = index.knn(q.scene, weights, 1, q.context)[0]
            i = ids[nb.index]
            late = int(not (accept >> presence(base[i].scene)) & 1)
            key = (late, nb.distance, i, base[i].action.kind)
            if v == mine:
                same = key
            elif other is None or key < other:
                other = key
        out.append(_choice(q.action.kind, same, other))
    return out


def sweep_feature(
    cases: Sequence[Case],
    weights: Weights,
    feature: str = "last_action",
    similarity: Similarity = Similarity(),
) -> Sweep:
    """The held-out global F of 1-NN at every weight of a categorical feature (module doc)."""
    if feature not in CATEGORICAL:
        raise ValueError(f"the sweep takes a categorical feature {CATEGORICAL}, not {feature!r}")
    w = with_feature(weights, feature, 0.0)
    a, b = folds_by_match(cases)
    if not a or not b:
        raise ValueError("the sweep needs cases from two logs, or at least two cases")
    folds = (_choices(a, b, w, feature, similarity), _choices(b, a, w, feature, similarity))
    kinds = sorted({k for fold in folds for c in fold for k in (c.actual, c.at_zero, c.above)})
    code = {k: i for i, k in enumerate(kinds)}
    # one confusion matrix per fold (queries of fold 0, of fold 1), actual by predicted kind
    confusion = np.zeros((2, len(kinds), len(kinds)), dtype=np.int64)
    for n, fold in enumerate(folds):
        for c in fold:
            confusion[n, code[c.actual], code[c.at_zero]] += 1
    # only a query whose answer changes moves the F: one step per distinct threshold of those
    moves = sorted(
        (c.threshold, n, code[c.actual], code[c.at_zero], code[c.above])
        for n, fold in enumerate(folds)
        for c in fold
        if c.above != c.at_zero and c.threshold < math.inf
    )
    snapshots = [confusion.copy()]
    ts: list[float] = []
    for t, n, actual, old, new in moves:
        if not ts or t != ts[-1]:
            ts.append(t)
            snapshots.append(confusion)
        confusion[n, actual, old] -= 1
        confusion[n, actual, new] += 1
        snapshots[-1] = confusion.copy()
    stacked = np.stack(snapshots)  # (steps, 2, K, K)
    pooled = global_f_confusion(stacked.sum(axis=1))
    each = np.stack([global_f_confusion(stacked[:, n]) for n in range(2)], axis=1)
    weight = 0.0
    every = [c for fold in folds for c in fold]
    actual_codes = np.array([code[c.actual] for c in every])
    zero = np.array([code[c.at_zero] for c in every])
    above = np.array([code[c.above] for c in every])
    thresholds = np.array([c.threshold for c in every])
    rng = np.random.default_rng(0)
    # the best steps first (the lowest weight among equals), each until one's gain is sure
    for best in sorted(range(1, len(pooled)), key=lambda j: (-pooled[j], j))[:CANDIDATES]:
        if pooled[best] <= pooled[0]:
            break
        chosen = np.where(thresholds <= ts[best - 1], above, zero)
        if _sure_gain(actual_codes, zero, chosen, len(kinds), rng):
            lo = ts[best - 1]
            hi = ts[best] if best < len(ts) else (2 * lo if lo > 0 else 1.0)
            t = (lo + hi) / 2
            weight = t / (1 + t)
            break
    bounds = (0.0, *(t / (1 + t) for t in ts))
    n_queries = len(folds[0]) + len(folds[1])
    return Sweep(
        feature, bounds, tuple(float(x) for x in pooled), weight, n_queries,
        tuple((float(x), float(y)) for x, y in each),
    )  # fmt: skip


def _sure_gain(
    actual: npt.NDArray[np.int64],
    before: npt.NDArray[np.int64],
    after: npt.NDArray[np.int64],
    kinds: int,
    rng: np.random.Generator,
) -> bool:
    """Whether `after` beats `before` in global F on all but `1 - CONFIDENCE` of bootstrap
    resamplings of the queries (Poisson weights): a gain of a kick or two, which moves the F a
    lot, is chance unless the queries that carry it are there in nearly every resampling."""
    wins = 0
    for _ in range(BOOTSTRAP):  # one resampling at a time: memory stays that of the queries
        w = rng.poisson(1.0, size=len(actual)).astype(np.float64)
        f = [
            global_f_confusion(
                np.bincount(actual * kinds + pred, weights=w, minlength=kinds * kinds).reshape(
                    1, kinds, kinds
                )
            )[0]
            for pred in (before, after)
        ]
        wins += int(f[1] > f[0])
    return wins >= CONFIDENCE * BOOTSTRAP


def sweep_features(
    cases: Sequence[Case],
    weights: Weights,
    features: Sequence[str] = CATEGORICAL,
    similarity: Similarity = Similarity(),
) -> tuple[Weights, list[Sweep]]:
    """Each feature swept in turn, given the weights the earlier sweeps chose; the weights with
    every chosen feature, and the sweeps."""
    sweeps = []
    for feature in features:
        s = sweep_feature(cases, weights, feature, similarity)
        weights = with_feature(weights, feature, s.weight)
        sweeps.append(s)
    return weights, sweeps
