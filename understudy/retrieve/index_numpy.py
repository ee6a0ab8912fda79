"""The plain NumPy case-base index: the first vectorised version, kept as a second oracle.

`understudy.retrieve.index.CaseIndex` (compact layout, compiled kernel, pruning) replaced it for
retrieval; this one stays because it is simple to read and independent of the kernel, so tests
and `understudy bench retrieval` can set the two against each other. float64, ~1 kB a case, many
passes over temporaries, a Python loop per case for optimal matching.

Named objects (ball, goals, flags, lines) sit in fixed slots; players sit per type, sorted by
distance from the viewer and padded. A query computes the seven per-type distance terms for every
case at once (`type_distances`), which also feeds the GA's distance tensor; `knn` weighs them.
The results equal `understudy.retrieve.similarity` (the reference) up to float rounding.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.optimize import linear_sum_assignment

from understudy.protocol import Command
from understudy.retrieve.knn import Neighbour
from understudy.retrieve.similarity import (
    DIRECTION_STEP,
    DISTANCE_STEP,
    PLAYER_TYPES,
    PRESENCE_NAMES,
    RANGE_STEP,
    TIE,
    Form,
    Matching,
    Similarity,
    presence_accepted,
)
from understudy.retrieve.weights import Weights
from understudy.soccer.field import NAMED_OBJECTS
from understudy.soccer.scene import OBJECT_TYPES, ObjectType, Scene

__all__ = ["NumpyIndex", "SceneArrays", "encode_scene"]

F64 = npt.NDArray[np.float64]
SLOT = {name: i for i, name in enumerate(NAMED_OBJECTS)}
SLOT_TYPE = np.array(
    [
        ObjectType.BALL
        if n == "b"
        else ObjectType.GOAL
        if n.startswith("g")
        else ObjectType.FLAG
        if n.startswith("f")
        else ObjectType.LINE
        for n in NAMED_OBJECTS
    ]
)
NAMED_RANGES = {
    t: (int(np.flatnonzero(t == SLOT_TYPE)[0]), int(np.flatnonzero(t == SLOT_TYPE)[-1]) + 1)
    for t in (ObjectType.BALL, ObjectType.GOAL, ObjectType.FLAG, ObjectType.LINE)
}


def _sensor_gap(d: F64, ra: F64, rb: F64) -> F64:
    """similarity.sensor_gap, elementwise: the part of d across the line of sight weighed by
    the ratio of the server's range step to its direction step at the pair's mean range."""
    dr = np.abs(ra - rb)
    lateral2 = np.maximum(0.0, d * d - dr * dr)
    r = (ra + rb) / 2.0
    scale = np.maximum(DISTANCE_STEP, RANGE_STEP * r) / np.maximum(
        DISTANCE_STEP, DIRECTION_STEP * r
    )
    return np.asarray(np.sqrt(dr * dr + lateral2 * scale * scale), dtype=np.float64)


@dataclass(frozen=True, slots=True)
class SceneArrays:
    """One scene in the index's layout."""

    named_xy: F64  # (S, 2)
    named_present: npt.NDArray[np.bool_]  # (S,)
    players: dict[ObjectType, F64]  # type -> (m, 3): x, y, r sorted by (r, message order)


def encode_scene(scene: Scene) -> SceneArrays:
    """A scene in the index's layout (unusable objects dropped as in the reference)."""
    xy = np.zeros((len(NAMED_OBJECTS), 2))
    present = np.zeros(len(NAMED_OBJECTS), dtype=bool)
    players: dict[ObjectType, list[tuple[float, int, float, float]]] = {t: [] for t in PLAYER_TYPES}
    for i, o in enumerate(scene.objects):
        if o.distance is None:
            continue
        a = np.radians(o.direction)
        x, y = o.distance * np.cos(a), o.distance * np.sin(a)
        if o.type.is_player:
            players[o.type].append((o.distance, i, x, y))
        else:
            s = SLOT.get(o.name)
            if s is not None and not present[s]:
                present[s] = True
                xy[s] = (x, y)
    return SceneArrays(
        xy,
        present,
        {
            t: np.array([(x, y, r) for r, _i, x, y in sorted(p)], dtype=np.float64).reshape(-1, 3)
            for t, p in players.items()
        },
    )


