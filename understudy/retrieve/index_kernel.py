"""The compiled scan of the case-base index (Numba): one fused pass over the compact layout.

Everything here works on the arrays that `understudy.retrieve.index.CaseIndex` lays out; read that
module first. Each function is plain loops over plain arrays, so with `NUMBA_DISABLE_JIT=1` the same
code runs as ordinary Python (slowly), which is how the kernel is checked without the compiler.

Arithmetic is float64 throughout, on coordinates decoded bit-for-bit as the reference computes
them, so a per-type term differs from `understudy.retrieve.similarity.type_distances` only by the
order of its float additions.

Pruning is exact with respect to the kernel's own arithmetic: a case's distance is accumulated
type by type in a fixed order, every weighted term is >= 0 and float addition of a non-negative
number never decreases a sum, so each partial sum is a lower bound of the final float value.
The bounds that come before the terms (the ball's and the players', see `player_tables`) are
mathematical lower bounds shrunk by `BOUND_SLACK`, far more than float rounding can move either
side, so each is at most the float term the kernel computes; summed in the same order, by the
same monotonicity, they stay a lower bound of the float distance. A group's bound (`GROUP`) is
the same arithmetic on a summary of its cases (the box around their balls, the extremes of their
players' ranges, the box around each goal and line slot's positions), every step monotone, so
it is at most each of its cases' bounds (the goals' and lines' part is added out of order, under
`GROUP_SUM_SLACK`). A case is
dropped as soon as its partial sum plus the bounds still to come, with its index, ranks at or
after the current k-th best (distance, index) pair (a group, once its bound exceeds the k-th
best distance); the k-NN therefore equals a full scan of `weighted_distances`, bit for bit.
Under the capped pair cost (a form code or'd with `CAPPED`) each pair bound is also capped, by
a lower bound of the mean unmatched cost (`_pair_cost` rises with each of its arguments), so it
stays a lower bound; with `BALL_UNCAPPED` too the ball's terms and bounds are the plain ones
(`_type_form`). With `BALL_SENSOR` the ball's term weighs its gap at the server's resolution
(`_sensor_gap`), never less than the x, y distance its bounds are lower bounds of, so they
stand. A presence-restricted scan (`SAME_PRESENCE`, `OTHER_PRESENCE`) admits only its cases
into the running; the bounds are those of the unrestricted scan.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba
import numpy as np

from understudy.retrieve.similarity import TIE

__all__ = [
    "ABSENT",
    "ANY_PRESENCE",
    "BALL_SENSOR",
    "BALL_UNCAPPED",
    "BLOCK",
    "CAPPED",
    "GROUP",
    "OTHER_PRESENCE",
    "SAME_PRESENCE",
    "group_bounds",
    "group_summaries",
    "lower_bounds",
    "player_tables",
    "scan",
]

_F = TypeVar("_F", bound=Callable[..., Any])


def _jit(f: _F) -> _F:
    return cast(_F, numba.njit(cache=True, nogil=True, error_model="numpy")(f))


def _inline(f: _F) -> _F:
    # Inlined at Numba's level: a call per object with a dozen array arguments would cost more
    # than the arithmetic (array arguments are reference counted per call).
    return cast(_F, numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")(f))


SUMMED, BOUNDED, MATCHED = 0, 1, 2  # the kernel's codes for similarity.Form
FORM_BITS = 3  # a form code is one of those, or'd with CAPPED
CAPPED = 4  # similarity.PairCost.CAPPED: a pair costs at most the mean of its unmatched costs
BALL_UNCAPPED = 8  # with CAPPED: ... except the ball's (PairCost.UNRANKED, Similarity.capped)
BALL_SENSOR = 16  # the ball's gap weighed at the server's resolution (PairCost.SENSOR)
# similarity.RANGE_STEP, DIRECTION_STEP, DISTANCE_STEP: the server's steps (`_sensor_gap`)
_RANGE_STEP = math.exp(0.1) - 1.0
_DIRECTION_STEP = math.pi / 180.0
_DISTANCE_STEP = 0.1
ABSENT = np.uint32(0xFFFFFFFF)  # an empty slot of the dense (ball, goal, line) block
# the dense block's slots by type: ball 0, goals 1-2, lines 3-6 (index = ObjectType)
DENSE_LO = np.array([0, 1, -1, 3], dtype=np.int64)
DENSE_HI = np.array([1, 3, -1, 7], dtype=np.int64)


@_inline
def _decode(
    code: int,
    grid: bool,
    rt: np.ndarray,
    ct: np.ndarray,
    st: np.ndarray,
    ut: np.ndarray,
) -> tuple[float, float, float]:
    """x, y and unmatched cost of one stored object.

    On the grid the code packs (decimetres, direction + 180) and the tables hold r10 / 10,
    cos, sin and the unmatched cost by r10; off the grid the code indexes per-position tables.
    """
    if grid:
        r10 = code & 0xFFFF
        a = code >> 16
        r = rt[r10]
        return r * ct[a], r * st[a], ut[r10]
    return ct[code], st[code], ut[code]


@_inline
def _pair_cost(d: float, form: int, ua: float, ub: float) -> float:
    """A pair's cost at distance d, its objects' unmatched costs ua and ub (with lower bounds
    of them, a lower bound of the cost: it rises with d, ua and ub)."""
    c = d if (form & FORM_BITS) == SUMMED else d / (1.0 + d)
    if form & CAPPED:
        return min(c, (ua + ub) / 2.0)
    return c


@_inline
def _sensor_gap(d: float, ra: float, rb: float) -> float:
    """similarity.sensor_gap: d with its part across the line of sight weighed by the ratio of
    the server's range step to its direction step at the pair's mean range. Never less than d
    (the ratio is at least 1), so the ball's bounds, lower bounds of d, bound it too."""
    dr = abs(ra - rb)
    lateral2 = max(0.0, d * d - dr * dr)
    r = (ra + rb) / 2.0
    scale = max(_DISTANCE_STEP, _RANGE_STEP * r) / max(_DISTANCE_STEP, _DIRECTION_STEP * r)
    return math.sqrt(dr * dr + lateral2 * scale * scale)


@_inline
def _type_form(form: int, t: int) -> int:
    """The form code of type t's terms (index = ObjectType): the ball's drops the cap under
    BALL_UNCAPPED."""
    if t == 0 and (form & BALL_UNCAPPED) != 0:
        return form & ~(CAPPED | BALL_UNCAPPED)
    return form


@_inline
def _unmatched_weight(form: int) -> float:
    # MATCHED leaves unmatched objects out of the mean (they still steer optimal matching);
    # a factor of 1.0 keeps the other forms' sums bit for bit
    return 0.0 if (form & FORM_BITS) == MATCHED else 1.0


@_inline
def _finish(cost: float, count: float, pairs: float, form: int) -> float:
    """A type's term from its summed cost, its object count (pairs + unmatched) and its pairs."""
    if (form & FORM_BITS) == SUMMED:
        return cost
    if (form & FORM_BITS) == BOUNDED:
        if count > 0:
            return cost / count
        return 0.0
    if pairs > 0:
        return cost / pairs
    return 1.0 if count > 0 else 0.0


