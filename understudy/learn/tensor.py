"""The per-type distance tensor of a set of query cases against a case base, and batched k-NN.

Because a scene distance is `Σ_t w_t D_t(query, case)` and the terms `D_t` do not depend on the
weights, the terms of every (query, base case) pair are computed once, `D[t, query, base]`, and
any number of weight sets are then scored by one matrix product and an arg-min per row. This is
what makes the GA fast (DESIGN §4).

`BatchedKnn` also drops, per query, every base case that can never be among its k nearest for
any non-negative weights: a case dominated (no smaller in any term) by k others. That is exact,
not a heuristic: a dominating case is at least as near under every weight set and wins the tie by
its storage order, so the answers are those of the plain scan
(`understudy.retrieve.index.CaseIndex.knn` followed by `understudy.reuse.selection.select_action`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from threadpoolctl import ThreadpoolController

from understudy.cases.context import CaseContext
from understudy.evaluate.metrics import Metrics, global_f_batch, score
from understudy.retrieve.index import CaseIndex
from understudy.retrieve.weights import FEATURES, Weights
from understudy.reuse.selection import Vote, select_action
from understudy.soccer.scene import OBJECT_TYPES, Scene

__all__ = ["BatchedKnn", "DirectKnn", "DistanceTensor"]

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]
N_TYPES = len(OBJECT_TYPES)
_PAD = 1e30  # a padded slot: farther than any real case under weights that sum to 1
# The products are many small GEMMs: BLAS threads only add synchronisation, and on a busy
# machine measured 5-15x slower than one thread (bench ga), so predict runs BLAS on one thread.
_THREADS = ThreadpoolController()


@dataclass(frozen=True, slots=True, eq=False)
class DistanceTensor:
    """`terms[t, q, b]`: the type-t distance term of query q against base case b.

    Action kinds are coded over the union of the base's and the queries' kinds (`kind_names`,
    sorted), so a query kind missing from the base still counts, as a kind never predicted.
    """

    terms: F64  # (7, Q, B), or (12, Q, B) with the context features' terms after the types'

    actual: I64  # (Q,) the queries' kind codes
    base_kinds: I64  # (B,) the base cases' kind codes
    kind_names: tuple[str, ...]
    late: npt.NDArray[np.bool_] | None = None  # (Q, B): ranks after the rest (presence)

    @classmethod
    def build(
        cls,
        index: CaseIndex,
        queries: Sequence[Scene],
        actual: Sequence[str],
        contexts: Sequence[CaseContext | None] | None = None,
    ) -> DistanceTensor:
        """The tensor of these query scenes (with their actual kinds) against an index; with
        the queries' `contexts`, the context features' terms too (the index must hold its
        cases')."""
        if len(queries) != len(actual):
            raise ValueError("one actual kind per query")
        if contexts is not None and len(contexts) != len(queries):
            raise ValueError("one context per query")
        names = tuple(sorted(set(index.kind_names) | set(actual)))
        code = {k: i for i, k in enumerate(names)}
        remap = np.array([code[k] for k in index.kind_names], dtype=np.int64)
        rows = N_TYPES + (0 if contexts is None else len(FEATURES))
        terms = np.empty((rows, len(queries), len(index)))
        late = np.zeros((len(queries), len(index)), dtype=np.bool_)
        for i, q in enumerate(queries):
            terms[:N_TYPES, i, :] = index.type_distances(q)
            if contexts is not None:
                terms[N_TYPES:, i, :] = index.feature_distances(q, contexts[i])
            late[i] = index.mismatch(q)
        return cls(
            terms,
            np.array([code[k] for k in actual], dtype=np.int64),
            remap[index.kinds.astype(np.int64)] if len(index) else np.zeros(0, np.int64),
            names,
            late if late.any() else None,
        )

    @property
    def queries(self) -> int:
        return int(self.terms.shape[1])

    @property
    def genes(self) -> int:
        """How many weights a weight set for this tensor has (7, or 12 with features)."""
        return int(self.terms.shape[0])

    def row(self, weights: Weights) -> F64:
        """A weight set as this tensor's weight vector (features of weight 0 where it has
        none)."""
        if self.genes == N_TYPES:
            if weights.has_features:
                raise ValueError("this tensor holds no context features to weigh")
            return weights.as_array()
        return np.concatenate([weights.as_array(), weights.feature_array()])

    @property
    def base(self) -> int:
        return int(self.terms.shape[2])

    def actual_names(self) -> list[str]:
        return [self.kind_names[i] for i in self.actual]


@dataclass(frozen=True, slots=True, eq=False)
class _Block:
    rows: I64  # (c,) query positions
    terms: npt.NDArray[np.floating]  # (7, c * f) kept base cases, padded to f per row
    cases: I64  # (c, f) base position of each slot (padding repeats a kept one)
    width: int  # f
    late: npt.NDArray[np.bool_] | None  # (c, f) the slots that rank after the rest, if any


class BatchedKnn:
    """k-NN classification of every query of a tensor, for many weight sets at once.

    `predict(W)` takes weights (P, 7) and answers kind codes (P, Q): the kind the k nearest base
    cases vote for (`vote`; ties in distance: the case stored first; ties in the vote: the
    closest case's kind), as `CaseIndex.knn` + `select_action` would.

    >>> t = DistanceTensor(np.array([[[0.0, 1.0]], [[1.0, 0.0]]] + [[[0.0, 0.0]]] * 5),
    ...                    np.array([0]), np.array([0, 1]), ("dash", "turn"))
    >>> BatchedKnn(t, k=1).predict(np.array([[1.0, 0, 0, 0, 0, 0, 0], [0, 1.0, 0, 0, 0, 0, 0]]))
    array([[0],
           [1]])
    """

    def __init__(
        self,
        tensor: DistanceTensor,
        k: int = 1,
        *,
        dtype: type[np.floating] = np.float64,
        probes: int = 32,
        block: int = 16,
        vote: Vote = Vote.RANKED,
    ) -> None:
        if k < 1:
            raise ValueError("k must be at least 1")
        if tensor.base == 0:
            raise ValueError("the case base is empty")
        self.tensor = tensor
        self.k = min(k, tensor.base)
        self.vote = vote
        self.n_kinds = len(tensor.kind_names)
        self.dtype = dtype
        late = tensor.late
        keep = _undominated(tensor.terms, self.k, probes, late)
        if late is not None:
            # with k cases that agree on presence, none that disagrees can be among the k
            keep &= ~(late & ((~late).sum(axis=1, keepdims=True) >= self.k))
        self.kept = int(keep.sum())
        self._blocks = _pack(tensor.terms, keep, block, dtype, late)

    def distances_kept(self) -> float:
        """The mean number of base cases per query left after the dominance pruning."""
        return self.kept / max(1, self.tensor.queries)

    def predict(self, weights: npt.ArrayLike) -> I64:
        """Kind codes (P, Q) for weight sets (P, 7), or (P, 12) for a tensor with features."""
        w = np.atleast_2d(np.asarray(weights, dtype=self.dtype))
        if w.shape[1] != self.tensor.genes:
            raise ValueError(f"weights must be (P, {self.tensor.genes})")
        p = w.shape[0]
        out = np.empty((p, self.tensor.queries), dtype=np.int64)
        kinds = self.tensor.base_kinds
        with _THREADS.limit(limits=1, user_api="blas"):
            self._predict_into(w, out, kinds)
        return out

    def _predict_into(self, w: npt.NDArray[np.floating], out: I64, kinds: I64) -> None:
        p = w.shape[0]
        for b in self._blocks:
            c = len(b.rows)
            d = (w @ b.terms).reshape(p, c, b.width)
            if b.late is not None:
                late = np.broadcast_to(b.late, d.shape)
                order = np.lexsort((d, late), axis=2)[:, :, : self.k]  # stable: storage order
                nb = kinds[b.cases[np.arange(c)[None, :, None], order]]
                near = np.take_along_axis(d, order, 2)
                out[:, b.rows] = _vote(nb, near, self.n_kinds, self.vote)
            elif self.k == 1:
                # argmin takes the first of equal minima: the case stored first
                nearest = b.cases[np.arange(c)[None, :], d.argmin(axis=2)]
                out[:, b.rows] = kinds[nearest]
            else:
                order = np.argsort(d, axis=2, kind="stable")[:, :, : self.k]
                nb = kinds[b.cases[np.arange(c)[None, :, None], order]]  # (p, c, k) nearest first
                near = np.take_along_axis(d, order, 2)
                out[:, b.rows] = _vote(nb, near, self.n_kinds, self.vote)

    def fitness(self, weights: npt.ArrayLike) -> F64:
        """The global F of each weight set (P,)."""
        return global_f_batch(self.tensor.actual, self.predict(weights), self.n_kinds)

    def metrics(self, weights: npt.ArrayLike) -> Metrics:
        """Accuracy and per-action scores of one weight set."""
        pred = self.predict(np.asarray(weights, dtype=np.float64).reshape(1, -1))[0]
        names = self.tensor.kind_names
        return score(self.tensor.actual_names(), [names[i] for i in pred])


def _vote(nb: I64, near: npt.NDArray[np.floating], n_kinds: int, vote: Vote) -> I64:
    """The voted kind over the last axis (nearest first; `near` their distances), as
    `select_action` counts it (`vote_weights`); a tie goes to the closest's kind."""
    k = nb.shape[-1]
    if vote is Vote.MAJORITY or k == 1:
        w = np.ones(nb.shape)
    else:
        # a run of equal distances shares its ranks' mean: k - (first + last position) / 2
        pos = np.broadcast_to(np.arange(k), nb.shape)
        same = near[..., 1:] == near[..., :-1]
        edge = np.ones((*nb.shape[:-1], 1), dtype=bool)
        first = np.maximum.accumulate(np.where(np.concatenate([edge, ~same], -1), pos, 0), -1)
        ends = np.where(np.concatenate([~same, edge], -1), pos, k - 1)
        last = np.flip(np.minimum.accumulate(np.flip(ends, -1), -1), -1)
        w = k - (first + last) / 2
    counts = ((nb[..., None] == np.arange(n_kinds)) * w[..., None]).sum(axis=-2)
    votes = np.take_along_axis(counts, nb, -1)  # each neighbour's kind's vote
    top = (votes == votes.max(axis=-1, keepdims=True)).argmax(axis=-1)
    return np.take_along_axis(nb, top[..., None], -1)[..., 0]


def _undominated(
    terms: F64, k: int, probes: int, late: npt.NDArray[np.bool_] | None, block: int = 64
) -> npt.NDArray[np.bool_]:
    """(Q, B): the base cases that fewer than k others dominate, for each query.

    Case a dominates case b when a is no farther in any term, ranks no later by presence
    (`late`), and either comes first in storage or is strictly nearer in every term: then a
    ranks before b under every non-negative weight set. Only the `probes` cases of smallest
    term sum are tried as dominators (a cheap subset, so some dominated cases stay: the answer
    is unchanged, only the saving is smaller).
    """
    _, q, n = terms.shape
    s = min(probes, n)
    keep = np.ones((q, n), dtype=bool)
    pos = np.arange(n)
    for a in range(0, q, block):
        x = terms[:, a : a + block, :]  # (7, c, n)
        c = x.shape[1]
        pr = np.argsort(x.sum(axis=0), axis=1, kind="stable")[:, :s]  # (c, s)
        xp = np.take_along_axis(x, pr[None], 2)  # (7, c, s)
        le = np.ones((c, s, n), dtype=bool)
        lt = np.ones((c, s, n), dtype=bool)
        for t in range(x.shape[0]):
            lo = xp[t][:, :, None]
            hi = x[t][:, None, :]
            le &= lo <= hi
            lt &= lo < hi
        if late is not None:
            lb = late[a : a + c]  # (c, n)
            lp = np.take_along_axis(lb, pr, 1)  # (c, s)
            le &= lp[:, :, None] <= lb[:, None, :]
        dom = le & ((pr[:, :, None] < pos[None, None, :]) | lt)  # never itself: not < itself
        keep[a : a + c] = dom.sum(axis=1) < k
    return keep


def _pack(
    terms: F64,
    keep: npt.NDArray[np.bool_],
    block: int,
    dtype: type[np.floating],
    late: npt.NDArray[np.bool_] | None,
) -> list[_Block]:
    # Rows sorted by how many cases they keep, so each block pads little.
    sizes = keep.sum(axis=1)
    order = np.argsort(sizes, kind="stable")
    blocks = []
    for a in range(0, len(order), block):
        rows = order[a : a + block]
        f = int(sizes[rows].max())
        x = np.full((terms.shape[0], len(rows), f), _PAD, dtype=dtype)
        cases = np.zeros((len(rows), f), dtype=np.int64)
        lb = np.zeros((len(rows), f), dtype=np.bool_)
        mixed = False  # a row keeps cases on both sides of presence: it needs the two keys
        for j, r in enumerate(rows):
            cols = np.flatnonzero(keep[r])  # ascending: storage order survives
            x[:, j, : len(cols)] = terms[:, r, cols]
            cases[j, : len(cols)] = cols
            cases[j, len(cols) :] = cols[0]
            if late is not None:
                lb[j, : len(cols)] = late[r, cols]
                lb[j, len(cols) :] = True  # padding: after every real case
                mixed = mixed or 0 < int(late[r, cols].sum()) < len(cols)
        blocks.append(
            _Block(
                rows.astype(np.int64),
                x.reshape(terms.shape[0], -1),
                cases,
                f,
                lb if mixed else None,
            )
        )
    return blocks


class DirectKnn:
    """The plain way, the oracle and the benchmark's baseline: for each weight set, a k-NN
    query of the index per query scene (`CaseIndex.knn` + `select_action`)."""

    def __init__(
        self,
        index: CaseIndex,
        queries: Sequence[Scene],
        actual: Sequence[str],
        k: int = 1,
        contexts: Sequence[CaseContext | None] | None = None,
    ) -> None:
        if k < 1:
            raise ValueError("k must be at least 1")
        self.index = index
        self.queries = list(queries)
        self.contexts = list(contexts) if contexts is not None else [None] * len(self.queries)
        self.k = k
        self.kind_names = tuple(sorted(set(index.kind_names) | set(actual)))
        code = {n: i for i, n in enumerate(self.kind_names)}
        self.actual = np.array([code[a] for a in actual], dtype=np.int64)
        self._code = code

    def predict(self, weights: npt.ArrayLike) -> I64:
        """Kind codes (P, Q) for weight sets (P, 7), or (P, 12) with the features."""
        w = np.atleast_2d(np.asarray(weights, dtype=np.float64))
        out = np.empty((len(w), len(self.queries)), dtype=np.int64)
        actions = self.index.actions
        for p, row in enumerate(w):
            ws = Weights.of(row.tolist())
            for i, q in enumerate(self.queries):
                found = self.index.knn(q, ws, self.k, self.contexts[i])
                kind = select_action(found, actions).kind
                out[p, i] = self._code[kind]
        return out

    def fitness(self, weights: npt.ArrayLike) -> F64:
        """The global F of each weight set (P,), scored one at a time by `metrics.score`."""
        names = self.kind_names
        actual = [names[i] for i in self.actual]
        return np.array(
            [score(actual, [names[i] for i in row]).global_f for row in self.predict(weights)]
        )