class NumpyIndex:
    """An immutable, query-ready case base."""

    def __init__(
        self,
        named_xy: F64,
        named_present: npt.NDArray[np.bool_],
        players: dict[ObjectType, tuple[F64, npt.NDArray[np.int64]]],
        actions: Sequence[Command],
        similarity: Similarity,
    ) -> None:
        self.named_xy = named_xy  # (N, S, 2)
        self.named_present = named_present  # (N, S)
        self.named_r = np.hypot(named_xy[..., 0], named_xy[..., 1])
        self.players = players  # type -> ((N, M, 3) padded, counts (N,))
        self.actions = list(actions)
        self.similarity = similarity
        kinds = sorted({a.kind for a in self.actions})
        self.kind_names = kinds
        self.kinds = np.array([kinds.index(a.kind) for a in self.actions], dtype=np.int16)

    @classmethod
    def build(
        cls,
        scenes: Sequence[Scene],
        actions: Sequence[Command],
        similarity: Similarity = Similarity(),
    ) -> NumpyIndex:
        """Build the index of a case base (scenes and their actions, in storage order)."""
        if len(scenes) != len(actions):
            raise ValueError("one action per scene")
        enc = [encode_scene(s) for s in scenes]
        n, s = len(enc), len(NAMED_OBJECTS)
        named_xy = np.zeros((n, s, 2))
        present = np.zeros((n, s), dtype=bool)
        for i, e in enumerate(enc):
            named_xy[i] = e.named_xy
            present[i] = e.named_present
        players = {}
        for t in PLAYER_TYPES:
            counts = np.array([len(e.players[t]) for e in enc], dtype=np.int64)
            m = int(counts.max()) if n else 0
            arr = np.zeros((n, m, 3))
            for i, e in enumerate(enc):
                arr[i, : counts[i]] = e.players[t]
            players[t] = (arr, counts)
        return cls(named_xy, present, players, actions, similarity)

    def __len__(self) -> int:
        return len(self.actions)

    @property
    def nbytes(self) -> int:
        """Memory the arrays hold."""
        total = self.named_xy.nbytes + self.named_present.nbytes + self.named_r.nbytes
        total += self.kinds.nbytes
        for arr, counts in self.players.values():
            total += arr.nbytes + counts.nbytes
        return total

    def type_distances(self, query: Scene, types: Sequence[ObjectType] = OBJECT_TYPES) -> F64:
        """The per-type distance terms of the query against every case: (7, N); rows of types
        not asked for are 0."""
        q = encode_scene(query)
        out = np.zeros((len(OBJECT_TYPES), len(self)))
        for t in types:
            if t.is_player:
                out[t] = self._player_term(t, q.players[t])
            else:
                out[t] = self._named_term(t, q)
        return out

    def _finish(
        self, pair_sum: F64, pair_sim: F64, um_cost: F64, um_sim: F64, count: F64, um_count: F64
    ) -> F64:
        if self.similarity.form is Form.SUMMED:
            return pair_sum + um_cost
        if self.similarity.form is Form.MATCHED:
            pairs = count - um_count
            with np.errstate(invalid="ignore", divide="ignore"):
                d = 1.0 - pair_sim / pairs
            return np.where(pairs > 0, d, np.where(um_count > 0, 1.0, 0.0))
        with np.errstate(invalid="ignore", divide="ignore"):
            d = 1.0 - (pair_sim + um_sim) / count
        return np.where(count > 0, d, 0.0)

    def _unmatched(self, r: F64) -> F64:
        sim = self.similarity
        base = np.ones_like(r) if sim.falloff == 0 else 1.0 / (1.0 + r / sim.falloff)
        return base * sim.penalty if sim.form is Form.SUMMED else base

    @staticmethod
    def _presence(present: npt.NDArray[np.bool_]) -> npt.NDArray[np.int64]:
        """(N,) the `similarity.presence` codes of rows of named_present."""
        code = np.zeros(len(present), dtype=np.int64)
        for bit, (_t, name) in enumerate(PRESENCE_NAMES):
            code |= present[:, SLOT[name]].astype(np.int64) << bit
        return code

    def _pair(self, t: ObjectType, d: F64, ua: F64, ub: F64) -> tuple[F64, F64]:
        """The cost (summed form) and the similarity (the others) of pairs of type t d apart
        whose objects cost ua and ub unmatched."""
        sim = self.similarity
        summed = sim.form is Form.SUMMED
        if not sim.capped(t):
            return d, 1.0 / (1.0 + d)
        cap = (ua + ub) / 2.0
        return np.minimum(d, cap) if summed else d, 1.0 - np.minimum(d / (1.0 + d), cap)

    def _named_term(self, t: ObjectType, q: SceneArrays) -> F64:
        lo, hi = NAMED_RANGES[t]
        qp = q.named_present[lo:hi]
        cp = self.named_present[:, lo:hi]
        d = np.hypot(
            self.named_xy[:, lo:hi, 0] - q.named_xy[lo:hi, 0],
            self.named_xy[:, lo:hi, 1] - q.named_xy[lo:hi, 1],
        )
        pair = cp & qp
        conly = cp & ~qp
        qr = np.hypot(q.named_xy[lo:hi, 0], q.named_xy[lo:hi, 1])
        if self.similarity.sensor(t):
            d = _sensor_gap(d, qr[None, :], self.named_r[:, lo:hi])
        qcost = self._unmatched(qr)
        ccost = self._unmatched(self.named_r[:, lo:hi])
        pc, ps = self._pair(t, d, qcost[None, :], ccost)
        pair_sum = np.where(pair, pc, 0.0).sum(axis=1)
        pair_sim = np.where(pair, ps, 0.0).sum(axis=1)
        qonly = qp[None, :] & ~cp
        um_cost = np.where(qonly, qcost, 0.0).sum(axis=1) + np.where(conly, ccost, 0.0).sum(axis=1)
        um_sim = np.where(qonly, 1.0 - qcost, 0.0).sum(axis=1) + np.where(
            conly, 1.0 - ccost, 0.0
        ).sum(axis=1)
        count = (pair | conly | qonly).sum(axis=1).astype(np.float64)
        um_count = (conly | qonly).sum(axis=1).astype(np.float64)
        return self._finish(pair_sum, pair_sim, um_cost, um_sim, count, um_count)

    def _player_term(self, t: ObjectType, qpl: F64) -> F64:
        arr, counts = self.players[t]
        n = len(self)
        m = arr.shape[1]
        slots = np.arange(m)
        valid = slots[None, :] < counts[:, None]  # (N, M)
        cost_c = self._unmatched(arr[:, :, 2])
        if self.similarity.matching is Matching.OPTIMAL:
            return self._optimal_term(t, qpl)
        used = np.zeros((n, m), dtype=bool)
        pair_sum = np.zeros(n)
        pair_sim = np.zeros(n)
        um_cost = np.zeros(n)
        um_sim = np.zeros(n)
        qcost = self._unmatched(qpl[:, 2])
        rows = np.arange(n)
        for i in range(len(qpl)):
            if m == 0:
                um_cost += qcost[i]
                um_sim += 1.0 - qcost[i]
                continue
            d = np.hypot(arr[:, :, 0] - qpl[i, 0], arr[:, :, 1] - qpl[i, 1])
            d = np.where(valid & ~used, d, np.inf)
            # the first candidate within TIE of the nearest (the reference's tie rule)
            j = np.argmax(d <= d.min(axis=1, keepdims=True) + TIE, axis=1)
            dj = d[rows, j]
            ok = np.isfinite(dj)
            used[rows[ok], j[ok]] = True
            pc, ps = self._pair(t, np.where(ok, dj, 0.0), qcost[i], cost_c[rows, j])
            pair_sum += np.where(ok, pc, 0.0)
            pair_sim += np.where(ok, ps, 0.0)
            um_cost += np.where(ok, 0.0, qcost[i])
            um_sim += np.where(ok, 0.0, 1.0 - qcost[i])
        left = valid & ~used
        um_cost += np.where(left, cost_c, 0.0).sum(axis=1)
        um_sim += np.where(left, 1.0 - cost_c, 0.0).sum(axis=1)
        count = (np.maximum(counts, len(qpl))).astype(np.float64)
        um_count = np.abs(counts - len(qpl)).astype(np.float64)
        return self._finish(pair_sum, pair_sim, um_cost, um_sim, count, um_count)

    def _optimal_term(self, t: ObjectType, qpl: F64) -> F64:
        # An assignment per case: exact, but a Python loop; greedy is the real-time choice.
        arr, counts = self.players[t]
        sim = self.similarity
        out = np.zeros(len(self))
        qcost = self._unmatched(qpl[:, 2])
        mq = len(qpl)
        for c in range(len(self)):
            nc = int(counts[c])
            cp = arr[c, :nc]
            ccost = self._unmatched(cp[:, 2])
            pairs: list[tuple[int, int]] = []
            if mq and nc:
                d = np.hypot(qpl[:, None, 0] - cp[None, :, 0], qpl[:, None, 1] - cp[None, :, 1])
                pc = d if sim.form is Form.SUMMED else d / (1.0 + d)
                if sim.capped(t):
                    pc = np.minimum(pc, (qcost[:, None] + ccost[None, :]) / 2.0)
                big = 1e12
                cost = np.zeros((mq + nc, nc + mq))
                cost[:mq, :nc] = pc
                cost[:mq, nc:] = big
                cost[mq:, :nc] = big
                cost[np.arange(mq), nc + np.arange(mq)] = qcost
                cost[mq + np.arange(nc), np.arange(nc)] = ccost
                r, k = linear_sum_assignment(cost)
                pairs = [(int(i), int(j)) for i, j in zip(r, k, strict=True) if i < mq and j < nc]
                pd = np.array([d[i, j] for i, j in pairs])
                pq = np.array([qcost[i] for i, _ in pairs])
                pcase = np.array([ccost[j] for _, j in pairs])
            else:
                pd = pq = pcase = np.zeros(0)
            pair_cost, pair_sim = self._pair(t, pd, pq, pcase)
            ua = np.ones(mq, dtype=bool)
            ub = np.ones(nc, dtype=bool)
            for i, j in pairs:
                ua[i] = False
                ub[j] = False
            um_c = qcost[ua].sum() + ccost[ub].sum()
            um_s = (1.0 - qcost[ua]).sum() + (1.0 - ccost[ub]).sum()
            out[c] = self._finish(
                np.array([pair_cost.sum()]),
                np.array([pair_sim.sum()]),
                np.array([um_c]),
                np.array([um_s]),
                np.array([float(len(pairs) + ua.sum() + ub.sum())]),
                np.array([float(ua.sum() + ub.sum())]),
            )[0]
        return out

    def distances(self, query: Scene, weights: Weights) -> F64:
        """Weighted distances of the query to every case (types of weight 0 are skipped)."""
        w = weights.as_array()
        types = [t for t in OBJECT_TYPES if w[t] > 0]
        td = self.type_distances(query, types)
        return w @ td

    def knn(self, query: Scene, weights: Weights, k: int) -> list[Neighbour]:
        """The k nearest cases, nearest first; ties go to the case stored first."""
        if k < 1:
            raise ValueError("k must be at least 1")
        d = self.distances(query, weights)
        k = min(k, len(d))
        if k == 0:
            return []
        accept = presence_accepted(query, self.similarity.presence)
        if accept != 0xFF:
            # those that disagree on presence rank after those that agree: a full sort
            late = (accept >> self._presence(self.named_present)) & 1 == 0
            order = np.lexsort((np.arange(len(d)), d, late))[:k]
            return [Neighbour(int(o), float(d[o])) for o in order]
        idx = np.argpartition(d, k - 1)[:k] if k < len(d) else np.arange(len(d))
        # argpartition may cut a tie at the k-th distance arbitrarily: take every case at it
        kth = d[idx].max()
        idx = np.flatnonzero(d <= kth)
        order = np.lexsort((idx, d[idx]))[:k]
        return [Neighbour(int(idx[o]), float(d[idx[o]])) for o in order]
