"""The batched k-NN over the distance tensor answers what the plain per-query k-NN answers."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from understudy.cases.case import Case
from understudy.cases.pairing import read_cases
from understudy.evaluate.metrics import score
from understudy.learn.tensor import BatchedKnn, DirectKnn, DistanceTensor
from understudy.retrieve.index import CaseIndex
from understudy.retrieve.knn import knn_reference
from understudy.retrieve.similarity import PairCost, Presence, Similarity, type_distances
from understudy.retrieve.weights import Weights
from understudy.reuse.selection import select_action, vote_weights

# exact zeros and small integers on purpose: they make exact ties between distances
WEIGHT = st.one_of(st.just(0.0), st.floats(0.0, 1.0), st.integers(0, 3).map(float))
WEIGHTS = st.lists(WEIGHT, min_size=7, max_size=7).filter(lambda w: sum(w) > 0)
POPULATION = st.lists(WEIGHTS, min_size=1, max_size=6)
# small whole numbers, used as they are (not normalised, which makes thirds and the like): with
# whole-number terms every distance is then exact in any order of addition, so an exact tie is
# a tie for the implementation and the oracle alike
WHOLE_POPULATION = st.lists(
    st.lists(st.integers(0, 3).map(float), min_size=7, max_size=7).filter(lambda w: sum(w) > 0),
    min_size=1,
    max_size=6,
)


@dataclass(frozen=True)
class Split:
    base: list[Case]
    queries: list[Case]
    index: CaseIndex
    tensor: DistanceTensor


@pytest.fixture(scope="module")
def split(krislet_logs_anywhere: list[Path]) -> Split:
    cases, _ = read_cases(krislet_logs_anywhere[0])
    rng = np.random.default_rng(7)
    pick = rng.permutation(len(cases))
    # a run of consecutive cases too: a see answered by two commands gives identical scenes
    mid = len(cases) // 2
    base = [cases[i] for i in sorted(pick[:120])] + cases[mid : mid + 30]
    queries = [cases[i] for i in pick[120:200]]
    index = CaseIndex.build([c.scene for c in base], [c.action for c in base])
    tensor = DistanceTensor.build(
        index, [q.scene for q in queries], [q.action.kind for q in queries]
    )
    return Split(base, queries, index, tensor)


Built = dict[Presence, tuple[CaseIndex, DistanceTensor]]


@pytest.fixture(scope="module")
def by_rule(split: Split) -> Built:
    """The split's index and tensor under each presence rule, built when first asked for."""
    return {}


def _under(split: Split, built: Built, rule: Presence) -> tuple[CaseIndex, DistanceTensor]:
    if rule not in built:
        index = CaseIndex.build(
            [c.scene for c in split.base], [c.action for c in split.base], Similarity(presence=rule)
        )
        tensor = DistanceTensor.build(
            index, [q.scene for q in split.queries], [q.action.kind for q in split.queries]
        )
        built[rule] = index, tensor
    return built[rule]


@pytest.mark.parametrize("pair", [PairCost.UNRANKED, PairCost.SENSOR])
def test_tensor_terms_are_the_reference_terms(split: Split, pair: PairCost) -> None:
    sim = Similarity(pair=pair)
    tensor = split.tensor
    if sim != split.index.similarity:
        index = CaseIndex.build([c.scene for c in split.base], [c.action for c in split.base], sim)
        queries = [q.scene for q in split.queries]
        tensor = DistanceTensor.build(index, queries, [q.action.kind for q in split.queries])
    for qi in (0, 17, 53):
        for bi in (0, 40, 149):
            ref = type_distances(split.queries[qi].scene, split.base[bi].scene, sim)
            np.testing.assert_allclose(tensor.terms[:, qi, bi], ref, rtol=1e-9, atol=1e-12)


def test_kinds_are_coded_over_base_and_queries(split: Split) -> None:
    t = split.tensor
    assert list(t.kind_names) == sorted({c.action.kind for c in split.base + split.queries})
    assert t.actual_names() == [q.action.kind for q in split.queries]
    assert [t.kind_names[i] for i in t.base_kinds] == [c.action.kind for c in split.base]