@_inline
def _greedy_term(
    cur: int,
    n: int,
    codes: np.ndarray,
    qp: np.ndarray,
    p: int,
    m: int,
    qtail: np.ndarray,
    form: int,
    grid: bool,
    rt: np.ndarray,
    ct: np.ndarray,
    st: np.ndarray,
    ut: np.ndarray,
    scratch: np.ndarray,
    free: np.ndarray,
) -> float:
    # query players in (r, message order), each taking the nearest free case player; ties go
    # to the case player stored first, i.e. nearer the viewer, then message order (the reference)
    for j in range(n):
        x, y, u = _decode(codes[cur + j], grid, rt, ct, st, ut)
        scratch[j, 0] = x
        scratch[j, 1] = y
        scratch[j, 2] = u
        free[j] = True
    npair = min(m, n)
    pairs = 0.0
    for a in range(npair):
        qx = qp[p, a, 0]
        qy = qp[p, a, 1]
        best = np.inf
        for j in range(n):
            if free[j]:
                dx = scratch[j, 0] - qx
                dy = scratch[j, 1] - qy
                d2 = dx * dx + dy * dy
                scratch[j, 3] = d2
                best = min(best, d2)
        # the first free player (in stored order) within TIE of the nearest, as the reference
        near = math.sqrt(best) + TIE
        near2 = near * near
        bj = 0
        for j in range(n):
            if free[j] and scratch[j, 3] <= near2:
                bj = j
                break
        free[bj] = False
        pairs += _pair_cost(math.sqrt(scratch[bj, 3]), form, qp[p, a, 2], scratch[bj, 2])
    case_left = 0.0
    for j in range(n):
        if free[j]:
            case_left += scratch[j, 2]
    um = _unmatched_weight(form)
    cost = pairs + um * (case_left + qtail[p, npair])
    return _finish(cost, float(max(m, n)), float(npair), form)


@_jit
def _assignment(cost: np.ndarray, nr: int, nc: int, work: np.ndarray, iwork: np.ndarray) -> None:
    """Minimum-cost assignment of nr rows to nc >= nr columns (shortest augmenting paths with
    potentials). `cost` is 1-based, (nr+1, nc+1); on return iwork[0, j] is the row (1-based, 0 for
    none) given column j."""
    u = work[0]
    v = work[1]
    minv = work[2]
    p = iwork[0]
    way = iwork[1]
    used = iwork[2]
    for j in range(nc + 1):
        u[j] = 0.0
        v[j] = 0.0
        p[j] = 0
        way[j] = 0
    for i in range(nr + 1):
        u[i] = 0.0
    for i in range(1, nr + 1):
        p[0] = i
        j0 = 0
        for j in range(nc + 1):
            minv[j] = np.inf
            used[j] = 0
        while True:
            used[j0] = 1
            i0 = p[j0]
            delta = np.inf
            j1 = 0
            for j in range(1, nc + 1):
                if used[j] == 0:
                    cur = cost[i0, j] - u[i0] - v[j]
                    if cur < minv[j]:
                        minv[j] = cur
                        way[j] = j0
                    if minv[j] < delta:
                        delta = minv[j]
                        j1 = j
            for j in range(nc + 1):
                if used[j] == 1:
                    u[p[j]] += delta
                    v[j] -= delta
                else:
                    minv[j] -= delta
            j0 = j1
            if p[j0] == 0:
                break
        while True:
            j1 = way[j0]
            p[j0] = p[j1]
            j0 = j1
            if j0 == 0:
                break


@_jit
def _optimal_term(
    cur: int,
    n: int,
    codes: np.ndarray,
    qp: np.ndarray,
    p: int,
    m: int,
    qtail: np.ndarray,
    form: int,
    grid: bool,
    rt: np.ndarray,
    ct: np.ndarray,
    st: np.ndarray,
    ut: np.ndarray,
    scratch: np.ndarray,
    free: np.ndarray,
    cmat: np.ndarray,
    work: np.ndarray,
    iwork: np.ndarray,
) -> float:
    # Leaving i and j unmatched costs qu_i + cu_j; pairing them costs pc(d_ij). So the padded
    # assignment of the reference is: the constant Σqu + Σcu plus the best partial matching under
    # c'_ij = pc(d_ij) - qu_i - cu_j, which is a full assignment of the smaller side under
    # min(c', 0) (a pair with c' >= 0 stands for "both unmatched").
    for j in range(n):
        x, y, u = _decode(codes[cur + j], grid, rt, ct, st, ut)
        scratch[j, 0] = x
        scratch[j, 1] = y
        scratch[j, 2] = u
        free[j] = True
    if m == 0 or n == 0:
        case_left = 0.0
        for j in range(n):
            case_left += scratch[j, 2]
        cost = _unmatched_weight(form) * (case_left + qtail[p, 0])
        return _finish(cost, float(m + n), 0.0, form)
    flip = m > n  # rows are the smaller side
    nr = n if flip else m
    nc = m if flip else n
    for a in range(m):
        for j in range(n):
            dx = scratch[j, 0] - qp[p, a, 0]
            dy = scratch[j, 1] - qp[p, a, 1]
            c = _pair_cost(math.sqrt(dx * dx + dy * dy), form, qp[p, a, 2], scratch[j, 2])
            c = c - qp[p, a, 2] - scratch[j, 2]
            c = min(c, 0.0)
            if flip:
                cmat[j + 1, a + 1] = c
            else:
                cmat[a + 1, j + 1] = c
    _assignment(cmat, nr, nc, work, iwork)
    pairs = 0.0
    npairs = 0
    q_matched = 0.0
    for col in range(1, nc + 1):
        row = iwork[0, col]
        if row == 0 or cmat[row, col] >= 0.0:
            continue
        a = col - 1 if flip else row - 1
        j = row - 1 if flip else col - 1
        dx = scratch[j, 0] - qp[p, a, 0]
        dy = scratch[j, 1] - qp[p, a, 1]
        pairs += _pair_cost(math.sqrt(dx * dx + dy * dy), form, qp[p, a, 2], scratch[j, 2])
        q_matched += qp[p, a, 2]
        free[j] = False
        npairs += 1
    case_left = 0.0
    for j in range(n):
        if free[j]:
            case_left += scratch[j, 2]
    q_left = max(qtail[p, 0] - q_matched, 0.0)
    cost = pairs + _unmatched_weight(form) * (case_left + q_left)
    return _finish(cost, float(m + n - npairs), float(npairs), form)


@_inline
def _ahead(b: float, i: int, thr: float, thr_i: int) -> int:
    """1 if (b, i) ranks before the k-th best (thr, thr_i), else 0 (as a number: the loops
    that keep cases add it, with no branch to mispredict)."""
    return int((b < thr) | ((b == thr) & (i < thr_i)))


ANY_PRESENCE, SAME_PRESENCE, OTHER_PRESENCE = 0, 1, 2  # which cases a k-NN scan admits


@_inline
def _admits(code: int, accept: int, sense: int) -> int:
    """1 if a case of presence code `code` takes part in a scan under `sense`, `accept` the
    codes that agree with the query (bit c for code c)."""
    if sense == SAME_PRESENCE:
        return (accept >> code) & 1
    if sense == OTHER_PRESENCE:
        return 1 - ((accept >> code) & 1)
    return 1


