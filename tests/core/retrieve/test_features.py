"""The context features: the table equals the reference, the index's k-NN with features equals
the reference k-NN, and a feature weight of 0 changes nothing, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.conftest import pitch_match
from tests.core.retrieve.test_index import SIMILARITIES_ST, far_scenes_st, scenes_st
from understudy.cases.case import Case
from understudy.cases.context import REMEMBERED, Body, CaseContext, Remembered
from understudy.cases.pairing import read_cases
from understudy.protocol import Command
from understudy.retrieve.features import FeatureTable, context_distance, feature_distances
from understudy.retrieve.index import CaseIndex
from understudy.retrieve.index_kernel import BLOCK
from understudy.retrieve.knn import knn_reference
from understudy.retrieve.similarity import type_distances
from understudy.retrieve.weights import FEATURES, Weights
from understudy.soccer.scene import ObjectType, Scene

_maybe = st.one_of(st.none(), st.sampled_from([0.0, 1.5, 7.0]), st.floats(0.0, 8000.0))
contexts_st = st.one_of(
    st.none(),
    st.builds(
        CaseContext,
        body=st.one_of(
            st.none(),
            st.builds(
                Body,
                _maybe,
                st.one_of(st.none(), st.floats(0.0, 1.2)),
                st.one_of(st.none(), st.integers(-90, 90).map(float)),
                st.sampled_from([None, "high normal", "low wide"]),
            ),
        ),
        play_mode=st.sampled_from([None, "play_on", "kick_off_l", "free_kick_r"]),
        last_action=st.sampled_from(
            [None, Command("dash", (100.0,)), Command("turn", (30.0,)), Command("kick", (1.0, 2.0))]
        ),
        memory=st.lists(
            st.builds(
                Remembered,
                st.sampled_from(REMEMBERED),
                st.one_of(st.integers(0, 600).map(lambda r: r / 10.0), st.floats(0.0, 60.0)),
                st.one_of(st.integers(-90, 90).map(float), st.floats(-180.0, 180.0)),
                st.integers(1, 40),
            ),
            max_size=3,
            unique_by=lambda m: m.name,
        ).map(lambda ms: tuple(sorted(ms, key=lambda m: m.name))),
    ),
)


@st.composite
def moving_scenes_st(draw: st.DrawFn) -> Scene:
    """Scenes of test_index's kind whose ball may carry change values."""
    scene = draw(far_scenes_st(True))
    objs = []
    for o in scene.objects:
        if o.type is ObjectType.BALL and draw(st.booleans()):
            o = o._replace(
                dist_change=draw(st.floats(-3.0, 3.0)), dir_change=draw(st.floats(-30, 30))
            )
        objs.append(o)
    return Scene(0, tuple(objs))


feature_weights_st = st.lists(
    st.one_of(st.just(0.0), st.floats(0.01, 1.0)), min_size=12, max_size=12
).filter(lambda w: sum(w) > 0)


@settings(max_examples=60, deadline=None)
@given(
    base=st.lists(st.tuples(moving_scenes_st(), contexts_st), min_size=1, max_size=10),
    query=st.tuples(moving_scenes_st(), contexts_st),
)
def test_the_table_equals_the_reference_bit_for_bit(
    base: list[tuple[Scene, CaseContext | None]], query: tuple[Scene, CaseContext | None]
) -> None:
    table = FeatureTable([s for s, _ in base], [c for _, c in base])
    got = table.terms(*query)
    ref = np.array([feature_distances(*query, s, c) for s, c in base]).T
    assert got.tolist() == ref.tolist()
    assert np.all((got >= 0) & (got <= 1))
    # a case against itself is at distance 0
    for s, c in base:
        assert feature_distances(s, c, s, c).tolist() == [0.0] * len(FEATURES)


def _contexts(n: int, data: st.DataObject) -> list[CaseContext | None]:
    return [data.draw(contexts_st, label=f"context {i}") for i in range(n)]


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_knn_with_features_across_blocks_equals_the_reference(data: st.DataObject) -> None:
    distinct = data.draw(st.lists(moving_scenes_st(), min_size=2, max_size=6), label="scenes")
    ctx = _contexts(len(distinct), data)
    copies = 2 * BLOCK // len(distinct) + 1
    base, contexts = distinct * copies, ctx * copies
    query = data.draw(st.one_of(st.sampled_from(distinct), moving_scenes_st()), label="query")
    qctx = data.draw(contexts_st, label="query context")
    sim = data.draw(SIMILARITIES_ST, label="similarity")
    w = Weights.of(data.draw(feature_weights_st, label="weights"))
    k = data.draw(st.sampled_from([1, 2, 5, 20]), label="k")
    index = CaseIndex.build(base, [Command("dash", (50.0,))] * len(base), sim, contexts)
    d = index.distances(query, w, qctx)
    order = np.lexsort((np.arange(len(d)), d, index.mismatch(query)))[:k]
    got = index.knn(query, w, k, qctx)
    # pruning stays exact with the features: a stable sort of the index's own distances (those
    # that agree on presence first)
    assert [n.index for n in got] == order.tolist()
    assert [n.distance for n in got] == d[order].tolist()
    ref = [
        w.as_array() @ type_distances(query, s, sim)
        + context_distance(query, qctx, s, c, w.feature_array())
        for s, c in zip(distinct, ctx, strict=True)
    ]
    np.testing.assert_allclose(d, np.tile(ref, copies), rtol=1e-9, atol=1e-12)
    want = knn_reference(query, base, w, k, sim, qctx, contexts)
    for a, b in zip(got, want, strict=True):
        assert a.distance == pytest.approx(b.distance, rel=1e-9, abs=1e-12)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_features_of_weight_zero_change_nothing(data: st.DataObject) -> None:
    base = data.draw(st.lists(scenes_st(True), min_size=1, max_size=80), label="base")
    contexts = _contexts(len(base), data)
    query = data.draw(scenes_st(True), label="query")
    qctx = data.draw(contexts_st, label="query context")
    types = data.draw(st.lists(st.floats(0.01, 1.0), min_size=7, max_size=7), label="types")
    old, new = Weights.of(types), Weights.of([*types, 0, 0, 0, 0, 0])
    assert old == new and not new.has_features
    plain = CaseIndex.build(base, [Command("dash", (50.0,))] * len(base))
    with_ctx = CaseIndex.build(base, [Command("dash", (50.0,))] * len(base), contexts=contexts)
    assert with_ctx.knn(query, new, 5, qctx) == plain.knn(query, old, 5)
    assert with_ctx.distances(query, new, qctx).tolist() == plain.distances(query, old).tolist()
    assert knn_reference(query, base, new, 5, query_context=qctx, contexts=contexts) == (
        knn_reference(query, base, old, 5)
    )