@settings(
    max_examples=10, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(population=POPULATION, k=st.sampled_from([1, 2, 3, 5]), rule=st.sampled_from(Presence))
def test_batched_equals_direct_knn(
    split: Split, by_rule: Built, population: list[list[float]], k: int, rule: Presence
) -> None:
    index, tensor = _under(split, by_rule, rule)
    # presence ranks some cases last, unless there is none
    assert (tensor.late is None) == (rule is Presence.NONE)
    w = np.array([Weights.of(p).values for p in population])
    batched = BatchedKnn(tensor, k)
    direct = DirectKnn(index, [q.scene for q in split.queries], tensor.actual_names(), k)
    np.testing.assert_array_equal(batched.predict(w), direct.predict(w))
    np.testing.assert_allclose(batched.fitness(w), direct.fitness(w), rtol=0, atol=1e-12)


def test_batched_equals_the_pure_reference(split: Split) -> None:
    """Against `knn_reference` (pairwise similarity, no index) for a few random weight sets."""
    rng = np.random.default_rng(3)
    queries = split.queries[:12]
    actual = [q.action.kind for q in queries]
    tensor = DistanceTensor.build(split.index, [q.scene for q in queries], actual)
    scenes = [c.scene for c in split.base]
    actions = [c.action for c in split.base]
    for _ in range(3):
        w = Weights.of(rng.dirichlet(np.ones(7)).tolist())
        pred = [select_action(knn_reference(q.scene, scenes, w, 3), actions).kind for q in queries]
        got = BatchedKnn(tensor, 3).metrics(w.as_array())
        assert got == score(actual, pred)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    shape=st.tuples(st.integers(1, 9), st.integers(1, 40)),
    levels=st.integers(1, 4),
    k=st.integers(1, 6),
    population=WHOLE_POPULATION,
    late_share=st.sampled_from([0.0, 0.3, 0.9]),
)
def test_pruning_keeps_every_answer_under_heavy_ties(
    seed: int,
    shape: tuple[int, int],
    levels: int,
    k: int,
    population: list[list[float]],
    late_share: float,
) -> None:
    """Terms drawn from a few values make many exact ties; the pruned, blocked answer must be
    the plain scan's (stable order by distance, then the vote by rank, closest kind on a tie).
    Normalised weights such as thirds once made a tie in the oracle's sums and not in the
    implementation's (seed 1, an 8 x 4 tensor, weights 0,0,0,1,1,1,0): both were right to the
    last bit of their own order of addition, so the ties are kept exact instead."""
    rng = np.random.default_rng(seed)
    q, b = shape
    terms = rng.integers(0, levels + 1, size=(7, q, b)).astype(np.float64)
    # cases that differ from the query in presence rank after the others, whatever the distance
    late = rng.random((q, b)) < late_share if late_share else None
    tensor = DistanceTensor(
        terms, rng.integers(0, 3, q), rng.integers(0, 3, b), ("a", "b", "c"), late
    )
    w = np.array(population)
    got = BatchedKnn(
        tensor, k, probes=int(rng.integers(1, 40)), block=int(rng.integers(1, 5))
    ).predict(w)
    for pi, row in enumerate(w):
        for qi in range(q):
            d = row @ terms[:, qi, :]
            after = np.zeros(b, dtype=bool) if late is None else late[qi]
            nearest = np.lexsort((np.arange(b), d, after))[: min(k, b)]
            kinds = tensor.base_kinds[nearest].tolist()
            votes: dict[int, float] = {}
            for x, v in zip(kinds, vote_weights(d[nearest].tolist()), strict=True):
                votes[x] = votes.get(x, 0.0) + v
            top = max(votes.values())
            assert got[pi, qi] == next(x for x in kinds if votes[x] == top)


def test_float32_agrees_on_real_data(split: Split) -> None:
    w = np.random.default_rng(5).dirichlet(np.ones(7), 20)
    exact = BatchedKnn(split.tensor, 1).predict(w)
    fast = BatchedKnn(split.tensor, 1, dtype=np.float32).predict(w)
    assert (exact == fast).mean() > 0.99


def test_pruning_saves_work_on_real_data(split: Split) -> None:
    assert BatchedKnn(split.tensor, 1).distances_kept() < split.tensor.base / 2


def test_bad_arguments_are_refused(split: Split) -> None:
    with pytest.raises(ValueError, match="k must be"):
        BatchedKnn(split.tensor, 0)
    with pytest.raises(ValueError, match="weights must be"):
        BatchedKnn(split.tensor, 1).predict(np.ones((2, 6)))
    with pytest.raises(ValueError, match="one actual kind"):
        DistanceTensor.build(split.index, [split.queries[0].scene], [])


FEATURE_POPULATION = st.lists(
    st.lists(WEIGHT, min_size=12, max_size=12).filter(lambda w: sum(w) > 0), min_size=1, max_size=4
)


@pytest.fixture(scope="module")
def feature_split(split: Split) -> Split:
    """The same split, its index and tensor with the cases' and queries' contexts."""
    index = CaseIndex.build(
        [c.scene for c in split.base],
        [c.action for c in split.base],
        contexts=[c.context for c in split.base],
    )
    tensor = DistanceTensor.build(
        index,
        [q.scene for q in split.queries],
        [q.action.kind for q in split.queries],
        [q.context for q in split.queries],
    )
    return Split(split.base, split.queries, index, tensor)


@settings(
    max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(population=FEATURE_POPULATION, k=st.sampled_from([1, 3]))
def test_batched_equals_direct_knn_with_features(
    feature_split: Split, population: list[list[float]], k: int
) -> None:
    s = feature_split
    assert s.tensor.genes == 12
    w = np.array([s.tensor.row(Weights.of(p)) for p in population])
    direct = DirectKnn(
        s.index,
        [q.scene for q in s.queries],
        s.tensor.actual_names(),
        k,
        [q.context for q in s.queries],
    )
    np.testing.assert_array_equal(BatchedKnn(s.tensor, k).predict(w), direct.predict(w))


def test_a_tensor_with_features_answers_old_weights_as_before(
    split: Split, feature_split: Split
) -> None:
    w = Weights.of([1, 2, 0, 0, 1, 0, 0])
    old = BatchedKnn(split.tensor).predict(split.tensor.row(w)[None])
    new = BatchedKnn(feature_split.tensor).predict(feature_split.tensor.row(w)[None])
    np.testing.assert_array_equal(old, new)
    with pytest.raises(ValueError, match="no context features"):
        split.tensor.row(Weights.from_mapping({"ball": 1, "body": 1}))