@_inline
def _group_admits(bits: int, accept: int, sense: int) -> bool:
    """Whether a group whose cases' presence codes are the bits `bits` holds a case `_admits`."""
    if sense == SAME_PRESENCE:
        return bits & accept != 0
    if sense == OTHER_PRESENCE:
        return bits & ~accept & 0xFF != 0
    return True


BLOCK = 64  # cases per block: the block's buffers stay in L1/L2
# rows of the per-batch case buffer `cb`; _LB + t: the weighted lower bound of type t (0 for the
# types without one), which stands in for the term until the term is known
_X, _Y, _U, _P, _COST, _CNT, _NPAIR, _TERM, _D, _LB = range(10)
CASE_ROWS = _LB + 7

# The player bound. A case's players of one type lie between two ranges from the viewer, stored
# per case in bins of 1/BINS_PER_M metres: `lo` (rmin rounded down) and `hi` (rmax rounded up,
# LAST_BIN standing for "farther than any bin"). By the triangle inequality a pair (a, b) is at
# least |r_a - r_b| >= gap(r_a, [lo, hi]) apart, and a case player left unmatched costs at least
# the unmatched cost at hi. Greedy matching pairs exactly the query's min(m, n) nearest players
# and leaves the rest of the query (cost qtail) unmatched, so a lower bound of the term is
#   (Σ_{a<k} pc(max(0, lo - r_a)) + Σ_{a<k} pc(max(0, r_a - hi)) + qtail[k] + (n - k) u(hi)) / count
# with k = min(m, n). Its two halves depend on (n, lo) and on (n, hi) alone, so per query they are
# two small tables and a case's bound is two look-ups per type.
BINS_PER_M = 2.0
N_BINS = 256
LAST_BIN = N_BINS - 1
BOUND_SLACK = 1e-9  # bounds are shrunk by this (relative and absolute): float rounding
# rows of the per-block object buffer `ob` (flags of the block's live cases)
_OX, _OY, _OU, _QX, _QY, _QU, _QP, _OC, _OM, _ON = range(10)
OBJECT_ROWS = 10
BATCH = 2 * BLOCK  # the cases a block's bounds leave wait in a batch of up to this many
OBJECTS_PER_BATCH = BATCH * 53


@_jit
def player_tables(
    qpl: np.ndarray,
    qm: np.ndarray,
    qtail: np.ndarray,
    form: int,
    ubase: float,
    falloff: float,
    nmax: int,
) -> np.ndarray:
    """tables[0, p, n * N_BINS + lo] + tables[1, p, n * N_BINS + hi] <= the type-(4 + p) greedy
    term of any case holding n players of that type, all within [lo, hi] (bins; BINS_PER_M)."""
    out = np.zeros((2, 3, (nmax + 1) * N_BINS))
    edge = np.empty(N_BINS)
    uhi = np.empty(N_BINS)
    for b in range(N_BINS):
        edge[b] = b / BINS_PER_M
        uhi[b] = ubase / (1.0 + edge[b] / falloff) if falloff > 0 else ubase
    uhi[LAST_BIN] = 0.0 if falloff > 0 else ubase
    um = _unmatched_weight(form)
    mq = qpl.shape[1]
    # low[k, b], high[k, b]: the pair halves of the query's k nearest players at bin b
    low = np.zeros((mq + 1, N_BINS))
    high = np.zeros((mq + 1, N_BINS))
    for p in range(3):
        m = qm[p]
        for a in range(m):
            r = math.sqrt(qpl[p, a, 0] ** 2 + qpl[p, a, 1] ** 2)
            qu = qpl[p, a, 2]
            for b in range(N_BINS):
                # a case player beyond lo may be at any range (unmatched cost >= 0); one within
                # hi costs at least uhi[hi] unmatched: the capped cost's lower bounds
                low[a + 1, b] = low[a, b] + _pair_cost(max(0.0, edge[b] - r), form, qu, 0.0)
                high[a + 1, b] = high[a, b] + (
                    _pair_cost(max(0.0, r - edge[b]), form, qu, uhi[b]) if b < LAST_BIN else 0.0
                )
        for n in range(nmax + 1):
            k = min(m, n)
            count = max(m, n)
            if count == 0:
                continue
            if (form & FORM_BITS) == SUMMED:
                scale = 1.0
            elif (form & FORM_BITS) == BOUNDED:
                scale = 1.0 / count
            else:
                scale = 1.0 / k if k > 0 else 0.0
            for b in range(N_BINS):
                lo_v = low[k, b] * scale
                hi_v = (high[k, b] + um * (qtail[p, k] + (n - k) * uhi[b])) * scale
                if (form & FORM_BITS) == MATCHED and k == 0:
                    hi_v = 1.0  # no pair at all, but an object on one side
                out[0, p, n * N_BINS + b] = max(0.0, lo_v - BOUND_SLACK * (1.0 + lo_v))
                out[1, p, n * N_BINS + b] = max(0.0, hi_v - BOUND_SLACK * (1.0 + hi_v))
    return out


BALL_SLACK = 1e-6  # relative: the float32 ball positions of the bound are this close


@_inline
def _ball_bounds(
    cball: np.ndarray,
    g: int,
    m: int,
    ball_q: np.ndarray,
    form: int,
    wt: float,
    out: np.ndarray,
    off: int,
) -> None:
    """out[off + j] = wt * (<= the ball term of the j-th case of group g, j < m), from its
    ball's float32 position (`cball`; NaN: unseen). ball_q: [x, y, unmatched cost, distance]
    of the query's ball, [4] 1 if it sees one (else 0 and those unused), [5] and [6] the
    unmatched cost at 0 and the falloff.

    Branch-free loops, one per case of the query and the form, so that they vectorise."""
    form = _type_form(form, 0)
    qx, qy, qu, qr, has, ubase, falloff = (
        ball_q[0],
        ball_q[1],
        ball_q[2],
        ball_q[3],
        ball_q[4],
        ball_q[5],
        ball_q[6],
    )
    xs = cball[g, 0]
    ys = cball[g, 1]
    if has > 0.0:
        absent = qu if (form & FORM_BITS) != MATCHED else 1.0  # the case does not see it
        absent = wt * max(0.0, absent - BOUND_SLACK * (1.0 + absent))
        capped = (form & CAPPED) != 0
        for j in range(m):
            x = np.float64(xs[j])
            y = np.float64(ys[j])
            dx = x - qx
            dy = y - qy
            dist = math.sqrt(dx * dx + dy * dy)
            # float32 storage moves a point by < 1e-7 of its range, itself < dist + the query's
            gap = max(0.0, dist - BALL_SLACK * (1.0 + dist + qr))
            ub = 0.0
            if capped:  # the case ball's unmatched cost at a range no nearer: no more than it
                r = math.sqrt(x * x + y * y) * (1.0 + BALL_SLACK)
                ub = ubase / (1.0 + r / falloff) if falloff > 0.0 else ubase
            v = _pair_cost(gap, form, qu, ub)
            v = wt * max(0.0, v - BOUND_SLACK * (1.0 + v))
            out[off + j] = absent if x != x else v
    elif (form & FORM_BITS) == MATCHED or falloff == 0.0:
        present = (
            1.0 if (form & FORM_BITS) == MATCHED else ubase
        )  # the case sees it, the query does not
        present = wt * max(0.0, present - BOUND_SLACK * (1.0 + present))
        for j in range(m):
            x = np.float64(xs[j])
            out[off + j] = 0.0 if x != x else present
    else:
        for j in range(m):
            x = np.float64(xs[j])
            y = np.float64(ys[j])
            r = math.sqrt(x * x + y * y) * (1.0 + BALL_SLACK)
            v = ubase / (1.0 + r / falloff)
            v = wt * max(0.0, v - BOUND_SLACK * (1.0 + v))
            out[off + j] = 0.0 if x != x else v