@pytest.fixture(scope="module")
def pitch_cases() -> list[Case]:
    return read_cases(pitch_match()[0])[0][:600]


@pytest.mark.parametrize("feature", FEATURES)
def test_each_feature_on_real_cases(feature: str, pitch_cases: list[Case]) -> None:
    """On recorded cases each feature tells cases apart (some terms > 0) and the index's k-NN
    with it weighted equals the reference's."""
    scenes = [c.scene for c in pitch_cases]
    contexts = [c.context for c in pitch_cases]
    index = CaseIndex.build(scenes, [c.action for c in pitch_cases], contexts=contexts)
    w = Weights.from_mapping({"ball": 1.0, "goal": 0.5, feature: 0.5})
    f = FEATURES.index(feature)
    for q in pitch_cases[::97]:
        terms = index.feature_distances(q.scene, q.context)
        assert terms[f].max() > 0
        got = index.knn(q.scene, w, 3, q.context)
        want = knn_reference(q.scene, scenes, w, 3, query_context=q.context, contexts=contexts)
        assert [n.distance for n in got] == pytest.approx([n.distance for n in want], abs=1e-12)


def test_an_index_without_contexts_cannot_weigh_features(pitch_cases: list[Case]) -> None:
    scenes = [c.scene for c in pitch_cases[:50]]
    index = CaseIndex.build(scenes, [c.action for c in pitch_cases[:50]])
    assert index.features is None
    with pytest.raises(ValueError, match="without the cases' contexts"):
        index.knn(scenes[0], Weights.from_mapping({"ball": 1, "memory": 1}), 1)
    assert index.knn(scenes[0], Weights.from_mapping({"ball": 1}), 1)[0].index == 0
    # cases of unknown context weigh as the empty context, the reference's None
    index = CaseIndex.build(scenes, [c.action for c in pitch_cases[:50]], contexts=[None] * 50)
    q = pitch_cases[60]
    terms = index.feature_distances(q.scene, q.context)
    ref = np.array([feature_distances(q.scene, q.context, s, None) for s in scenes]).T
    assert terms.tolist() == ref.tolist()
    with pytest.raises(ValueError, match="one context per scene"):
        FeatureTable(scenes, [None])


def test_the_table_is_compact_on_real_cases(pitch_cases: list[Case]) -> None:
    table = FeatureTable([c.scene for c in pitch_cases], [c.context for c in pitch_cases])
    assert table.grid  # remembered positions as the server sent them
    assert table.nbytes <= 80 * len(table)


def test_a_tiled_table_repeats_the_cases(pitch_cases: list[Case]) -> None:
    cases = pitch_cases[:40]
    table = FeatureTable([c.scene for c in cases], [c.context for c in cases])
    big = table.tiled(100)
    assert len(big) == 100
    q = pitch_cases[50]
    small, tiled = table.terms(q.scene, q.context), big.terms(q.scene, q.context)
    assert tiled.tolist() == np.tile(small, 3)[:, :100].tolist()


@settings(max_examples=60, deadline=None)
@given(
    base=st.lists(st.tuples(moving_scenes_st(), contexts_st), min_size=1, max_size=10),
    query=st.tuples(moving_scenes_st(), contexts_st),
    weights=st.lists(st.one_of(st.just(0.0), st.floats(0.01, 1.0)), min_size=5, max_size=5),
)
def test_the_compiled_sums_equal_the_terms_bit_for_bit(
    base: list[tuple[Scene, CaseContext | None]],
    query: tuple[Scene, CaseContext | None],
    weights: list[float],
) -> None:
    table = FeatureTable([s for s, _ in base], [c for _, c in base])
    w = np.array(weights)
    assert table.distances(*query, w).tolist() == table.weighted_terms(*query, w).tolist()
    ref = [context_distance(*query, s, c, w) for s, c in base]
    assert table.distances(*query, w).tolist() == ref
