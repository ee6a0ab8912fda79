"""What a k-NN request costs, estimated before it runs: the retrieval service's budget.

The unit is a *case comparison*: one query against one case under greedy matching at a small
k, as the index scans it (most cases are dropped by their bounds after a few bytes), about
20 ns on one core of the development machine. Optimal matching solves an assignment per player
type for every case the bounds leave, and has no player bound to drop cases with: `OPTIMAL`
times the work. A larger k keeps more cases in the running: `1 + k / K_SCALE` times the work.
Each query also costs `QUERY` comparisons whatever the case base (parsing its see, encoding it,
the kernel's set-up, choosing and adapting the action), and `NEIGHBOUR` for each neighbour it
answers with. Weighing the context features adds one pass over every case before the scan,
`FEATURES` comparisons a case (`bench retrieval`: 20-35 ns a case with all five). So

    work = queries × (cases × (matching × (1 + k / K_SCALE) + features) + QUERY + k × NEIGHBOUR)

with matching 1 (greedy) or `OPTIMAL`, and features 0 or `FEATURES`. The constants were fitted
to the service's batches on the shared Krislet logs (300 to 30,000 cases, both matchings, k of
1, 5 and 64): the estimate is within a factor of 2 of the time taken at 20 ns a comparison. It
bounds a request's size; it does not predict its latency.

>>> work(cases=20_000, queries=1024, matching=Matching.OPTIMAL, k=64)
762470400
>>> most_queries(cases=20_000, matching=Matching.OPTIMAL, k=64, budget=50_000_000)
67
>>> work(cases=20_000, queries=1, matching=Matching.GREEDY, k=1, features=True) - work(
...     cases=20_000, queries=1, matching=Matching.GREEDY, k=1)
40000
"""

from __future__ import annotations

from understudy.retrieve.similarity import Matching

__all__ = ["FEATURES", "K_SCALE", "NEIGHBOUR", "OPTIMAL", "QUERY", "most_queries", "work"]

OPTIMAL = 12
K_SCALE = 32
QUERY = 15_000
NEIGHBOUR = 150
FEATURES = 2


def work(*, cases: int, queries: int, matching: Matching, k: int, features: bool = False) -> int:
    """The estimated work of `queries` queries at `k` against `cases` cases (weighing the
    context features or not), in case comparisons (see the module's docstring)."""
    return queries * _per_query(cases, matching, k, features)


def most_queries(
    *, cases: int, matching: Matching, k: int, budget: int, features: bool = False
) -> int:
    """The most queries one request may hold within `budget` (0: not even one)."""
    return budget // _per_query(cases, matching, k, features)


def _per_query(cases: int, matching: Matching, k: int, features: bool) -> int:
    factor = OPTIMAL if matching is Matching.OPTIMAL else 1
    # in integers, K_SCALE × the comparisons: the estimate is exact and the same everywhere
    scaled = cases * (factor * (K_SCALE + k) + (FEATURES * K_SCALE if features else 0))
    scaled += (QUERY + k * NEIGHBOUR) * K_SCALE
    return -(-scaled // K_SCALE)
