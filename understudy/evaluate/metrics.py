"""How faithful an imitation is: accuracy, per-action precision/recall/F1, the global F.

The paper's global F is the mean of the per-action F-measures over the action kinds, so a learner
that ignores a rare kind (Krislet kicks in 0.3% of its commands) is penalised even when its
accuracy looks high.

>>> m = score(["dash", "dash", "turn", "kick"], ["dash", "turn", "turn", "dash"])
>>> round(m.accuracy, 3), round(m.global_f, 3)
(0.5, 0.389)
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = [
    "ActionScore",
    "Metrics",
    "global_f_batch",
    "global_f_confusion",
    "score",
    "score_presence",
]


@dataclass(frozen=True, slots=True)
class ActionScore:
    precision: float
    recall: float
    f1: float
    support: int  # how many test cases have this kind


@dataclass(frozen=True, slots=True)
class Metrics:
    accuracy: float
    global_f: float
    per_action: dict[str, ActionScore]
    confusion: dict[str, dict[str, int]]  # actual kind -> predicted kind -> count
    count: int

    def to_json(self) -> dict[str, object]:
        return {
            "accuracy": self.accuracy,
            "global_f": self.global_f,
            "per_action": {
                k: {"precision": v.precision, "recall": v.recall, "f1": v.f1, "support": v.support}
                for k, v in self.per_action.items()
            },
            "confusion": self.confusion,
        }


def _f1(p: float, r: float) -> float:
    return 2 * p * r / (p + r) if p + r > 0 else 0.0


def score(actual: Sequence[str], predicted: Sequence[str]) -> Metrics:
    """Score predicted action kinds against the actual ones.

    The global F averages over the kinds present in the test set (`actual`): a kind only ever
    predicted counts against precision elsewhere but gets no F of its own.
    """
    if len(actual) != len(predicted):
        raise ValueError("one prediction per test case")
    n = len(actual)
    kinds = sorted(set(actual))
    labels = sorted(set(actual) | set(predicted))
    confusion = {a: dict.fromkeys(labels, 0) for a in kinds}
    for a, p in zip(actual, predicted, strict=True):
        confusion[a][p] += 1
    per: dict[str, ActionScore] = {}
    for k in kinds:
        c = confusion[k][k]
        t = sum(1 for p in predicted if p == k)
        s = sum(confusion[k].values())
        prec = c / t if t else 0.0
        rec = c / s if s else 0.0
        per[k] = ActionScore(prec, rec, _f1(prec, rec), s)
    correct = sum(1 for a, p in zip(actual, predicted, strict=True) if a == p)
    gf = float(np.mean([v.f1 for v in per.values()])) if per else 0.0
    return Metrics(correct / n if n else 0.0, gf, per, confusion, n)


def global_f_batch(
    actual: npt.NDArray[np.integer], predicted: npt.NDArray[np.integer], n_kinds: int
) -> npt.NDArray[np.float64]:
    """The global F of many predictions at once: `predicted` is (P, T) kind codes for P
    candidates over T test cases, `actual` is (T,); kinds absent from `actual` get no F.

    >>> global_f_batch(np.array([0, 0, 1, 2]), np.array([[0, 1, 1, 0]]), 3).round(3)
    array([0.389])
    """
    actual = np.asarray(actual)
    predicted = np.atleast_2d(predicted)
    support = np.bincount(actual, minlength=n_kinds).astype(np.float64)
    p = predicted.shape[0]
    offs = (np.arange(p) * n_kinds)[:, None]
    chosen = np.bincount((predicted + offs).ravel(), minlength=p * n_kinds).reshape(p, n_kinds)
    hit = predicted == actual[None, :]
    hits = np.bincount((np.where(hit, predicted, 0) + offs)[hit], minlength=p * n_kinds)
    correct = hits.reshape(p, n_kinds).astype(np.float64)
    return _global_f(correct, chosen, np.broadcast_to(support, (p, n_kinds)))


def global_f_confusion(confusion: npt.NDArray[np.integer]) -> npt.NDArray[np.float64]:
    """The global F of confusion matrices (P, K, K), actual kind by predicted kind.

    >>> global_f_confusion(np.array([[[1, 1, 0], [0, 1, 0], [1, 0, 0]]])).round(3)
    array([0.389])
    """
    c = np.asarray(confusion, dtype=np.float64)
    correct = np.diagonal(c, axis1=1, axis2=2)
    return _global_f(correct, c.sum(axis=1), c.sum(axis=2))


def _global_f(
    correct: npt.NDArray[np.float64],
    chosen: npt.NDArray[np.floating] | npt.NDArray[np.integer],
    support: npt.NDArray[np.float64],
) -> npt.NDArray[np.float64]:
    """The mean F over the kinds present (support above 0) of each row of counts (P, K)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        prec = np.where(chosen > 0, correct / chosen, 0.0)
        rec = np.where(support > 0, correct / support, 0.0)
        f = np.where(prec + rec > 0, 2 * prec * rec / (prec + rec), 0.0)
    present = support > 0
    n = present.sum(axis=1)
    total = np.where(present, f, 0.0).sum(axis=1)
    return np.asarray(np.where(n > 0, total / np.maximum(n, 1), 0.0))


def score_presence(
    actual: Sequence[Collection[str]], predicted: Sequence[Collection[str]]
) -> dict[str, ActionScore]:
    """For each kind some actual answer holds, how well its presence is predicted: precision,
    recall and F1 of "the answer holds one", support the answers that do.

    >>> s = score_presence([{"say"}, set(), {"say"}], [{"say"}, {"say"}, set()])
    >>> round(s["say"].f1, 3), s["say"].support
    (0.5, 2)
    """
    if len(actual) != len(predicted):
        raise ValueError("one prediction per test case")
    out = {}
    for k in sorted({k for a in actual for k in a}):
        m = score([_held(k, a) for a in actual], [_held(k, p) for p in predicted])
        out[k] = m.per_action["held"]
    return out


def _held(kind: str, answer: Collection[str]) -> str:
    return "held" if kind in answer else "absent"
