"""The context features: what a case knew beside its see, as distance terms in [0, 1].

`D = Σ_t w_t D_t + Σ_f w_f D_f`: each feature (`weights.FEATURES`) adds a term that, like the
bounded form's, lies in [0, 1] and is 0 between equal contexts, so a weight of 0 leaves every
distance as it was. A context the case does not have (`None`: stored before contexts were) is
the empty context: no body, no play mode, no last action, nothing remembered.

- `body`: the mean, over the body sense's stamina, speed, head angle and view mode that either
  side knows, of `d / (1 + d)` with d the gap in units of `BODY_SCALES` (view mode: 0 if the
  same, else 1); 1 for a value only one side knows.
- `play_mode`, `last_action` (its kind): 0 if the same (or both unknown), else 1.
- `change`: the ball's motion relative to the viewer from the see's change values, radial
  `dist_change` and tangential `radians(dir_change) · distance` (m/cycle): `d / (1 + d)` of the
  gap between the two; 1 when only one side has them, 0 when neither does.
- `memory`: the mean, over the ball and goals that either side remembers (out of view), of 1
  when only one does, else the mean of `d / (1 + d)` (d the gap between the remembered
  egocentric positions, metres) and `a / (1 + a)` (a the gap in age, sees).

`feature_distances` is the reference, one pair at a time in plain Python; `FeatureTable` holds
a case base's features as arrays and gives every case's terms at once, with the same arithmetic
in the same order (every operation correctly rounded: the same floats, bit for bit).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Final

import numba
import numpy as np
import numpy.typing as npt

from understudy.cases.context import REMEMBERED, CaseContext
from understudy.soccer.scene import Scene

__all__ = [
    "BODY_SCALES",
    "FeatureTable",
    "context_distance",
    "feature_distances",
    "feature_values",
]

F64 = npt.NDArray[np.float64]

BODY_SCALES: Final = (1000.0, 0.1, 10.0)
"""The gap at which a body term reaches 0.5: stamina 1000 (ten cycles of full dashes, at 100 a
cycle), speed 0.1 m/cycle (a tenth of the top speed), head angle 10 degrees."""

_NONE: Final = -1.0  # the code of an unknown play mode, view mode or action
_NEW: Final = -2.0  # the code of a query's value that no case holds
_EMPTY = CaseContext()


@dataclass(frozen=True, slots=True)
class _Values:
    stamina: float
    speed: float
    head: float
    view: str | None
    play_mode: str | None
    action: str | None
    change: tuple[float, float] | None
    memory: tuple[tuple[float, float, float] | None, ...]


def feature_values(scene: Scene, context: CaseContext | None) -> _Values:
    """What the features compare of one case or query (NaN: not known)."""
    c = context or _EMPTY
    b = c.body
    nan = math.nan

    def num(v: float | None) -> float:
        return nan if v is None else v

    change = None
    for o in scene.objects:
        if o.name == "b" and not o.close:
            if o.distance is not None and o.dist_change is not None and o.dir_change is not None:
                change = (o.dist_change, math.radians(o.dir_change) * o.distance)
            break
    memory: list[tuple[float, float, float] | None] = []
    for name in REMEMBERED:
        m = c.remembered(name)
        if m is None:
            memory.append(None)
        else:
            a = math.radians(m.direction)
            memory.append((m.distance * math.cos(a), m.distance * math.sin(a), float(m.age)))
    return _Values(
        num(b.stamina) if b else nan,
        num(b.speed) if b else nan,
        num(b.head_angle) if b else nan,
        b.view_mode if b else None,
        c.play_mode,
        None if c.last_action is None else c.last_action.kind,
        change,
        tuple(memory),
    )


def _bounded(d: float) -> float:
    return d / (1.0 + d)


def _gap(a: float, b: float, scale: float) -> tuple[float, float]:
    """(cost, counted) of one numeric body value."""
    if math.isnan(a) and math.isnan(b):
        return 0.0, 0.0
    if math.isnan(a) or math.isnan(b):
        return 1.0, 1.0
    return _bounded(abs(a - b) / scale), 1.0


def feature_distances(
    query: Scene,
    query_context: CaseContext | None,
    case: Scene,
    case_context: CaseContext | None,
) -> F64:
    """The reference: the five feature terms between a query and a case (FEATURES order)."""
    q, c = feature_values(query, query_context), feature_values(case, case_context)
    out = np.zeros(5)
    cost, count = 0.0, 0.0
    for x, y, s in zip(
        (q.stamina, q.speed, q.head), (c.stamina, c.speed, c.head), BODY_SCALES, strict=True
    ):
        g, n = _gap(x, y, s)
        cost += g
        count += n
    if q.view is not None or c.view is not None:
        cost += 0.0 if q.view == c.view else 1.0
        count += 1.0
    out[0] = cost / count if count else 0.0
    out[1] = 0.0 if q.play_mode == c.play_mode else 1.0
    if q.change is not None and c.change is not None:
        dx, dy = q.change[0] - c.change[0], q.change[1] - c.change[1]
        out[2] = _bounded(math.sqrt(dx * dx + dy * dy))
    elif q.change is not None or c.change is not None:
        out[2] = 1.0
    out[3] = 0.0 if q.action == c.action else 1.0
    cost, count = 0.0, 0.0
    for mq, mc in zip(q.memory, c.memory, strict=True):
        if mq is None and mc is None:
            continue
        count += 1.0
        if mq is None or mc is None:
            cost += 1.0
            continue
        dx, dy = mq[0] - mc[0], mq[1] - mc[1]
        cost += (_bounded(math.sqrt(dx * dx + dy * dy)) + _bounded(abs(mq[2] - mc[2]))) / 2.0
    out[4] = cost / count if count else 0.0
    return out


def _compact(a: F64) -> npt.NDArray[np.floating]:
    """The array as float32 where that keeps every value (NaN included), else as it is: the
    terms read it back as the very float64 values."""
    f = a.astype(np.float32)
    return f if np.array_equal(f.astype(np.float64), a, equal_nan=True) else a


_NOT_REMEMBERED: Final = 0xFFFF  # a memory grid slot's distance code for "not remembered"
# cos and sin of every whole degree, by the reference's own functions (as the index's tables)
_COS = np.array([math.cos(math.radians(float(a - 180))) for a in range(361)])
_SIN = np.array([math.sin(math.radians(float(a - 180))) for a in range(361)])


class FeatureTable:
    """A case base's features as arrays: every case's terms against a query at once.

    About 70 bytes a case: numbers as float32 where that keeps them, the three words as codes,
    and the remembered positions, when on the server's grid (0.1 m, whole degrees, as it sends
    them), as decimetres and degrees decoded with the reference's own cos and sin."""

    def __init__(self, scenes: Sequence[Scene], contexts: Sequence[CaseContext | None]) -> None:
        if len(scenes) != len(contexts):
            raise ValueError(f"one context per scene: {len(contexts)} for {len(scenes)}")
        values = [feature_values(s, c) for s, c in zip(scenes, contexts, strict=True)]
        n = len(values)
        self._n = n
        body = np.array([(v.stamina, v.speed, v.head) for v in values]).reshape(n, 3).T
        self.body = tuple(_compact(np.ascontiguousarray(row)) for row in body)
        self._vocab: list[dict[str, float]] = [{}, {}, {}]
        self.codes = np.array(
            [[self._code(i, s, True) for i, s in enumerate((v.view, v.play_mode, v.action))]
             for v in values], dtype=np.int32,
        ).reshape(n, 3).T  # fmt: skip
        change = (
            np.array([v.change if v.change is not None else (math.nan, math.nan) for v in values])
            .reshape(n, 2)
            .T
        )
        self.change = tuple(_compact(np.ascontiguousarray(row)) for row in change)
        self._memory_arrays(contexts, n)

    def _memory_arrays(self, contexts: Sequence[CaseContext | None], n: int) -> None:
        k = len(REMEMBERED)
        r = np.full((k, n), math.nan)
        a = np.zeros((k, n))
        age = np.full((k, n), math.nan)
        for i, c in enumerate(contexts):
            for m in () if c is None else c.memory:
                j = REMEMBERED.index(m.name)
                r[j, i], a[j, i], age[j, i] = m.distance, m.direction, m.age
        seen = ~np.isnan(r)
        r10 = np.rint(np.where(seen, r, 0.0) * 10.0)
        self.grid = bool(
            np.all(r10[seen] / 10.0 == r[seen])
            and np.all(r10 < _NOT_REMEMBERED)
            and np.all(np.rint(a) == a)
            and np.all(np.abs(a) <= 180)
        )
        self.mem_age = _compact(age)
        if self.grid:
            self.mem_r10 = np.where(seen, r10, _NOT_REMEMBERED).astype(np.uint16)
            self.mem_dir = a.astype(np.int16)
            self.mem_xy = np.zeros((0, 2, n))
        else:
            xy = np.zeros((k, 2, n))  # off the grid: the float64 positions, as the reference
            for j in range(k):
                for col in np.flatnonzero(seen[j]).tolist():
                    d, t = float(r[j, col]), math.radians(float(a[j, col]))
                    xy[j, 0, col], xy[j, 1, col] = d * math.cos(t), d * math.sin(t)
            self.mem_xy = xy
            self.mem_r10 = np.zeros((0, n), dtype=np.uint16)
            self.mem_dir = np.zeros((0, n), dtype=np.int16)

    def __len__(self) -> int:
        return self._n

    def tiled(self, size: int) -> FeatureTable:
        """The table of `size` cases: these cases, then copies of them in turn (the benchmark's
        case bases of repeated cases)."""
        if not len(self):
            raise ValueError("no cases to repeat")
        reps = -(-size // len(self))
        out = object.__new__(FeatureTable)
        out._n = size
        out._vocab = self._vocab
        out.body = tuple(np.tile(row, reps)[:size] for row in self.body)
        out.codes = np.tile(self.codes, reps)[:, :size]
        out.change = tuple(np.tile(row, reps)[:size] for row in self.change)
        out.grid = self.grid
        out.mem_age = np.tile(self.mem_age, reps)[:, :size]
        out.mem_r10 = np.tile(self.mem_r10, reps)[:, :size]
        out.mem_dir = np.tile(self.mem_dir, reps)[:, :size]
        out.mem_xy = np.tile(self.mem_xy, reps)[:, :, :size]
        return out

    @property
    def nbytes(self) -> int:
        """Memory the arrays hold."""
        arrays = [*self.body, self.codes, *self.change, self.mem_age, self.mem_r10,
                  self.mem_dir, self.mem_xy]  # fmt: skip
        return sum(x.nbytes for x in arrays)

    def _code(self, field: int, value: str | None, add: bool) -> float:
        if value is None:
            return _NONE
        vocab = self._vocab[field]
        code = vocab.get(value)
        if code is None:
            if not add:
                return _NEW
            code = vocab[value] = float(len(vocab))
        return code

    def terms(
        self, query: Scene, context: CaseContext | None, wanted: Sequence[bool] = (True,) * 5
    ) -> F64:
        """The five feature terms of the query against every case: (5, N); rows not `wanted`
        are 0."""
        q = feature_values(query, context)
        n = len(self)
        out = np.zeros((5, n))
        if wanted[0]:
            out[0] = self._body(q)
        if wanted[1]:
            out[1] = self.codes[1] != self._code(1, q.play_mode, False)
        if wanted[3]:
            out[3] = self.codes[2] != self._code(2, q.action, False)
        if wanted[2]:
            out[2] = self._change(q)
        if wanted[4]:
            out[4] = self._memory(q)
        return out

    def _body(self, q: _Values) -> F64:
        n = len(self)
        cost = np.zeros(n)
        count = np.zeros(n)
        for row, x, s in zip(self.body, (q.stamina, q.speed, q.head), BODY_SCALES, strict=True):
            g, k = self._gaps(row.astype(np.float64), x, s)
            cost += g
            count += k
        view = self._code(0, q.view, False)
        either = (self.codes[0] != _NONE) | (view != _NONE)
        cost += np.where(either & (self.codes[0] != view), 1.0, 0.0)
        count += either
        body: F64 = np.divide(cost, count, out=np.zeros(n), where=count > 0)
        return body

    def _change(self, q: _Values) -> F64:
        has = ~np.isnan(self.change[0])
        if q.change is None:
            seen: F64 = has.astype(np.float64)
            return seen
        dx = q.change[0] - self.change[0].astype(np.float64)
        dy = q.change[1] - self.change[1].astype(np.float64)
        d = np.sqrt(dx * dx + dy * dy)
        change: F64 = np.where(has, d / (1.0 + d), 1.0)
        return change

    def _remembered(self, j: int) -> tuple[npt.NDArray[np.bool_], F64, F64]:
        """Which cases remember object j, and where (egocentric x, y; 0 where they do not)."""
        if not self.grid:
            xy = self.mem_xy[j]
            return ~np.isnan(self.mem_age[j]), xy[0], xy[1]
        r10 = self.mem_r10[j]
        has = r10 != _NOT_REMEMBERED
        r = np.where(has, r10, 0).astype(np.float64) / 10.0
        slot = self.mem_dir[j].astype(np.int64) + 180
        return has, r * _COS[slot], r * _SIN[slot]

    def _memory(self, q: _Values) -> F64:
        n = len(self)
        cost = np.zeros(n)
        count = np.zeros(n)
        for j, mq in enumerate(q.memory):
            if mq is None:
                has = ~np.isnan(self.mem_age[j])
                cost += has
                count += has
                continue
            has, x, y = self._remembered(j)
            dx, dy = mq[0] - x, mq[1] - y
            d = np.sqrt(dx * dx + dy * dy)
            a = np.abs(mq[2] - self.mem_age[j].astype(np.float64))
            cost += np.where(has, (d / (1.0 + d) + a / (1.0 + a)) / 2.0, 1.0)
            count += 1.0
        memory: F64 = np.divide(cost, count, out=np.zeros(n), where=count > 0)
        return memory

    @staticmethod
    def _gaps(row: F64, x: float, scale: float) -> tuple[F64, F64]:
        known = ~np.isnan(row)
        if math.isnan(x):
            return known.astype(np.float64), known.astype(np.float64)
        g = np.abs(x - row) / scale
        return np.where(known, g / (1.0 + g), 1.0), np.ones(len(row))

    def distances(self, query: Scene, context: CaseContext | None, weights: F64) -> F64:
        """Σ_f w_f D_f of the query against every case, the features added in order (those of
        weight 0 skipped: adding 0 changes nothing): `weighted_terms`, in one compiled pass
        (`terms`' arithmetic case by case, without its temporaries)."""
        q = feature_values(query, context)
        nan = math.nan
        qnum = np.array(
            [q.stamina, q.speed, q.head, *(q.change if q.change is not None else (nan, nan))]
        )
        qcode = np.array(
            [self._code(0, q.view, False), self._code(1, q.play_mode, False),
             self._code(2, q.action, False)]
        )  # fmt: skip
        qmem = np.array([m if m is not None else (nan, nan, nan) for m in q.memory])
        out = np.zeros(len(self))
        _weighted_features(
            np.asarray(weights, dtype=np.float64), np.array(BODY_SCALES), qnum, qcode, qmem,
            q.change is not None, *self.body, self.codes, *self.change, self.mem_age,
            self.grid, self.mem_r10, self.mem_dir, self.mem_xy, _COS, _SIN, out,
        )  # fmt: skip
        return out

    def weighted_terms(self, query: Scene, context: CaseContext | None, weights: F64) -> F64:
        """`distances` the plain NumPy way, from `terms` (its oracle)."""
        terms = self.terms(query, context, [bool(w > 0) for w in weights])
        out = np.zeros(len(self))
        for f in range(len(weights)):
            if weights[f] > 0:
                out += weights[f] * terms[f]
        return out


def _body_gap_py(v: float, x: float, scale: float) -> tuple[float, float]:
    """One body value's (cost, count), as FeatureTable._gaps has them."""
    known = not math.isnan(v)
    if math.isnan(x):
        return (1.0, 1.0) if known else (0.0, 0.0)
    g = abs(x - v) / scale
    return (g / (1.0 + g) if known else 1.0), 1.0


_body_gap: Any = numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")(
    _body_gap_py
)


