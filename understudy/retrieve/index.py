"""The case-base index: a case base in a compact structure of arrays, scanned by a fused kernel.

Layout (`to_arrays` / `from_arrays` persist exactly these arrays):

- `dense` (N, 7) uint32: the ball, the two goals and the four lines, one slot each (a scene sees
  at most one of each), `ABSENT` where the case does not see it;
- `flag_slot` / `flag_code` (one entry per seen flag, case after case, by slot): which of the 53
  flags and where; `counts[:, 0]` says how many flags each case holds;
- `teammate_code`, `opponent_code`, `unknown_code`: each case's players of that type, sorted by
  (distance, message order); `counts[:, 1:4]` says how many;
- a position `code` is, on the grid (every distance a multiple of 0.1 m and every direction a
  whole degree in [-180, 180], which is what rcssserver sends), `decimetres | (direction + 180)
  << 16`; off the grid (`grid` false) it indexes `positions` (distinct (distance, direction)
  pairs). About 4 bytes an object, ~140 bytes a real case.

Exactness. A position decodes to the very float64 coordinates the reference computes (the tables
hold `r10 / 10`, `cos(radians(a))`, `sin(radians(a))` and the unmatched cost by distance, made by
the reference's own functions), and the kernel does its arithmetic in float64, so a per-type term
differs from `understudy.retrieve.similarity.type_distances` only by the order of float additions (≤
a few ulps). Greedy matching follows the reference's tie rule (distances within `similarity.TIE` of
the nearest are equal: the case player nearer the viewer, then first in the message, wins). The k-NN
prunes with partial sums, which are exact lower bounds of the kernel's own sums, so `knn` equals a
stable sort of `distances`, bit for bit.

Speed (see `understudy bench retrieval`): types of weight 0 are never read. Once the first block
of 64 cases has set a k-th best, cases are bounded from a few bytes each: the ball's float32
position (an exact lower bound of the ball term, with a margin for the rounding) and, under
greedy matching, per player type the count and the range bins of the nearest and farthest
player (`index_kernel.player_tables`: the triangle inequality bounds every pair by the gap in
range, and greedy matching leaves exactly the query's farthest players unmatched). The bounds
are summed as the terms will be, so their sum is an exact lower bound of the distance. They
come in two steps: first per group of 16 consecutive cases (consecutive sees of one player
look alike), from a summary of the group, in one pass over all groups before the scan, which
skips 80-90 % of the groups on the shared logs; for the groups it leaves, the goals' and lines'
group bound (the box around each slot's positions in the group: the nearest a case's goal or
line can be to the query's) is added, which skips about half of what is left on rcssserver 19
queries; then per case, for the groups left. The few
cases left after that (2-5 %) are batched and get their terms in `EVAL_ORDER`, each dropped as
soon as its partial sum plus the bounds still to come cannot beat the k-th best.
`lower_bounds` and `group_lower_bounds` expose the bounds (tested to never exceed the terms,
and the cases' bounds).

The capped pair cost (`similarity.PairCost.CAPPED`, and `UNRANKED` for every type but the ball
where presence ranks by it: the kernel's `BALL_UNCAPPED`, under which the ball's terms and bounds
are the plain ones) lowers every pair to at most the mean of its two objects' unmatched costs,
so each bound takes the same minimum with a lower bound of that mean: the query object's cost,
exact, and the case object's at a range no nearer than it can be (the ball's float32 range
rounded up, the group's largest range of a goal or line slot, the far bin of the player bound;
0 where the bound knows no range, the near bin's half).

Presence (`Similarity.presence`). Each case's `presence` code (3 bits: ball, `g l`, `g r`, from
the dense slots) is kept beside the layout, and each group's codes as 8 bits. The query's
`similarity.accepted` codes (those that agree with its own under the rule; its ball's range is
the parsed distance, as in the reference) are 8 bits too. The k-NN then scans twice, with the
same bounds: first only the cases of an accepted code (groups with none skipped whole), then,
if they are fewer than k, the others for the rest; so it ranks by (presence disagrees,
distance, index), as `knn.knn_reference` does. `distances` and
`type_distances` do not depend on it; `mismatch` says which cases rank late.
`NUMBA_DISABLE_JIT=1` runs the same kernel as plain Python; `understudy.retrieve.index_numpy` is the
earlier all-NumPy index, kept as a second oracle.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from understudy.cases.context import CaseContext
from understudy.protocol import Command
from understudy.retrieve import index_kernel as kern
from understudy.retrieve.features import FeatureTable
from understudy.retrieve.knn import Neighbour
from understudy.retrieve.similarity import Form, Matching, PairCost, Similarity, accepted
from understudy.retrieve.weights import Weights
from understudy.soccer.field import FLAGS, GOALS, LINES
from understudy.soccer.scene import OBJECT_TYPES, ObjectType, Scene

__all__ = ["ARRAY_NAMES", "EVAL_ORDER", "CaseIndex"]

F64 = npt.NDArray[np.float64]
Arrays = dict[str, npt.NDArray[np.generic]]

ABSENT = int(kern.ABSENT)
DENSE_SLOT: dict[ObjectType, dict[str, int]] = {
    ObjectType.BALL: {"b": 0},
    ObjectType.GOAL: {n: 1 + i for i, n in enumerate(GOALS)},
    ObjectType.LINE: {n: 3 + i for i, n in enumerate(LINES)},
}
# by type value: indexing a tuple with an IntEnum is C, hashing one calls Enum.__hash__
_DENSE_SLOT_BY_TYPE = tuple(DENSE_SLOT.get(t, {}) for t in ObjectType)
_FLAG, _TEAMMATE = ObjectType.FLAG, ObjectType.TEAMMATE  # a member's lookup costs ~0.2 µs
FLAG_NAMES: tuple[str, ...] = tuple(sorted(FLAGS))
FLAG_SLOT = {n: i for i, n in enumerate(FLAG_NAMES)}
PLAYER_CODE_NAMES = ("teammate_code", "opponent_code", "unknown_code")
ARRAY_NAMES = ("counts", "dense", "flag_slot", "flag_code", *PLAYER_CODE_NAMES, "positions")
"""The keys of `CaseIndex.to_arrays()`, besides `grid` (a 0-d bool array)."""

EVAL_ORDER: tuple[ObjectType, ...] = (
    ObjectType.GOAL,
    ObjectType.LINE,
    ObjectType.BALL,
    ObjectType.FLAG,
    ObjectType.TEAMMATE,
    ObjectType.OPPONENT,
    ObjectType.UNKNOWN,
)
"""The order the kernel adds the weighted terms in: cheap and selective first. The ball comes
after the goals and lines: its bound, which every case in the running has passed, is nearly the
term itself, so computing the term early would drop almost nothing; until then the bound stands
in for it. The player types come last (the kernel relies on it)."""

_FORM_CODE = {Form.SUMMED: kern.SUMMED, Form.BOUNDED: kern.BOUNDED, Form.MATCHED: kern.MATCHED}


def _form_code(sim: Similarity) -> int:
    """The kernel's code of the similarity's form and pair cost."""
    code = _FORM_CODE[sim.form]
    if sim.pair is not PairCost.PLAIN:
        code |= kern.CAPPED
        if not sim.capped(ObjectType.BALL):
            code |= kern.BALL_UNCAPPED
    if sim.sensor(ObjectType.BALL):
        code |= kern.BALL_SENSOR
    return code


PRESENCE_SLOTS = (0, 1, 2)  # the dense slots of `similarity.PRESENCE_NAMES`, bit by bit
_BALL_SLOT = PRESENCE_SLOTS[0]
_SCAN_K_MAX = 64  # above this, a full scan and a sort beat keeping a sorted top-k
_NO_TABLES = np.zeros((0, 3, kern.N_BINS))  # no player bound (optimal matching, or no k-NN)
_NO_SEEDS = np.zeros(0, dtype=np.int64)
_NO_BALL = np.zeros(0)  # no ball bound (the query sees a ball by another name, or no k-NN)
_NO_FEATURES = np.zeros(0)  # no context feature weighs: every case's sum starts at 0
_EVERY_CODE = 0xFF  # every presence code agrees: no presence ranking


@dataclass(frozen=True, slots=True)
class _Query:
    qd: F64  # (7, 4) dense slots: x, y, unmatched cost, present
    qf: F64  # (53, 4) flags: the same
    q_extra: F64  # (4, 2): ball/goal/line: unknown names' cost and count; flag: the totals
    qpl: F64  # (3, M, 3) players per type, sorted: x, y, unmatched cost
    qm: npt.NDArray[np.int64]  # (3,) how many players of each type
    qtail: F64  # (3, M + 1): qtail[p, n] = the cost of the players from the n-th on
    ball: float | None  # the ball's distance as parsed (None: no "b"), for presence's reach


def _on_grid(r: F64, a: F64) -> bool:
    r10 = np.rint(r * 10.0)
    return bool(
        np.all(r10 / 10.0 == r)
        and np.all((r10 >= 0) & (r10 < 0xFFFF))
        and np.all(np.rint(a) == a)
        and np.all(np.abs(a) <= 180)
    )


class CaseIndex:
    """An immutable, query-ready case base (built for one `Similarity`)."""

    def __init__(
        self, arrays: Mapping[str, npt.NDArray[np.generic]], actions: Sequence[Command],
        similarity: Similarity, features: FeatureTable | None = None,
    ) -> None:  # fmt: skip
        self.counts = np.ascontiguousarray(arrays["counts"], dtype=np.uint8)
        n = self.counts.shape[0]
        if self.counts.shape != (n, 4):
            raise ValueError(f"counts must be (N, 4), not {self.counts.shape}")
        if len(actions) != n:
            raise ValueError(f"one action per case: {len(actions)} actions for {n} cases")
        self.dense = np.ascontiguousarray(arrays["dense"], dtype=np.uint32).reshape(n, 7)
        self.flag_slot = np.ascontiguousarray(arrays["flag_slot"], dtype=np.uint8)
        self.flag_code = np.ascontiguousarray(arrays["flag_code"], dtype=np.uint32)
        # the kernel reads the three player types from one array, each after the one before
        self.pcode = np.concatenate(
            [np.asarray(arrays[k], dtype=np.uint32).reshape(-1) for k in PLAYER_CODE_NAMES]
        )
        self.positions = np.ascontiguousarray(arrays["positions"], dtype=np.float64).reshape(-1, 2)
        self.grid = bool(arrays["grid"])
        totals = self.counts.sum(axis=0, dtype=np.int64)
        lengths = [len(self.flag_slot), *(len(arrays[k]) for k in PLAYER_CODE_NAMES)]
        if len(self.flag_code) != len(self.flag_slot) or list(totals) != lengths:
            raise ValueError(f"the counts {list(totals)} disagree with the arrays {lengths}")
        if len(self.flag_slot) and int(self.flag_slot.max()) >= len(FLAG_NAMES):
            raise ValueError("a flag slot is out of range")
        self.actions = list(actions)
        self.similarity = similarity
        if features is not None and len(features) != n:
            raise ValueError(f"the features hold {len(features)} cases, the index {n}")
        # the cases' context features; None (built without contexts): they cannot be weighed,
        # and the index costs what it did before there were features
        self.features = features
        kinds = sorted({a.kind for a in self.actions})
        self.kind_names = kinds
        lookup = {k: i for i, k in enumerate(kinds)}
        self.kinds = np.array([lookup[a.kind] for a in self.actions], dtype=np.int16)
        self._cursor0 = np.array([0, 0, totals[1], totals[1] + totals[2]], dtype=np.int64)
        self._tables = self._make_tables()
        self._max_players = max(1, int(self.counts[:, 1:].max())) if n else 1
        # where each case's flags and players of each type begin
        ends = np.cumsum(self.counts, axis=0, dtype=np.int64)
        self._starts = np.ascontiguousarray(
            (ends - self.counts + self._cursor0).T.astype(
                np.int32 if len(self.flag_slot) + len(self.pcode) < 1 << 31 else np.int64
            )
        )
        self._cball, self._cpl = self._bound_layout()
        self._gball, self._gpl = kern.group_summaries(self._cball, self._cpl, n)
        self._gdense = kern.dense_summaries(self.dense, n, self.grid, *self._tables)
        self.presence = np.zeros(n, dtype=np.uint8)
        for bit, slot in enumerate(PRESENCE_SLOTS):
            self.presence |= (self.dense[:, slot] != ABSENT).astype(np.uint8) << bit
        # each group's presence codes as bits, so a scan for one code skips groups without it
        padded = np.zeros(-(-n // kern.GROUP) * kern.GROUP, dtype=np.uint8)
        padded[:n] = 1 << self.presence
        self._gpres = np.bitwise_or.reduce(padded.reshape(-1, kern.GROUP), axis=1)
        # the unmatched cost at the viewer and the falloff, which the bounds' arithmetic takes
        self._ubase = similarity.unmatched_cost(0.0)
        self._ufun = np.array([self._ubase, similarity.falloff])

    # -- building and storage ---------------------------------------------------------------

    @classmethod
    def build(
        cls,
        scenes: Sequence[Scene],
        actions: Sequence[Command],
        similarity: Similarity = Similarity(),
        contexts: Sequence[CaseContext | None] | None = None,
    ) -> CaseIndex:
        """Build the index of a case base (scenes and their actions, in storage order), with
        the context features' table when `contexts` are given (None for a case whose context is
        not known): without it, the index cannot weigh the features."""
        if len(scenes) != len(actions):
            raise ValueError("one action per scene")
        table = None if contexts is None else FeatureTable(scenes, contexts)
        return cls(encode_scenes(scenes), actions, similarity, table)

    @classmethod
    def from_arrays(
        cls,
        arrays: Mapping[str, npt.NDArray[np.generic]],
        actions: Sequence[Command],
        similarity: Similarity = Similarity(),
        features: FeatureTable | None = None,
    ) -> CaseIndex:
        """An index from the arrays `to_arrays` gave (no per-scene work: fast loading), with
        the context features of the index they came from, if any."""
        missing = {*ARRAY_NAMES, "grid"} - set(arrays)
        if missing:
            raise ValueError(f"index arrays missing: {sorted(missing)}")
        return cls(arrays, actions, similarity, features)

    def to_arrays(self) -> Arrays:
        """The compact layout as named arrays (independent of the similarity settings)."""
        return {
            "counts": self.counts,
            "dense": self.dense,
            "flag_slot": self.flag_slot,
            "flag_code": self.flag_code,
            **dict(zip(PLAYER_CODE_NAMES, self._player_codes(), strict=True)),
            "positions": self.positions,
            "grid": np.array(self.grid),
        }

    def _player_codes(self) -> list[npt.NDArray[np.uint32]]:
        ends = [*self._cursor0[1:].tolist(), len(self.pcode)]
        return [self.pcode[ends[p] : ends[p + 1]] for p in range(3)]

    def _make_tables(self) -> tuple[F64, F64, F64, F64]:
        sim = self.similarity
        if self.grid:
            top = 0
            codes = [self.dense[self.dense != ABSENT], self.flag_code, self.pcode]
            for c in codes:
                if len(c):
                    top = max(top, int((c & 0xFFFF).max()))
            rt = np.arange(top + 1, dtype=np.float64) / 10.0
            deg = [math.radians(float(a - 180)) for a in range(361)]
            ct = np.array([math.cos(a) for a in deg])
            st = np.array([math.sin(a) for a in deg])
            ut = np.array([sim.unmatched_cost(float(x)) for x in rt])
            return rt, ct, st, ut
        x = np.empty(len(self.positions))
        y = np.empty(len(self.positions))
        u = np.empty(len(self.positions))
        for i, (dist, a) in enumerate(self.positions.tolist()):
            rad = math.radians(a)
            x[i], y[i] = dist * math.cos(rad), dist * math.sin(rad)
            u[i] = sim.unmatched_cost(dist)
        return np.zeros(1), x, y, u

    def _player_ranges(self) -> tuple[npt.NDArray[np.uint16], npt.NDArray[np.uint16]]:
        """Per player type and case, where the player bound looks up its two halves: the count
        times kern.N_BINS plus the bin (kern.BINS_PER_M) of the nearest player's range, rounded
        down, and of the farthest's, rounded up (kern.LAST_BIN: beyond the last bin)."""
        n = len(self.counts)
        plo = np.zeros((3, n), dtype=np.uint16)
        phi = np.zeros((3, n), dtype=np.uint16)
        if self.grid:
            r = (self.pcode & 0xFFFF).astype(np.float64) / 10.0
        else:
            r = self.positions[self.pcode.astype(np.int64), 0] if len(self.pcode) else np.zeros(0)
        for p in range(3):
            cnt = self.counts[:, p + 1].astype(np.int64)
            has = cnt > 0
            first = self._cursor0[p + 1] + np.cumsum(cnt) - cnt
            near = r[first[has]]
            far = r[first[has] + cnt[has] - 1]  # players are stored nearest first
            plo[p, has] = np.minimum(np.floor(near * kern.BINS_PER_M), kern.LAST_BIN)
            top = np.ceil(far * kern.BINS_PER_M)
            phi[p, has] = np.where(top < kern.LAST_BIN, top, kern.LAST_BIN)
            plo[p] += (cnt * kern.N_BINS).astype(np.uint16)
            phi[p] += (cnt * kern.N_BINS).astype(np.uint16)
        return plo, phi

    def _bound_layout(self) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.uint16]]:
        """What the bounds read of each case, group by group (`index_kernel.GROUP`; the last
        group padded): (groups, 2, GROUP) ball x, y and (groups, 6, GROUP) player ranges."""
        n = len(self.counts)
        groups = -(-n // kern.GROUP)
        ball = np.full((2, groups * kern.GROUP), np.nan, dtype=np.float32)
        ball[:, :n] = self._ball_positions()
        ranges = np.zeros((6, groups * kern.GROUP), dtype=np.uint16)
        ranges[0::2, :n], ranges[1::2, :n] = self._player_ranges()
        return (
            np.ascontiguousarray(ball.reshape(2, groups, kern.GROUP).transpose(1, 0, 2)),
            np.ascontiguousarray(ranges.reshape(6, groups, kern.GROUP).transpose(1, 0, 2)),
        )

    def _ball_positions(self) -> npt.NDArray[np.float32]:
        """(2, N): each case's ball x and y as float32 (NaN where unseen), for the ball bound."""
        out = np.full((2, len(self.counts)), np.nan, dtype=np.float32)
        code = self.dense[:, 0]
        seen = code != ABSENT
        rt, ct, st, _ = self._tables
        c = code[seen].astype(np.int64)
        if self.grid:
            r = rt[c & 0xFFFF]
            out[0, seen] = r * ct[c >> 16]
            out[1, seen] = r * st[c >> 16]
        else:
            out[0, seen] = ct[c]
            out[1, seen] = st[c]
        return out

    # -- the public surface -------------------------------------------------------------------

    def __len__(self) -> int:
        return len(self.actions)

    @property
    def nbytes(self) -> int:
        """Memory the arrays hold (the layout and what the kernel derives from it)."""
        arrays: list[npt.NDArray[np.generic]] = [
            self.counts, self.dense, self.flag_slot, self.flag_code, self.pcode, self.positions,
            self.kinds, self._starts, self._cball, self._cpl, self._gball, self._gpl,
            self._gdense, self.presence, self._gpres,
        ]  # fmt: skip
        features = 0 if self.features is None else self.features.nbytes
        return sum(a.nbytes for a in arrays) + features

    def type_distances(self, query: Scene, types: Sequence[ObjectType] = OBJECT_TYPES) -> F64:
        """The per-type distance terms of the query against every case: (7, N); rows of types
        not asked for are 0."""
        out = np.zeros((len(OBJECT_TYPES), len(self)))
        wanted = {int(t) for t in types}
        order = np.array([int(t) for t in EVAL_ORDER if t in wanted], dtype=np.int64)
        if len(self) and len(order):
            self._scan(self._encode_query(query), order, np.ones(len(OBJECT_TYPES)), 0, terms=out)
        return out

    def lower_bounds(self, query: Scene) -> F64:
        """The per-type lower bounds `knn` prunes with, against every case: (7, N), each at
        most the matching row of `type_distances`; the ball's and, under greedy matching, the
        players' come from a few bytes a case; the other rows are 0."""
        out = np.zeros((len(OBJECT_TYPES), len(self)))
        if len(self):
            _, ptab, ball_q = self._every_bound_input(query)
            kern.lower_bounds(
                self._cball, self._cpl, ptab, ball_q,
                _form_code(self.similarity), out,
            )  # fmt: skip
        return out

    def group_lower_bounds(self, query: Scene) -> F64:
        """The coarser bounds `knn` tries first, one per group of `index_kernel.GROUP`
        consecutive cases: (7, groups), each at most the matching row of `lower_bounds` for
        every case of its group (the ball's and, under greedy matching, the players'), and the
        goals' and lines', at most those terms (`type_distances`) of every case of its group."""
        groups = -(-len(self) // kern.GROUP)
        out = np.zeros((len(OBJECT_TYPES), groups))
        if len(self):
            q, ptab, ball_q = self._every_bound_input(query)
            kern.group_bounds(
                self._gball, self._gpl, self._gdense, len(self), ptab, ball_q, q.qd, q.q_extra,
                self._ufun, _form_code(self.similarity), out,
            )  # fmt: skip
        return out

    def feature_distances(self, query: Scene, context: CaseContext | None = None) -> F64:
        """The context feature terms of the query (and its context) against every case:
        (5, N), `weights.FEATURES` order."""
        return self._feature_table().terms(query, context)

    def distances(self, query: Scene, weights: Weights, context: CaseContext | None = None) -> F64:
        """Weighted distances of the query to every case (types of weight 0 are skipped), summed
        exactly as `knn` sums them: the weighted context features first, then the types in
        `EVAL_ORDER`."""
        w = weights.as_array()
        out = np.zeros(len(self))
        if len(self):
            fd = self._offsets(query, weights, context)
            self._scan(self._encode_query(query), self._order(w), w, 0, dist=out, fd=fd)
        return out

    def knn(
        self, query: Scene, weights: Weights, k: int, context: CaseContext | None = None
    ) -> list[Neighbour]:
        """The k nearest cases, nearest first; ties go to the case stored first."""
        return self.knn_profile(query, weights, k, context)[0]

    def knn_batch(
        self,
        queries: Sequence[Scene],
        weights: Weights,
        k: int,
        contexts: Sequence[CaseContext | None] | None = None,
    ) -> list[list[Neighbour]]:
        """`knn` for each query (and its context) in turn."""
        ctx = contexts if contexts is not None else [None] * len(queries)
        return [self.knn(q, weights, k, c) for q, c in zip(queries, ctx, strict=True)]

    def knn_profile(
        self, query: Scene, weights: Weights, k: int, context: CaseContext | None = None
    ) -> tuple[list[Neighbour], tuple[tuple[ObjectType, int], ...]]:
        """`knn`, and for each weighted type, in the order the kernel adds them, how many cases
        were still in the running when it came (the pruning at work)."""
        if k < 1:
            raise ValueError("k must be at least 1")
        n = len(self)
        k = min(k, n)
        w = weights.as_array()
        order = self._order(w)
        types = tuple(ObjectType(int(t)) for t in order)
        if k == 0:
            return [], tuple((t, 0) for t in types)
        q = self._encode_query(query)
        fd = self._offsets(query, weights, context)
        if k > _SCAN_K_MAX:
            d = np.zeros(n)
            self._scan(q, order, w, 0, dist=d, fd=fd)
            idx = np.lexsort((np.arange(n), d, self.mismatch(query)))[:k]
            return [Neighbour(int(i), float(d[i])) for i in idx], tuple((t, n) for t in types)
        stats = np.zeros(len(order), dtype=np.int64)
        if self._accepted(q) == _EVERY_CODE:
            out = self._scan_best(q, order, w, k, stats, kern.ANY_PRESENCE, fd)
        else:
            # those that agree on presence first, then, if they are fewer than k, the others
            out = self._scan_best(q, order, w, k, stats, kern.SAME_PRESENCE, fd)
            if len(out) < k:
                out += self._scan_best(q, order, w, k - len(out), stats, kern.OTHER_PRESENCE, fd)
        return out, tuple((t, int(s)) for t, s in zip(types, stats, strict=True))

    def presence_of(self, query: Scene) -> int:
        """The query's `similarity.presence` code, as the index reads it."""
        return _presence_code(self._encode_query(query))

    def mismatch(self, query: Scene) -> npt.NDArray[np.bool_]:
        """(N,): the cases that rank after the others under `Similarity.presence` (none when
        the similarity does not rank by presence)."""
        accept = self._accepted(self._encode_query(query))
        return np.asarray((accept >> self.presence) & 1 == 0)

    def _accepted(self, q: _Query) -> int:
        """The presence codes that rank first for the query (`similarity.accepted`)."""
        return accepted(_presence_code(q), q.ball, self.similarity.presence)

    def _scan_best(
        self,
        q: _Query,
        order: npt.NDArray[np.int64],
        w: F64,
        k: int,
        stats: npt.NDArray[np.int64],
        sense: int,
        fd: F64 = _NO_FEATURES,
    ) -> list[Neighbour]:
        best_d = np.empty(k)
        best_i = np.empty(k, dtype=np.int64)
        found = self._scan(q, order, w, k, best=(best_d, best_i), stats=stats, sense=sense, fd=fd)
        return [Neighbour(int(best_i[j]), float(best_d[j])) for j in range(found)]

    # -- the kernel's arguments -----------------------------------------------------------------

    def _feature_table(self) -> FeatureTable:
        if self.features is None:
            raise ValueError(
                "this index was built without the cases' contexts: it cannot weigh the context "
                "features (build it with contexts)"
            )
        return self.features

    def _offsets(self, query: Scene, weights: Weights, context: CaseContext | None) -> F64:
        """Each case's weighted context feature terms, where the kernel starts its sum (none
        when no feature weighs: the sums are then today's, bit for bit)."""
        if not weights.has_features or not len(self):
            return _NO_FEATURES
        return self._feature_table().distances(query, context, weights.feature_array())

    @staticmethod
    def _order(w: F64) -> npt.NDArray[np.int64]:
        return np.array([int(t) for t in EVAL_ORDER if w[t] > 0], dtype=np.int64)

    def _scan(
        self,
        q: _Query,
        order: npt.NDArray[np.int64],
        w: F64,
        k: int,
        *,
        best: tuple[F64, npt.NDArray[np.int64]] | None = None,
        stats: npt.NDArray[np.int64] | None = None,
        dist: F64 | None = None,
        terms: F64 | None = None,
        sense: int = kern.ANY_PRESENCE,
        fd: F64 = _NO_FEATURES,
    ) -> int:
        sim = self.similarity
        optimal = sim.matching is Matching.OPTIMAL
        mode = 0 if best is not None else 1 if dist is not None else 2
        none = np.zeros(0)
        best_d, best_i = best if best is not None else (none, np.zeros(0, dtype=np.int64))
        ptab, ball_q = _NO_TABLES, _NO_BALL
        if mode == 0:
            ptab, ball_q = self._bound_inputs(q, order)
        found: int = kern.scan(
            k, order, w, self._starts, self.counts, self.dense, self.flag_slot, self.flag_code,
            self.pcode, q.qd, q.qf, q.q_extra, q.qpl, q.qm, q.qtail,
            _form_code(sim), optimal, self.grid,
            *self._tables, self._max_players, best_d, best_i,
            stats if stats is not None else np.zeros(len(order), dtype=np.int64),
            dist if dist is not None else none,
            terms if terms is not None else np.zeros((0, 0)),
            mode, self._cpl, ptab, _NO_SEEDS, self._cball, ball_q, self._gball, self._gpl,
            self._gdense, self._ufun, self.presence, self._gpres, self._accepted(q), sense,
            fd, self._group_minima(fd) if mode == 0 else _NO_FEATURES,
        )  # fmt: skip
        return found

    def _group_minima(self, fd: F64) -> F64:
        """The least of each group's (index_kernel.GROUP) feature sums: their group bound."""
        if not len(fd):
            return _NO_FEATURES
        groups = -(-len(fd) // kern.GROUP)
        padded = np.full(groups * kern.GROUP, np.inf)
        padded[: len(fd)] = fd
        minima: F64 = padded.reshape(groups, kern.GROUP).min(axis=1)
        return minima

    def _every_bound_input(self, query: Scene) -> tuple[_Query, F64, F64]:
        """The encoded query and `_bound_inputs` with every type weighted (what the exposed
        bounds show)."""
        q = self._encode_query(query)
        return q, *self._bound_inputs(q, np.arange(len(OBJECT_TYPES), dtype=np.int64))

    def _bound_inputs(self, q: _Query, order: npt.NDArray[np.int64]) -> tuple[F64, F64]:
        """The player bound's tables (none for optimal matching or unweighted players) and the
        query's ball for the ball bound (none when it sees no ball)."""
        sim = self.similarity
        ptab = _NO_TABLES
        ubase = self._ubase
        if sim.matching is Matching.GREEDY and int(order.max(initial=0)) >= ObjectType.TEAMMATE:
            ptab = kern.player_tables(
                q.qpl, q.qm, q.qtail, _form_code(sim), ubase, sim.falloff, self._max_players
            )
        ball_q = _NO_BALL
        if q.q_extra[ObjectType.BALL, 1] == 0:  # no ball but "b", if any
            ball_q = np.array(
                [*q.qd[0, :3], math.hypot(q.qd[0, 0], q.qd[0, 1]), q.qd[0, 3], ubase, sim.falloff]
            )
        return ptab, ball_q

    def _encode_query(self, query: Scene) -> _Query:
        # Plain Python values per object and each array filled once: item assignment into
        # NumPy arrays, one object at a time, cost more than the k-NN of a small case base.
        sim = self.similarity
        ubase = self._ubase
        falloff = sim.falloff  # unmatched_cost's arithmetic, bit for bit, without its calls
        dense: dict[int, tuple[float, float, float, float]] = {}
        flags: dict[int, tuple[float, float, float, float]] = {}
        extra = [[0.0, 0.0] for _ in range(4)]
        players: tuple[list[tuple[float, int, float, float, float]], ...] = ([], [], [])
        seen: list[set[str]] = [set() for _ in range(4)]  # names taken, by type
        flag, teammate = _FLAG, _TEAMMATE
        ball: float | None = None
        for i, o in enumerate(query.objects):
            r = o.distance
            t = o.type
            if r is None:
                continue
            player = t >= teammate
            if not player and o.close and o.name in ("F", "G"):  # not `named`
                continue
            a = math.radians(o.direction)
            x, y = r * math.cos(a), r * math.sin(a)
            u = ubase / (1.0 + r / falloff) if falloff > 0 else ubase
            if player:
                players[t - teammate].append((r, i, x, y, u))
                continue
            taken = seen[t]
            if o.name in taken:
                continue
            taken.add(o.name)
            if t is flag:
                slot = FLAG_SLOT.get(o.name)
                into = flags
            else:
                slot = _DENSE_SLOT_BY_TYPE[t].get(o.name)
                into = dense
            if slot is None:  # a name no case holds: always unmatched
                extra[t][0] += u
                extra[t][1] += 1.0
            else:
                into[slot] = (x, y, u, 1.0)
                if into is dense and slot == _BALL_SLOT:
                    ball = r
        qd = np.zeros((7, 4))
        if dense:
            qd[list(dense)] = list(dense.values())
        qf = np.zeros((len(FLAG_NAMES), 4))
        # summed in slot order, as the kernel takes matched flags back out: a query whose flags
        # all match leaves exactly 0
        total = 0.0
        for slot in sorted(flags):
            total += flags[slot][2]
        if flags:
            qf[list(flags)] = list(flags.values())
        extra[flag][0] += total
        extra[flag][1] += float(len(flags))
        m = max(1, *(len(p) for p in players))
        qpl = np.zeros((3, m, 3))
        qm = np.zeros(3, dtype=np.int64)
        qtail = np.zeros((3, m + 1))
        for p, rows in enumerate(players):
            if not rows:
                continue
            rows.sort()
            qm[p] = len(rows)
            qpl[p, : len(rows)] = [row[2:] for row in rows]
            tail = [0.0] * (len(rows) + 1)
            for j in range(len(rows) - 1, -1, -1):
                tail[j] = tail[j + 1] + rows[j][4]
            qtail[p, : len(tail)] = tail
        return _Query(qd, qf, np.array(extra), qpl, qm, qtail, ball)


def _presence_code(q: _Query) -> int:
    code = 0
    for bit, slot in enumerate(PRESENCE_SLOTS):
        if q.qd[slot, 3] > 0.0:
            code |= 1 << bit
    return code


def encode_scenes(scenes: Sequence[Scene]) -> Arrays:
    """The compact layout of a case base (see the module docstring); objects the similarity
    ignores (no distance, unnamed close flags and goals) are dropped, named objects after the
    first of their name too, as in the reference."""
    n = len(scenes)
    counts = np.zeros((n, 4), dtype=np.uint8)
    dense_r = np.full((n, 7), np.nan)
    dense_a = np.zeros((n, 7))
    flag_slot: list[int] = []
    flag_ra: list[tuple[float, float]] = []
    player_ra: list[list[tuple[float, float]]] = [[], [], []]
    for c, scene in enumerate(scenes):
        seen: set[tuple[ObjectType, str]] = set()
        players: list[list[tuple[float, int, float]]] = [[], [], []]
        flags: list[tuple[int, float, float]] = []
        for i, o in enumerate(scene.objects):
            if o.distance is None:
                continue
            if o.type.is_player:
                players[o.type - ObjectType.TEAMMATE].append((o.distance, i, o.direction))
                continue
            if not o.named or (o.type, o.name) in seen:
                continue
            seen.add((o.type, o.name))
            if o.type is ObjectType.FLAG:
                slot = FLAG_SLOT.get(o.name)
                if slot is None:
                    raise ValueError(f"case {c}: unknown flag {o.name!r}")
                flags.append((slot, o.distance, o.direction))
            else:
                slot = DENSE_SLOT[o.type].get(o.name)
                if slot is None:
                    raise ValueError(f"case {c}: unknown {o.type.label} {o.name!r}")
                dense_r[c, slot] = o.distance
                dense_a[c, slot] = o.direction
        flags.sort()  # by slot: see _encode_query
        counts[c, 0] = len(flags)
        flag_slot.extend(f[0] for f in flags)
        flag_ra.extend((f[1], f[2]) for f in flags)
        for p in range(3):
            if len(players[p]) > 255:
                raise ValueError(f"case {c}: more than 255 players of one type")
            counts[c, p + 1] = len(players[p])
            player_ra[p].extend((r, a) for r, _i, a in sorted(players[p]))
    present = ~np.isnan(dense_r)
    parts = [
        np.column_stack([dense_r[present], dense_a[present]]),
        np.array(flag_ra, dtype=np.float64).reshape(-1, 2),
        *(np.array(p, dtype=np.float64).reshape(-1, 2) for p in player_ra),
    ]
    every = np.concatenate(parts)
    grid = _on_grid(every[:, 0], every[:, 1])
    if grid:
        positions = np.zeros((0, 2))
        codes = (np.rint(every[:, 0] * 10).astype(np.uint32)) | (
            (every[:, 1].astype(np.int64) + 180).astype(np.uint32) << 16
        )
    else:
        positions, inverse = np.unique(every, axis=0, return_inverse=True)
        codes = inverse.reshape(-1).astype(np.uint32)
    bounds = np.cumsum([0, *(len(p) for p in parts)])
    pieces = [codes[bounds[j] : bounds[j + 1]] for j in range(len(parts))]
    dense = np.full((n, 7), ABSENT, dtype=np.uint32)
    dense[present] = pieces[0]
    return {
        "counts": counts,
        "dense": dense,
        "flag_slot": np.array(flag_slot, dtype=np.uint8),
        "flag_code": pieces[1],
        **dict(zip(PLAYER_CODE_NAMES, pieces[2:], strict=True)),
        "positions": positions,
        "grid": np.array(grid),
    }