GROUP = 16  # cases per group (BLOCK is a multiple): the unit of the bounds' layout
# What the bounds read of each case lies with the rest of its group (a group's cases are
# bounded together, and most groups are skipped whole, so this is what keeps the reads of the
# groups left to bound down to a cache line or two): `cball` (groups, 2, GROUP) float32, the
# ball's x and y (NaN: unseen); `cpl` (groups, 6, GROUP) uint16, per player type p, rows 2p and
# 2p + 1: the count times N_BINS plus the near bin, and the same with the far bin (see
# `CaseIndex._player_ranges`). A group's summary comes first:
# rows of the per-group ball summary `gball` (float32, one column a group): the bounding box of
# the group's balls (0 where none), the largest ball range (rounded up), how many of the group's
# cases see a ball and how many do not
_GX0, _GX1, _GY0, _GY1, _GR, _GN, _GA = range(7)
GBALL_ROWS = 7
# the per-group player summary `gpl` (uint8), four rows per type: the fewest and most players,
# the lowest near bin and the highest far bin of the cases that hold any
GPL_ROWS = 12
GROUP_SPAN = 4  # counts a group's player bound tries; a wider range of counts bounds by 0


@_inline
def _down32(v: float) -> np.float32:
    f = np.float32(v)
    return np.nextafter(f, np.float32(-np.inf)) if np.float64(f) > v else f


@_inline
def _up32(v: float) -> np.float32:
    f = np.float32(v)
    return np.nextafter(f, np.float32(np.inf)) if np.float64(f) < v else f


@_inline
def _box(xs: np.ndarray, ys: np.ndarray, m: int) -> tuple[float, float, float, float, float, int]:
    """The box (x0, x1, y0, y1) around the points (xs[j], ys[j]), j < m, that are not NaN,
    their largest range and how many they are (an empty box is inf, -inf, inf, -inf)."""
    x0 = np.inf
    x1 = -np.inf
    y0 = np.inf
    y1 = -np.inf
    r1 = 0.0
    seen = 0
    for c in range(m):
        x = np.float64(xs[c])
        y = np.float64(ys[c])
        if x != x:
            continue
        seen += 1
        x0 = min(x0, x)
        x1 = max(x1, x)
        y0 = min(y0, y)
        y1 = max(y1, y)
        r1 = max(r1, math.sqrt(x * x + y * y))
    return x0, x1, y0, y1, r1, seen