def _weighted_features_py(
    w: F64, scales: F64, qnum: F64, qcode: F64, qmem: F64, qchange: bool,
    stamina: npt.NDArray[np.floating], speed: npt.NDArray[np.floating],
    head: npt.NDArray[np.floating], codes: npt.NDArray[np.int32],
    ch0: npt.NDArray[np.floating], ch1: npt.NDArray[np.floating],
    age: npt.NDArray[np.floating], grid: bool, r10: npt.NDArray[np.uint16],
    mdir: npt.NDArray[np.int16], mxy: F64, cos: F64, sin: F64, out: F64,
) -> None:  # fmt: skip
    """out[i] = Σ_f w_f D_f(case i), FeatureTable.terms' arithmetic in its order, case by case."""
    n = out.shape[0]
    for i in range(n):
        acc = 0.0
        if w[0] > 0:
            cost = 0.0
            count = 0.0
            g, k = _body_gap(float(stamina[i]), qnum[0], scales[0])
            cost += g
            count += k
            g, k = _body_gap(float(speed[i]), qnum[1], scales[1])
            cost += g
            count += k
            g, k = _body_gap(float(head[i]), qnum[2], scales[2])
            cost += g
            count += k
            either = codes[0, i] != _NONE or qcode[0] != _NONE
            cost += 1.0 if either and codes[0, i] != qcode[0] else 0.0
            count += 1.0 if either else 0.0
            acc += w[0] * (cost / count if count > 0 else 0.0)
        if w[1] > 0:
            acc += w[1] * (1.0 if codes[1, i] != qcode[1] else 0.0)
        if w[2] > 0:
            c0 = float(ch0[i])
            has = not math.isnan(c0)
            if not qchange:
                term = 1.0 if has else 0.0
            else:
                dx = qnum[3] - c0
                dy = qnum[4] - float(ch1[i])
                d = math.sqrt(dx * dx + dy * dy)
                term = d / (1.0 + d) if has else 1.0
            acc += w[2] * term
        if w[3] > 0:
            acc += w[3] * (1.0 if codes[2, i] != qcode[2] else 0.0)
        if w[4] > 0:
            cost = 0.0
            count = 0.0
            for j in range(3):
                a_i = float(age[j, i])
                if math.isnan(qmem[j, 0]):
                    has = not math.isnan(a_i)
                    cost += 1.0 if has else 0.0
                    count += 1.0 if has else 0.0
                    continue
                if grid:
                    has = r10[j, i] != _NOT_REMEMBERED
                    rd = (float(r10[j, i]) if has else 0.0) / 10.0
                    slot = int(mdir[j, i]) + 180
                    x = rd * cos[slot]
                    y = rd * sin[slot]
                else:
                    has = not math.isnan(a_i)
                    x = mxy[j, 0, i]
                    y = mxy[j, 1, i]
                dx = qmem[j, 0] - x
                dy = qmem[j, 1] - y
                d = math.sqrt(dx * dx + dy * dy)
                a = abs(qmem[j, 2] - a_i)
                cost += (d / (1.0 + d) + a / (1.0 + a)) / 2.0 if has else 1.0
                count += 1.0
            acc += w[4] * (cost / count if count > 0 else 0.0)
        out[i] = acc


def context_distance(
    query: Scene,
    query_context: CaseContext | None,
    case: Scene,
    case_context: CaseContext | None,
    weights: F64,
) -> float:
    """The reference Σ_f w_f D_f, the features of weight 0 left out."""
    terms = feature_distances(query, query_context, case, case_context)
    out = 0.0
    for f in range(len(weights)):
        if weights[f] > 0:
            out += float(weights[f]) * float(terms[f])
    return out


_weighted_features: Any = numba.njit(cache=True, nogil=True, error_model="numpy")(
    _weighted_features_py
)