@_jit
def group_summaries(cball: np.ndarray, cpl: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Per group of the n cases, what the group bound reads (`_GX0`.., `GPL_ROWS`)."""
    ng = cball.shape[0]
    gball = np.zeros((GBALL_ROWS, ng), dtype=np.float32)
    gpl = np.zeros((GPL_ROWS, ng), dtype=np.uint8)
    for g in range(ng):
        cases = range(min(GROUP, n - g * GROUP))
        x0, x1, y0, y1, r1, nball = _box(cball[g, 0], cball[g, 1], len(cases))
        if nball > 0:  # float32 positions: the box is exact
            gball[_GX0, g] = x0
            gball[_GX1, g] = x1
            gball[_GY0, g] = y0
            gball[_GY1, g] = y1
        gball[_GR, g] = _up32(r1)  # a larger range only lowers the bound
        gball[_GN, g] = nball
        gball[_GA, g] = len(cases) - nball
        for p in range(3):
            nmin = 255
            nmax = 0
            lo = LAST_BIN
            hi = 0
            for c in cases:
                cnt = cpl[g, 2 * p, c] // N_BINS
                nmin = min(nmin, cnt)
                nmax = max(nmax, cnt)
                if cnt > 0:
                    lo = min(lo, cpl[g, 2 * p, c] % N_BINS)
                    hi = max(hi, cpl[g, 2 * p + 1, c] % N_BINS)
            gpl[4 * p, g] = nmin
            gpl[4 * p + 1, g] = nmax
            gpl[4 * p + 2, g] = lo
            gpl[4 * p + 3, g] = hi
    return gball, gpl


# the per-group summary of the goals' and lines' dense slots `gdense` (float32, one row a
# group: it is read only for the groups the other group bounds leave, so a group's summary is
# one contiguous 144 bytes), DENSE_ROWS columns per slot 1-6 (column block s - 1): the box
# around the group's positions in that slot (rounded outward to float32; 0 where none), the
# largest range (rounded up) and how many of the group's cases see it
_DX0, _DX1, _DY0, _DY1, _DR, _DN = range(6)
DENSE_ROWS = 6
GDENSE_ROWS = 6 * DENSE_ROWS
# The goals' and lines' group bound is added after the others, not before them as the cases'
# terms are. Every part is >= 0, so each float sum is within a relative (1 +- 7u) of the real
# sum of its parts (u = 2^-53, at most 7 additions) and the group's parts are each at most the
# case's: shrinking the group's sum by this relative amount (far more than 14u) keeps it at
# most the case's float distance, whatever the order.
GROUP_SUM_SLACK = 1e-12


@_jit
def dense_summaries(
    dense: np.ndarray,
    n: int,
    grid: bool,
    rt: np.ndarray,
    ct: np.ndarray,
    st: np.ndarray,
    ut: np.ndarray,
) -> np.ndarray:
    """Per group of the n cases, what the goal and line group bound reads (`_DX0`..)."""
    ng = (n + GROUP - 1) // GROUP
    out = np.zeros((ng, GDENSE_ROWS), dtype=np.float32)
    xy = np.empty((2, GROUP))
    for g in range(ng):
        m = min(GROUP, n - g * GROUP)
        for s in range(1, 7):
            for j in range(m):
                code = dense[g * GROUP + j, s]
                if code == ABSENT:
                    xy[0, j] = np.nan
                else:
                    xy[0, j], xy[1, j], _u = _decode(code, grid, rt, ct, st, ut)
            x0, x1, y0, y1, r1, seen = _box(xy[0], xy[1], m)
            row = DENSE_ROWS * (s - 1)
            if seen > 0:
                out[g, row + _DX0] = _down32(x0)
                out[g, row + _DX1] = _up32(x1)
                out[g, row + _DY0] = _down32(y0)
                out[g, row + _DY1] = _up32(y1)
            out[g, row + _DR] = _up32(r1)
            out[g, row + _DN] = seen
    return out


@_inline
def _group_dense_bound(
    gdense: np.ndarray,
    g: int,
    size: int,
    t: int,
    qd: np.ndarray,
    q_extra: np.ndarray,
    form: int,
    ubase: float,
    falloff: float,
    spare: np.ndarray,
) -> float:
    """<= the type-t term (goal or line) of every case of group g (`size` cases), from its
    summary: per slot the query sees, the nearer of its box's nearest point and leaving it
    unmatched (where some case lacks it); per slot only cases see, the unmatched cost at the
    largest range, certain where every case sees it and optional where some do. Each step is
    the term's own arithmetic on a nearer position or a farther range, so it can only be lower;
    the bounded form's mean takes the optional objects that lower it (`spare`: 4 scratch)."""
    um = _unmatched_weight(form)
    cost = um * q_extra[t, 0]
    cnt = q_extra[t, 1]
    pmin = np.inf  # the matched form: the cheapest pair any case can make
    sure_pair = False  # ... and whether every case makes one
    nspare = 0
    for s in range(DENSE_LO[t], DENSE_HI[t]):
        row = DENSE_ROWS * (s - 1)
        seen = np.float64(gdense[g, row + _DN])
        if qd[s, 3] > 0.0:
            c = np.inf
            if seen > 0.0:
                qx = qd[s, 0]
                qy = qd[s, 1]
                dx = max(
                    0.0,
                    max(
                        np.float64(gdense[g, row + _DX0]) - qx,
                        qx - np.float64(gdense[g, row + _DX1]),
                    ),
                )
                dy = max(
                    0.0,
                    max(
                        np.float64(gdense[g, row + _DY0]) - qy,
                        qy - np.float64(gdense[g, row + _DY1]),
                    ),
                )
                r = np.float64(gdense[g, row + _DR])
                uc = ubase / (1.0 + r / falloff) if falloff > 0.0 else ubase
                c = _pair_cost(math.sqrt(dx * dx + dy * dy), form, qd[s, 2], uc)
                pmin = min(pmin, c)
                sure_pair = sure_pair or bool(seen >= size)
            if seen < size:
                c = min(c, um * qd[s, 2])
            cost += c
            cnt += 1.0
        elif seen > 0.0:
            r = np.float64(gdense[g, row + _DR])
            u = um * (ubase / (1.0 + r / falloff) if falloff > 0.0 else ubase)
            if seen >= size:
                cost += u
                cnt += 1.0
            else:
                spare[nspare] = u
                nspare += 1
    v: float = 0.0
    if (form & FORM_BITS) == SUMMED:
        v = cost
    elif (form & FORM_BITS) == MATCHED:
        v = pmin if sure_pair else 0.0
    elif cnt == 0.0:
        v = 0.0
    else:
        v = cost / cnt
        for _ in range(nspare):  # the cheapest optional objects, while they lower the mean
            best = 0
            for i in range(1, nspare):
                if spare[i] < spare[best]:
                    best = i
            if spare[best] >= v:
                break
            cost += spare[best]
            cnt += 1.0
            v = cost / cnt
            spare[best] = np.inf
    return float(max(0.0, v - BOUND_SLACK * (1.0 + v)))


@_inline
def _group_ball_pass(
    gball: np.ndarray, ball_q: np.ndarray, form: int, wt: float, out: np.ndarray
) -> None:
    """out[g] = wt * (<= the ball term of every case of group g), from its summary: the
    arithmetic of `_ball_bounds` at the box's nearest point (or the farthest range), each step
    monotone, so at most each case's bound. Branch-free loops (they vectorise), as there."""
    form = _type_form(form, 0)
    qx, qy, qu, qr, has, ubase, falloff = (
        ball_q[0],
        ball_q[1],
        ball_q[2],
        ball_q[3],
        ball_q[4],
        ball_q[5],
        ball_q[6],
    )
    x0 = gball[_GX0]
    x1 = gball[_GX1]
    y0 = gball[_GY0]
    y1 = gball[_GY1]
    nball = gball[_GN]
    nabs = gball[_GA]
    ng = out.shape[0]
    if has > 0.0:
        absent = qu if (form & FORM_BITS) != MATCHED else 1.0  # a case that does not see it
        absent = wt * max(0.0, absent - BOUND_SLACK * (1.0 + absent))
        capped = (form & CAPPED) != 0
        r1 = gball[_GR]
        for g in range(ng):
            dx = max(0.0, max(np.float64(x0[g]) - qx, qx - np.float64(x1[g])))
            dy = max(0.0, max(np.float64(y0[g]) - qy, qy - np.float64(y1[g])))
            dist = math.sqrt(dx * dx + dy * dy)
            gap = max(0.0, dist - BALL_SLACK * (1.0 + dist + qr))
            ub = 0.0
            if capped:  # at the group's largest ball range: the least unmatched cost
                r = np.float64(r1[g]) * (1.0 + BALL_SLACK)
                ub = ubase / (1.0 + r / falloff) if falloff > 0.0 else ubase
            v = _pair_cost(gap, form, qu, ub)
            v = wt * max(0.0, v - BOUND_SLACK * (1.0 + v))
            v = absent if nball[g] == 0.0 else v
            out[g] = min(v, absent) if nabs[g] > 0.0 else v
    elif (form & FORM_BITS) == MATCHED or falloff == 0.0:
        present = 1.0 if (form & FORM_BITS) == MATCHED else ubase  # every case of the group sees it
        present = wt * max(0.0, present - BOUND_SLACK * (1.0 + present))
        for g in range(ng):
            out[g] = 0.0 if nabs[g] > 0.0 else present
    else:
        r1 = gball[_GR]
        for g in range(ng):
            r = np.float64(r1[g]) * (1.0 + BALL_SLACK)
            v = ubase / (1.0 + r / falloff)
            v = wt * max(0.0, v - BOUND_SLACK * (1.0 + v))
            out[g] = 0.0 if nabs[g] > 0.0 else v


@_inline
def _group_player_pass(
    gpl: np.ndarray, p: int, ptab: np.ndarray, wt: float, out: np.ndarray
) -> None:
    """out[g] += wt * (<= the type-(4 + p) bound of every case of group g): the tables rise
    with the near bin and fall with the far one, so the group's extreme bins, at each count in
    its range, bound every case's look-ups (a range wider than GROUP_SPAN: 0)."""
    t0 = ptab[0, p]
    t1 = ptab[1, p]
    nmin = gpl[4 * p]
    nmax = gpl[4 * p + 1]
    lo_bin = gpl[4 * p + 2]
    hi_bin = gpl[4 * p + 3]
    for g in range(out.shape[0]):
        a = np.int64(nmin[g])
        b = np.int64(nmax[g])
        lo = np.int64(lo_bin[g])
        hi = np.int64(hi_bin[g])
        best = t0[a * N_BINS + lo] + t1[a * N_BINS + hi]
        for i in range(1, GROUP_SPAN):
            c = min(a + i, b)
            best = min(best, t0[c * N_BINS + lo] + t1[c * N_BINS + hi])
        out[g] += wt * (best if b - a < GROUP_SPAN else 0.0)


@_jit
def group_bounds(
    gball: np.ndarray,
    gpl: np.ndarray,
    gdense: np.ndarray,
    n: int,
    ptab: np.ndarray,
    ball_q: np.ndarray,
    qd: np.ndarray,
    q_extra: np.ndarray,
    ufun: np.ndarray,
    form: int,
    out: np.ndarray,
) -> None:
    """out[0, g] = the group ball bound (with ball_q), out[1 | 3, g] = the goal and line group
    bounds (ufun: the unmatched cost at 0 and the falloff), out[4 + p, g] = the group player
    bounds (with ptab), for each group of the n cases."""
    if ball_q.shape[0] > 0:
        _group_ball_pass(gball, ball_q, form, 1.0, out[0])
    spare = np.empty(4)
    for g in range(out.shape[1]):
        size = min(GROUP, n - g * GROUP)
        for t in (1, 3):
            out[t, g] = _group_dense_bound(
                gdense, g, size, t, qd, q_extra, form, ufun[0], ufun[1], spare
            )
    if ptab.shape[0] > 0:
        for p in range(3):
            _group_player_pass(gpl, p, ptab, 1.0, out[4 + p])


@_jit
def lower_bounds(
    cball: np.ndarray,
    cpl: np.ndarray,
    ptab: np.ndarray,
    ball_q: np.ndarray,
    form: int,
    out: np.ndarray,
) -> None:
    """out[0] = the ball bound (with ball_q), out[4 + p] = the player bounds (with ptab)."""
    n = out.shape[1]
    for g in range(cball.shape[0]):
        m = min(GROUP, n - g * GROUP)
        if ball_q.shape[0] > 0:
            _ball_bounds(cball, g, m, ball_q, form, 1.0, out[0], g * GROUP)
        if ptab.shape[0] > 0:
            for p in range(3):
                for j in range(m):
                    out[4 + p, g * GROUP + j] = (
                        ptab[0, p, cpl[g, 2 * p, j]] + ptab[1, p, cpl[g, 2 * p + 1, j]]
                    )


@_inline
def _dense_block(
    t: int,
    cid: np.ndarray,
    live: np.ndarray,
    nlive: int,
    dense: np.ndarray,
    qd: np.ndarray,
    q_extra: np.ndarray,
    form: int,
    grid: bool,
    rt: np.ndarray,
    ct: np.ndarray,
    st: np.ndarray,
    ut: np.ndarray,
    cb: np.ndarray,
) -> None:
    """cb[_TERM, j] = the type-t term (ball, goal or line) of case cid[j], for j in live."""
    form = _type_form(form, t)
    sensor = t == 0 and (form & BALL_SENSOR) != 0
    # buffers are packed by live position a, so the arithmetic loops are contiguous
    x = cb[_X]
    y = cb[_Y]
    u = cb[_U]
    here = cb[_P]
    cost = cb[_COST]
    cnt = cb[_CNT]
    npair = cb[_NPAIR]
    term = cb[_TERM]
    um = _unmatched_weight(form)
    for a in range(nlive):
        cost[a] = um * q_extra[t, 0]
        cnt[a] = q_extra[t, 1]
        npair[a] = 0.0
    for s in range(DENSE_LO[t], DENSE_HI[t]):
        # decode (scalar: table look-ups), then the arithmetic in loops the compiler vectorises
        for a in range(nlive):
            code = dense[cid[live[a]], s]
            if code != ABSENT:
                x[a], y[a], u[a] = _decode(code, grid, rt, ct, st, ut)
                here[a] = 1.0
            else:
                x[a] = 0.0
                y[a] = 0.0
                u[a] = 0.0
                here[a] = 0.0
        qx = qd[s, 0]
        qy = qd[s, 1]
        qu = um * qd[s, 2]
        if qd[s, 3] > 0.0 and sensor:
            qr = math.sqrt(qx * qx + qy * qy)
            for a in range(nlive):
                dx = x[a] - qx
                dy = y[a] - qy
                d = math.sqrt(dx * dx + dy * dy)
                d = _sensor_gap(d, qr, math.sqrt(x[a] * x[a] + y[a] * y[a]))
                pc = _pair_cost(d, form, qd[s, 2], u[a])
                cost[a] += pc if here[a] > 0.0 else qu
                cnt[a] += 1.0
                npair[a] += here[a]
        elif qd[s, 3] > 0.0:
            for a in range(nlive):
                dx = x[a] - qx
                dy = y[a] - qy
                pc = _pair_cost(math.sqrt(dx * dx + dy * dy), form, qd[s, 2], u[a])
                cost[a] += pc if here[a] > 0.0 else qu
                cnt[a] += 1.0
                npair[a] += here[a]
        else:
            for a in range(nlive):
                cost[a] += um * u[a]
                cnt[a] += here[a]
    for a in range(nlive):
        term[live[a]] = _finish(cost[a], cnt[a], npair[a], form)


@_inline
def _flag_block(
    live: np.ndarray,
    nlive: int,
    starts: np.ndarray,
    cid: np.ndarray,
    counts: np.ndarray,
    fslot: np.ndarray,
    fcode: np.ndarray,
    qf: np.ndarray,
    q_extra: np.ndarray,
    form: int,
    grid: bool,
    rt: np.ndarray,
    ct: np.ndarray,
    st: np.ndarray,
    ut: np.ndarray,
    cb: np.ndarray,
    ob: np.ndarray,
) -> None:
    """cb[_TERM, j] = the flag term of case cid[j], for each j in live[:nlive]."""
    ox = ob[_OX]
    oy = ob[_OY]
    ou = ob[_OU]
    qx = ob[_QX]
    qy = ob[_QY]
    qu = ob[_QU]
    qp = ob[_QP]
    oc = ob[_OC]
    om = ob[_OM]
    on = ob[_ON]
    um = _unmatched_weight(form)
    n = 0
    for a in range(nlive):
        j = live[a]
        c = cid[j]
        for o in range(starts[0, c], starts[0, c] + counts[c, 0]):
            s = fslot[o]
            ox[n], oy[n], ou[n] = _decode(fcode[o], grid, rt, ct, st, ut)
            qx[n] = qf[s, 0]
            qy[n] = qf[s, 1]
            qu[n] = qf[s, 2]
            qp[n] = qf[s, 3]
            n += 1
    for o in range(n):
        dx = ox[o] - qx[o]
        dy = oy[o] - qy[o]
        pc = _pair_cost(math.sqrt(dx * dx + dy * dy), form, qu[o], ou[o])
        matched = qp[o] > 0.0
        oc[o] = pc if matched else um * ou[o]  # a pair, or a flag only the case sees
        om[o] = qu[o] if matched else 0.0  # the query's cost that the pair takes back
        on[o] = 0.0 if matched else 1.0
    # q_extra[2] holds the whole query's unmatched cost and count
    n = 0
    term = cb[_TERM]
    for a in range(nlive):
        j = live[a]
        cost = 0.0
        q_matched = 0.0
        cnt = q_extra[2, 1]
        nflags = counts[cid[j], 0]
        for _o in range(nflags):
            cost += oc[n]
            q_matched += om[n]
            cnt += on[n]
            n += 1
        npairs = nflags - (cnt - q_extra[2, 1])
        cost += um * max(q_extra[2, 0] - q_matched, 0.0)
        term[j] = _finish(cost, cnt, npairs, form)


@_inline
def _batch_terms(
    nb: int,
    thr: float,
    thr_i: int,
    order: np.ndarray,
    w: np.ndarray,
    stats: np.ndarray,
    keep_terms: bool,
    terms: np.ndarray,
    live: np.ndarray,
    cid: np.ndarray,
    cb: np.ndarray,
    ob: np.ndarray,
    starts: np.ndarray,
    counts: np.ndarray,
    dense: np.ndarray,
    fslot: np.ndarray,
    fcode: np.ndarray,
    pcode: np.ndarray,
    qd: np.ndarray,
    qf: np.ndarray,
    q_extra: np.ndarray,
    qpl: np.ndarray,
    qm: np.ndarray,
    qtail: np.ndarray,
    form: int,
    optimal: bool,
    grid: bool,
    tables: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    buffers: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    fd: np.ndarray,
) -> int:
    """cb[_D, a] = the distance of the batch's case cid[a], its terms added type by type in
    `order`, each only for the cases still in the running: a case leaves once its partial sum
    plus the bounds still to come ranks at or after (thr, thr_i). live[:n] = those left;
    returns n. A case's sum starts at fd[case] (its context features' weighted terms) when fd is
    given. (The decode tables and the matching's buffers come as tuples: a call of more
    than 30 arguments compiles to a *args call, which Numba cannot inline.)"""
    rt, ct, st, ut = tables
    scratch, free, cmat, work, iwork = buffers
    d = cb[_D]
    term = cb[_TERM]
    nsteps = order.shape[0]
    offset = fd.shape[0] > 0
    for a in range(nb):
        d[a] = fd[cid[a]] if offset else 0.0
        live[a] = a
    nlive = nb
    for step in range(nsteps):
        if nlive == 0:
            break
        t = order[step]
        stats[step] += nlive
        wt = w[t]
        if t == 2:
            _flag_block(
                live, nlive, starts, cid, counts, fslot, fcode, qf, q_extra, form, grid,
                rt, ct, st, ut, cb, ob,
            )  # fmt: skip
        elif t >= 4:
            c = t - 3
            p = t - 4
            for a in range(nlive):
                j = live[a]
                i = cid[j]
                nc = int(np.int64(counts[i, c]))
                if optimal:
                    term[j] = _optimal_term(
                        starts[c, i], nc, pcode, qpl, p, qm[p], qtail, form, grid,
                        rt, ct, st, ut, scratch, free, cmat, work, iwork,
                    )  # fmt: skip
                else:
                    term[j] = _greedy_term(
                        starts[c, i], nc, pcode, qpl, p, qm[p], qtail, form, grid,
                        rt, ct, st, ut, scratch, free,
                    )  # fmt: skip
        else:
            _dense_block(t, cid, live, nlive, dense, qd, q_extra, form, grid, rt, ct, st, ut, cb)
        kept = 0
        for a in range(nlive):
            j = live[a]
            if keep_terms:
                terms[t, cid[j]] = term[j]
            d[j] += wt * term[j]
            b = d[j]
            for s2 in range(step + 1, nsteps):
                b += cb[_LB + order[s2], j]
            live[kept] = j
            kept += _ahead(b, cid[j], thr, thr_i)
        nlive = kept
    return nlive


@_inline
def _keep_best(
    nlive: int,
    live: np.ndarray,
    cid: np.ndarray,
    d: np.ndarray,
    k: int,
    filled: int,
    thr: float,
    thr_i: int,
    best_d: np.ndarray,
    best_i: np.ndarray,
) -> tuple[int, float, int]:
    """The batch's cases left in the running into the k best (distance, index) pairs, in
    order; returns how many there are and the k-th best (distance, index) once there are k."""
    for a in range(nlive):
        j = live[a]
        dj = d[j]
        i = cid[j]
        if not (dj < thr or (dj == thr and i < thr_i)):
            continue
        pos = filled if filled < k else k - 1
        while pos > 0 and (best_d[pos - 1] > dj or (best_d[pos - 1] == dj and best_i[pos - 1] > i)):
            best_d[pos] = best_d[pos - 1]
            best_i[pos] = best_i[pos - 1]
            pos -= 1
        best_d[pos] = dj
        best_i[pos] = i
        if filled < k:
            filled += 1
        if filled == k:
            thr = best_d[k - 1]
            thr_i = best_i[k - 1]
    return filled, thr, thr_i


@_inline
def _steps(order: np.ndarray, ptab: np.ndarray, ball_q: np.ndarray) -> tuple[int, bool, bool, bool]:
    """Where the player types begin in `order` (EVAL_ORDER ends with them), and whether the ball,
    the players and the goals or lines are weighted (and bounded)."""
    nsteps = order.shape[0]
    first_player = nsteps
    while first_player > 0 and order[first_player - 1] >= 4:
        first_player -= 1
    with_players = ptab.shape[0] > 0 and first_player < nsteps
    with_ball = False
    with_dense = False
    for step in range(nsteps):
        with_ball = with_ball or (order[step] == 0 and ball_q.shape[0] > 0)
        with_dense = with_dense or order[step] == 1 or order[step] == 3
    return first_player, with_ball, with_players, with_dense


@_inline
def _query_group_bounds(
    grouped: bool,
    with_ball: bool,
    with_players: bool,
    first_player: int,
    order: np.ndarray,
    w: np.ndarray,
    gball: np.ndarray,
    gpl: np.ndarray,
    ball_q: np.ndarray,
    ptab: np.ndarray,
    form: int,
    gfd: np.ndarray,
) -> np.ndarray:
    """The groups' bounds from the ball's and the players' summaries, for all groups at once
    (summed in the order of the cases' bounds, from `gfd`, the least of each group's context
    feature sums, when given); the goals' and lines', which cost more, come later and only for
    the groups these leave (see GROUP_SUM_SLACK). Empty unless `grouped`."""
    gbound = np.zeros(gball.shape[1] if grouped else 0)
    if grouped and gfd.shape[0] > 0:
        gbound[:] = gfd
    if grouped:
        if with_ball:
            _group_ball_pass(gball, ball_q, form, w[0], gbound)
        if with_players:
            for step in range(first_player, order.shape[0]):
                _group_player_pass(gpl, order[step] - 4, ptab, w[order[step]], gbound)
    return gbound


@_jit
def _buffers(max_players: int, size: int) -> tuple[
    np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
    np.ndarray, np.ndarray, np.ndarray, np.ndarray,
]:  # fmt: skip
    return (
        np.zeros((5, BLOCK)),
        np.zeros(BLOCK, dtype=np.int64),
        np.zeros((CASE_ROWS, BATCH)),
        np.zeros((OBJECT_ROWS, OBJECTS_PER_BATCH)),
        np.zeros(BATCH, dtype=np.int64),
        np.zeros(BATCH, dtype=np.int64),
        np.zeros((max_players, 4)),
        np.zeros(max_players, dtype=np.bool_),
        np.zeros((size, size)),
        np.zeros((3, size)),
        np.zeros((3, size), dtype=np.int64),
    )


@_jit
def scan(
    k: int,
    order: np.ndarray,
    w: np.ndarray,
    starts: np.ndarray,
    counts: np.ndarray,
    dense: np.ndarray,
    fslot: np.ndarray,
    fcode: np.ndarray,
    pcode: np.ndarray,
    qd: np.ndarray,
    qf: np.ndarray,
    q_extra: np.ndarray,
    qpl: np.ndarray,
    qm: np.ndarray,
    qtail: np.ndarray,
    form: int,
    optimal: bool,
    grid: bool,
    rt: np.ndarray,
    ct: np.ndarray,
    st: np.ndarray,
    ut: np.ndarray,
    max_players: int,
    best_d: np.ndarray,
    best_i: np.ndarray,
    stats: np.ndarray,
    dist: np.ndarray,
    terms: np.ndarray,
    mode: int,
    cpl: np.ndarray,
    ptab: np.ndarray,
    seeds: np.ndarray,
    cball: np.ndarray,
    ball_q: np.ndarray,
    gball: np.ndarray,
    gpl: np.ndarray,
    gdense: np.ndarray,
    ufun: np.ndarray,
    pres: np.ndarray,
    gpres: np.ndarray,
    accept: int,
    sense: int,
    fd: np.ndarray,
    gfd: np.ndarray,
) -> int:
    """One pass over the case base (starts[c, i]: where case i's flags, c = 0, and players of
    type c - 1 begin), in three modes:

    - mode 0, k-NN: the k best (distance, index) pairs, in order, into best_d/best_i; returns
      how many (stats[j] counts the cases still live when the j-th type of `order` came). The
      blocks in `seeds` go first, then the others in order. Once there is a k-th best, a block's
      cases are first bounded from a few bytes each (the ball bound with `ball_q`, the player
      bound with `ptab`), and the few that the bounds leave in the running are batched for the
      terms; a group is skipped first if its bound (`gball`, `gpl`, and for the goals and
      lines `gdense`, with `ufun` the unmatched cost at 0 and the falloff) exceeds the k-th best
      distance; a case is dropped once a lower bound of its distance, with its index, ranks at
      or after the k-th best (distance, index) so far;
    - mode 1: dist[i] = Σ w_t D_t over `order`, added in that order, for every case;
    - mode 2: terms[t, i] = D_t for every t in `order` and every case.

    In modes 0 and 1 each case's sum starts from fd[i] when fd is given (the weighted context
    feature terms, each >= 0: every bound below stays a bound once it starts there too, and
    gfd, a group's least fd, starts the group's).

    `sense` (mode 0) restricts the k-NN to the cases whose presence code `pres` is among the
    codes `accept` (bit c for code c; SAME_PRESENCE) or is not (OTHER_PRESENCE); `gpres` holds
    each group's codes as bits, so that a group with none of the cases asked for is skipped
    whole. ANY_PRESENCE: every case.
    """
    n = counts.shape[0]
    nblocks = (n + BLOCK - 1) // BLOCK
    size = max(max_players, qpl.shape[1]) + 1
    ab, alive, cb, ob, cid, live, scratch, free, cmat, work, iwork = _buffers(max_players, size)
    keep_terms = mode == 2
    nsteps = order.shape[0]
    first_player, with_ball, with_players, with_dense = _steps(order, ptab, ball_q)
    d = cb[_D]
    wball = w[0]
    grouped = mode == 0 and (with_ball or with_players or with_dense)
    offset = fd.shape[0] > 0
    gbound = _query_group_bounds(
        grouped, with_ball, with_players, first_player, order, w, gball, gpl, ball_q, ptab, form,
        gfd,
    )  # fmt: skip
    spare = np.empty(4)
    filled = 0
    thr = np.inf
    thr_i = -1
    seeded = np.zeros(nblocks, dtype=np.bool_)
    nseeds = seeds.shape[0] if mode == 0 else 0
    nb = 0  # cases in the batch
    total = nseeds + nblocks
    for it in range(total):
        if it < nseeds:
            blk = seeds[it]
            fresh = not seeded[blk]
            seeded[blk] = True
        else:
            blk = it - nseeds
            fresh = not seeded[blk]
        if fresh:
            lo = blk * BLOCK
            m = min(BLOCK, n - lo)
            bounded = with_players and thr < np.inf
            balled = with_ball and thr < np.inf
            densed = with_dense and thr < np.inf
            bound = ab[0]
            ball = ab[4]
            nalive = 0
            if (bounded or balled or densed) and grouped:
                # the bound of each group from its summary; in the groups it leaves in the
                # running, every case's bound (ball and players, summed as the kernel will sum
                # the terms), in branch-free loops over the group, then one pass keeps the
                # cases it leaves
                g0 = lo // GROUP
                for g in range((m + GROUP - 1) // GROUP):
                    if gbound[g0 + g] > thr or not _group_admits(gpres[g0 + g], accept, sense):
                        continue
                    j0 = g * GROUP
                    size = min(GROUP, m - j0)
                    if densed:
                        gb = 0.0
                        for step in range(first_player):
                            t = order[step]
                            if t == 1 or t == 3:
                                gb += w[t] * _group_dense_bound(
                                    gdense, g0 + g, size, t, qd, q_extra, form, ufun[0],
                                    ufun[1], spare,
                                )  # fmt: skip
                        if (gb + gbound[g0 + g]) * (1.0 - GROUP_SUM_SLACK) > thr:
                            continue
                    if balled:
                        _ball_bounds(cball, g0 + g, size, ball_q, form, wball, ball, j0)
                    else:
                        for j in range(j0, j0 + size):
                            ball[j] = 0.0
                    if offset:
                        for j in range(j0, j0 + size):
                            bound[j] = fd[lo + j] + ball[j]
                    else:
                        for j in range(j0, j0 + size):
                            bound[j] = ball[j]
                    if bounded:
                        for step in range(first_player, nsteps):
                            p = order[step] - 4
                            wt = w[order[step]]
                            row = ab[1 + p]
                            lo_tab = ptab[0, p]
                            hi_tab = ptab[1, p]
                            near = cpl[g0 + g, 2 * p]
                            far = cpl[g0 + g, 2 * p + 1]
                            for j in range(size):
                                v = wt * (lo_tab[near[j]] + hi_tab[far[j]])
                                row[j0 + j] = v
                                bound[j0 + j] += v
                    for j in range(j0, j0 + size):
                        alive[nalive] = j  # kept or not: no branch to mispredict
                        nalive += _ahead(bound[j], lo + j, thr, thr_i) * _admits(
                            pres[lo + j], accept, sense
                        )
            else:
                for j in range(m):
                    alive[nalive] = j
                    nalive += _admits(pres[lo + j], accept, sense)
            # the batch keeps each case's bounds (0 where it has none: that only prunes less)
            for a in range(nalive):
                j = alive[a]
                cid[nb] = lo + j
                cb[_LB, nb] = ball[j] if balled else 0.0
                for step in range(first_player, nsteps):
                    p = order[step] - 4
                    cb[_LB + 4 + p, nb] = ab[1 + p, j] if bounded else 0.0
                nb += 1
        if nb == 0 or (nb < BLOCK and it < total - 1):
            continue
        nlive = _batch_terms(
            nb, thr, thr_i, order, w, stats, keep_terms, terms, live, cid, cb, ob, starts,
            counts, dense, fslot, fcode, pcode, qd, qf, q_extra, qpl, qm, qtail, form, optimal,
            grid, (rt, ct, st, ut), (scratch, free, cmat, work, iwork), fd,
        )  # fmt: skip
        if mode == 1:
            for a in range(nb):
                dist[cid[a]] = d[a]
        elif mode == 0:
            filled, thr, thr_i = _keep_best(
                nlive, live, cid, d, k, filled, thr, thr_i, best_d, best_i
            )
        nb = 0
    return filled
