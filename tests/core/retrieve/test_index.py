"""The case-base index against the reference similarity, on real scenes and on made-up ones."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from understudy.cases.pairing import read_cases
from understudy.protocol import Command, parse_see
from understudy.retrieve.index import ARRAY_NAMES, EVAL_ORDER, CaseIndex
from understudy.retrieve.index_kernel import BLOCK, GROUP
from understudy.retrieve.index_numpy import NumpyIndex
from understudy.retrieve.knn import Neighbour, knn_reference
from understudy.retrieve.similarity import (
    Form,
    Matching,
    PairCost,
    Presence,
    Similarity,
    presence,
    type_distances,
)
from understudy.retrieve.weights import Weights
from understudy.soccer.field import FLAGS, KICKABLE_DISTANCE
from understudy.soccer.scene import OBJECT_TYPES, ObjectType, Scene, SeenObject

# every form and matching with the default pair cost and presence rule, the plain cost without
# presence (the paper's way) for the default form, presence on every bit, and the capped cost
PLAIN = {"pair": PairCost.PLAIN, "presence": Presence.NONE}
SIMS = [
    *(Similarity(form=f, matching=m) for f, m in itertools.product(Form, Matching)),
    *(Similarity(matching=m, **PLAIN) for m in Matching),
    Similarity(presence=Presence.ALL),
    Similarity(pair=PairCost.CAPPED),  # the rule before UNRANKED: the ball capped too
    Similarity(presence=Presence.NONE),  # UNRANKED without presence: every type capped
    Similarity(pair=PairCost.SENSOR),  # the ball's gap at the server's resolution
]
SIM_IDS = [f"{s.form}-{s.matching}-{s.pair}-{s.presence}" for s in SIMS]
BASE_SIZE = 240
DUPLICATES = 12  # base scenes stored twice, at the end: their ties must go to the first copy
TOL = 1e-9


@pytest.fixture(scope="module")
def real(krislet_logs_anywhere: list[Path]) -> tuple[list[Scene], list[Command], list[Scene]]:
    """A sample of recorded cases from one Krislet log (with duplicates) and queries from
    another: the project's match, then the real Krislets'."""
    cases, _ = read_cases(krislet_logs_anywhere[0])
    held_out, _ = read_cases(krislet_logs_anywhere[1])
    rng = np.random.default_rng(7)
    pick = sorted(rng.choice(len(cases), BASE_SIZE, replace=False).tolist())
    pick += pick[:: BASE_SIZE // DUPLICATES][:DUPLICATES]
    scenes = [cases[i].scene for i in pick]
    actions = [cases[i].action for i in pick]
    queries = [held_out[i].scene for i in rng.choice(len(held_out), 40, replace=False)]
    # a query that is itself in the base, so that exact ties (the duplicates) come first
    queries += [scenes[0], scenes[BASE_SIZE // DUPLICATES]]
    return scenes, actions, queries


@pytest.fixture(scope="module")
def indexes(real: tuple[list[Scene], list[Command], list[Scene]]) -> dict[Similarity, CaseIndex]:
    scenes, actions, _ = real
    return {sim: CaseIndex.build(scenes, actions, sim) for sim in SIMS}


References = dict[tuple[int, Similarity], np.ndarray]


@pytest.fixture(scope="module")
def references(real: tuple[list[Scene], list[Command], list[Scene]]) -> References:
    """The reference's per-type distances of each query, computed once per query and
    similarity, for one source's cases (a new cache for each source)."""
    return {}


def _reference(
    cache: References, query_id: int, query: Scene, scenes: list[Scene], sim: Similarity
) -> np.ndarray:
    key = (query_id, sim)
    if key not in cache:
        cache[key] = np.array([type_distances(query, s, sim) for s in scenes]).T
    return cache[key]


weights_st = st.lists(st.one_of(st.just(0.0), st.floats(0.01, 1.0)), min_size=7, max_size=7).filter(
    lambda w: sum(w) > 0
)


def _late(query: Scene, scenes: list[Scene], sim: Similarity) -> np.ndarray:
    """The cases that rank after the others: those that differ from the query in presence, on
    every bit, or on the ball's alone when the rule is at_ball and the query's ball is not
    within kicking reach."""
    balls = [
        o.distance
        for o in query.of_type(ObjectType.BALL)
        if o.name == "b" and o.distance is not None
    ]
    near = bool(balls) and balls[0] <= KICKABLE_DISTANCE
    mask = {Presence.NONE: 0, Presence.ALL: 0b111, Presence.AT_BALL: 0b111 if near else 0b001}
    code = presence(query) & mask[sim.presence]
    return np.array([presence(s) & mask[sim.presence] != code for s in scenes], dtype=bool)


def _assert_same_ranking(
    got: list[Neighbour], ref_d: np.ndarray, k: int, late: np.ndarray | None = None
) -> None:
    """got is a correct k-NN for the reference distances (those `late` after the others): the
    same distances in the same order, each case at its reference distance, and only cases within
    float tolerance (and on the same side of presence) may swap."""
    late = np.zeros(len(ref_d), dtype=bool) if late is None else late
    order = np.lexsort((np.arange(len(ref_d)), ref_d, late))[:k]
    assert len(got) == len(order)
    assert [bool(late[n.index]) for n in got] == late[order].tolist()
    for p, n in enumerate(got):
        want = ref_d[order[p]]
        assert n.distance == pytest.approx(want, rel=TOL, abs=TOL)
        assert ref_d[n.index] == pytest.approx(want, rel=TOL, abs=TOL)
        if n.index != order[p]:  # a swap is only right between near-equal distances
            assert abs(ref_d[n.index] - ref_d[order[p]]) <= TOL * (1 + abs(want))
    assert len({n.index for n in got}) == len(got)


@pytest.mark.parametrize("sim", SIMS, ids=SIM_IDS)
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_index_equals_reference_on_real_scenes(
    sim: Similarity,
    real: tuple[list[Scene], list[Command], list[Scene]],
    indexes: dict[Similarity, CaseIndex],
    references: References,
    data: st.DataObject,
) -> None:
    scenes, _, queries = real
    qi = data.draw(st.integers(0, len(queries) - 1), label="query")
    w = Weights.of(data.draw(weights_st, label="weights"))
    k = data.draw(st.sampled_from([1, 3, 10]), label="k")
    index = indexes[sim]
    ref = _reference(references, qi, queries[qi], scenes, sim)
    np.testing.assert_allclose(index.type_distances(queries[qi]), ref, rtol=TOL, atol=TOL)
    ref_d = w.as_array() @ ref
    got = index.knn(queries[qi], w, k)
    late = _late(queries[qi], scenes, sim)
    assert np.array_equal(index.mismatch(queries[qi]), late)
    _assert_same_ranking(got, ref_d, k, late)
    # pruning is exact: the k-NN is a stable sort of the index's own distances, bit for bit
    d = index.distances(queries[qi], w)
    np.testing.assert_allclose(d, ref_d, rtol=TOL, atol=TOL)
    order = np.lexsort((np.arange(len(d)), d, late))[:k]
    assert [n.index for n in got] == order.tolist()
    assert [n.distance for n in got] == d[order].tolist()


def test_ties_go_to_the_case_stored_first(
    real: tuple[list[Scene], list[Command], list[Scene]], indexes: dict[Similarity, CaseIndex]
) -> None:
    scenes, _, _ = real
    step = BASE_SIZE // DUPLICATES
    for sim in SIMS:
        for j in range(3):
            original = j * step
            copy = BASE_SIZE + j
            assert scenes[copy] is scenes[original]
            # every case at distance 0 (the copy, and any identical see nearby) ties: by index
            ref = knn_reference(scenes[original], scenes, Weights.equal(), len(scenes), sim)
            zero = [n.index for n in ref if n.distance == 0.0]
            assert copy in zero and zero == sorted(zero)
            got = indexes[sim].knn(scenes[original], Weights.equal(), len(zero) + 1)
            assert [n.index for n in got[:-1]] == zero
            assert all(abs(n.distance) <= TOL for n in got[:-1]), (sim, got)
            assert got[-1].distance > TOL


def test_zero_weight_types_are_skipped_without_changing_the_answer(
    real: tuple[list[Scene], list[Command], list[Scene]], indexes: dict[Similarity, CaseIndex]
) -> None:
    _, _, queries = real
    # without presence ranking: every case is in the running (presence admits fewer first)
    index = indexes[Similarity(**PLAIN)]
    w = Weights.of([1, 1, 0, 1, 1, 1, 1])
    full = index.type_distances(queries[0])
    d = index.distances(queries[0], w)
    np.testing.assert_allclose(d, w.as_array() @ full, rtol=1e-12, atol=1e-12)
    _, stats = index.knn_profile(queries[0], w, 1)
    assert ObjectType.FLAG not in {t for t, _ in stats}
    assert stats[0][0] is EVAL_ORDER[0]
    # the first block has no threshold to beat, so it all gets the first term; after it the
    # bounds drop cases before their terms are computed
    assert min(len(index), BLOCK) <= stats[0][1] <= len(index)
    live = [n for _, n in stats]
    assert live == sorted(live, reverse=True)
    assert stats[-1][1] < len(index)  # and most never get to the last
    # rows not asked for stay 0; rows asked for are the same as in the full matrix
    part = index.type_distances(queries[0], [ObjectType.BALL, ObjectType.OPPONENT])
    assert np.array_equal(part[[0, 5]], full[[0, 5]])
    assert not part[[1, 2, 3, 4, 6]].any()


def test_the_numpy_index_agrees(
    real: tuple[list[Scene], list[Command], list[Scene]], indexes: dict[Similarity, CaseIndex]
) -> None:
    scenes, actions, queries = real
    sims = (Similarity(), Similarity(form=Form.SUMMED), Similarity(**PLAIN))
    for sim in (*sims, Similarity(pair=PairCost.SENSOR)):
        plain = NumpyIndex.build(scenes, actions, sim)
        index = indexes.get(sim) or CaseIndex.build(scenes, actions, sim)
        for q in queries[:3]:
            np.testing.assert_allclose(
                index.type_distances(q), plain.type_distances(q), rtol=TOL, atol=TOL
            )
            w = Weights.equal()
            _assert_same_ranking(plain.knn(q, w, 5), index.distances(q, w), 5, index.mismatch(q))


def test_arrays_round_trip(
    real: tuple[list[Scene], list[Command], list[Scene]], indexes: dict[Similarity, CaseIndex]
) -> None:
    _, actions, queries = real
    index = indexes[Similarity()]
    arrays = index.to_arrays()
    assert set(arrays) == {*ARRAY_NAMES, "grid"}
    assert bool(arrays["grid"])  # real scenes are on the server's grid: 4 bytes an object
    assert index.nbytes < 200 * len(index)
    loaded = CaseIndex.from_arrays({k: v.copy() for k, v in arrays.items()}, actions)
    for q in queries[:3]:
        assert np.array_equal(loaded.type_distances(q), index.type_distances(q))
        assert loaded.knn(q, Weights.equal(), 5) == index.knn(q, Weights.equal(), 5)
    assert loaded.kind_names == index.kind_names
    assert np.array_equal(loaded.kinds, index.kinds)
    broken = dict(arrays)
    broken["flag_code"] = arrays["flag_code"][:-1]
    with pytest.raises(ValueError, match="disagree"):
        CaseIndex.from_arrays(broken, actions)
    with pytest.raises(ValueError, match="missing"):
        CaseIndex.from_arrays({"counts": arrays["counts"]}, actions)
    with pytest.raises(ValueError, match="one action per case"):
        CaseIndex.from_arrays(arrays, actions[:-1])


# -- made-up scenes: off the grid, edge cases, ties between players ---------------------------

_FLAG_NAMES = sorted(FLAGS)


def _obj(t: ObjectType, name: str, r: float, a: float) -> SeenObject:
    return SeenObject(t, name, r, a)


@st.composite
def scenes_st(draw: st.DrawFn, grid: bool) -> Scene:
    """Scenes with a few of everything; positions on the server's grid or anywhere, and players
    often stacked at one position (ties for the greedy matching)."""
    dist = st.integers(1, 600).map(lambda r: r / 10.0) if grid else st.floats(0.05, 60.0)
    dirs = st.integers(-90, 90).map(float) if grid else st.floats(-90.0, 90.0)
    # the ball often near kicking reach, on both sides of it, where presence's rule changes
    reach = (
        st.integers(1, 15).map(lambda r: r / 10.0)
        if grid
        else st.one_of(st.just(KICKABLE_DISTANCE), st.floats(0.05, 1.5))
    )
    objs: list[SeenObject] = []
    if draw(st.booleans()):
        objs.append(_obj(ObjectType.BALL, "b", draw(st.one_of(reach, dist)), draw(dirs)))
    for name in draw(st.lists(st.sampled_from(["g l", "g r", "l l", "l r", "l t", "l b"]))):
        t = ObjectType.GOAL if name.startswith("g") else ObjectType.LINE
        objs.append(_obj(t, name, draw(dist), draw(dirs)))
    for name in draw(st.lists(st.sampled_from(_FLAG_NAMES), max_size=12)):
        objs.append(_obj(ObjectType.FLAG, name, draw(dist), draw(dirs)))
    for t in (ObjectType.TEAMMATE, ObjectType.OPPONENT, ObjectType.UNKNOWN):
        spots = draw(st.lists(st.tuples(dist, dirs), min_size=1, max_size=3))
        for _ in range(draw(st.integers(0, 5))):
            r, a = draw(st.sampled_from(spots))
            objs.append(_obj(t, "p", r, a))
    return Scene(0, tuple(draw(st.permutations(objs))))


@pytest.mark.parametrize("grid", [True, False], ids=["grid", "off-grid"])
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_index_equals_reference_on_made_up_scenes(grid: bool, data: st.DataObject) -> None:
    base = data.draw(st.lists(scenes_st(grid), min_size=1, max_size=12), label="base")
    query = data.draw(scenes_st(grid), label="query")
    sim = data.draw(
        st.builds(
            Similarity,
            form=st.sampled_from(Form),
            matching=st.sampled_from(Matching),
            penalty=st.sampled_from([0.0, 1.0, 10.0]),
            falloff=st.sampled_from([0.0, 0.5, 1.0, 7.0]),
            pair=st.sampled_from(PairCost),
            presence=st.sampled_from(Presence),
        ),
        label="similarity",
    )
    index = CaseIndex.build(base, [Command("dash", (50.0,))] * len(base), sim)
    ref = np.array([type_distances(query, s, sim) for s in base]).T
    if sim.matching is Matching.OPTIMAL and sim.form is not Form.SUMMED:
        # an optimal matching is unique in cost, not in how many pairs it makes, and the bounded
        # and matched forms divide by that count; compare only where the optimum has one
        assume(_optimum_is_unambiguous(query, base, sim))
    np.testing.assert_allclose(index.type_distances(query), ref, rtol=1e-7, atol=1e-7)
    w = Weights.of(data.draw(weights_st, label="weights"))
    _assert_same_ranking(index.knn(query, w, 3), w.as_array() @ ref, 3, _late(query, base, sim))
    assert index.grid == grid or not grid


def _optimum_is_unambiguous(query: Scene, base: list[Scene], sim: Similarity) -> bool:
    # a pair whose cost equals leaving both unmatched makes two optima with different counts
    for case in base:
        for t in (ObjectType.TEAMMATE, ObjectType.OPPONENT, ObjectType.UNKNOWN):
            for a in query.of_type(t):
                for b in case.of_type(t):
                    d = math.hypot(a.x - b.x, a.y - b.y)
                    gap = sim.pair_cost(d, a.distance or 0.0, b.distance or 0.0)
                    gap -= sim.unmatched_cost(a.distance or 0.0)
                    gap -= sim.unmatched_cost(b.distance or 0.0)
                    if abs(gap) < 1e-9:
                        return False
    return True


def test_off_grid_scenes_use_the_position_table() -> None:
    s = Scene(0, (_obj(ObjectType.BALL, "b", 1.234, 5.5), _obj(ObjectType.TEAMMATE, "p", 3.0, 0)))
    index = CaseIndex.build([s], [Command("turn", (10.0,))])
    assert not index.grid
    assert len(index.to_arrays()["positions"]) == 2
    assert index.knn(s, Weights.equal(), 1) == [Neighbour(0, 0.0)]


def test_edge_cases() -> None:
    empty = Scene(0, ())
    players = parse_see('(see 0 ((p "A" 1) 5 0) ((p "B" 2) 7 10) ((p) 20 -5))', "A")
    ball = parse_see("(see 0 ((b) 5 0) ((f c) 10 20) ((l b) 30 -40))")
    base = [empty, players, ball]
    acts = [Command("dash", (10.0,)), Command("turn", (5.0,)), Command("kick", (50.0, 0.0))]
    for sim in SIMS:
        index = CaseIndex.build(base, acts, sim)
        for q in (*base, parse_see("(see 0 ((F) 1 0) ((G) 2 3) ((f c) 4))")):
            ref = np.array([type_distances(q, s, sim) for s in base]).T
            np.testing.assert_allclose(index.type_distances(q), ref, rtol=TOL, atol=TOL)
        # an empty scene is at distance 0 from another empty one
        assert index.knn(empty, Weights.equal(), 1) == [Neighbour(0, 0.0)]
        # k beyond the case base gives every case, in order
        got = index.knn(players, Weights.equal(), 10)
        assert sorted(n.index for n in got) == [0, 1, 2]
        assert got[0] == Neighbour(1, 0.0)
        assert [n.distance for n in got] == sorted(n.distance for n in got)
        # a large k takes the full-scan path: the same answer
        assert index.knn(players, Weights.equal(), 100) == got
    one = CaseIndex.build([ball], [acts[2]])
    assert len(one) == 1
    assert one.knn(players, Weights.of([0, 0, 0, 0, 1, 0, 0]), 3)[0].index == 0
    assert one.kind_names == ["kick"]
    nobody = CaseIndex.build([], [])
    assert len(nobody) == 0
    assert nobody.knn(players, Weights.equal(), 1) == []
    assert nobody.type_distances(players).shape == (len(OBJECT_TYPES), 0)
    with pytest.raises(ValueError, match="k must be"):
        one.knn(players, Weights.equal(), 0)
    with pytest.raises(ValueError, match="one action per scene"):
        CaseIndex.build([ball], [])


def test_unknown_names_are_refused_in_the_base_and_unmatched_in_a_query() -> None:
    odd = Scene(0, (_obj(ObjectType.FLAG, "f nowhere", 5.0, 0.0),))
    with pytest.raises(ValueError, match="unknown flag"):
        CaseIndex.build([odd], [Command("dash", (1.0,))])
    ball = parse_see("(see 0 ((b) 5 0) ((f c) 10 20))")
    index = CaseIndex.build([ball], [Command("dash", (1.0,))])
    ref = type_distances(odd, ball, index.similarity)
    np.testing.assert_allclose(index.type_distances(odd)[:, 0], ref, rtol=TOL, atol=TOL)


# -- the bounds the k-NN prunes with --------------------------------------------------------

SIMILARITIES_ST = st.builds(
    Similarity,
    form=st.sampled_from(Form),
    matching=st.just(Matching.GREEDY),
    penalty=st.sampled_from([0.0, 1.0, 10.0]),
    falloff=st.sampled_from([0.0, 0.5, 1.0, 7.0]),
    pair=st.sampled_from(PairCost),
    presence=st.sampled_from(Presence),
)


@st.composite
def far_scenes_st(draw: st.DrawFn, grid: bool) -> Scene:
    """Like scenes_st, but players may be beyond the player bound's last range bin (127.5 m)."""
    scene = draw(scenes_st(grid))
    if draw(st.booleans()):
        r = draw(st.integers(1270, 2000)) / 10.0 if grid else draw(st.floats(120.0, 200.0))
        t = draw(st.sampled_from([ObjectType.TEAMMATE, ObjectType.OPPONENT, ObjectType.UNKNOWN]))
        scene = Scene(0, (*scene.objects, _obj(t, "p", r, 0.0)))
    return scene


@pytest.mark.parametrize("grid", [True, False], ids=["grid", "off-grid"])
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_lower_bounds_never_exceed_the_terms(grid: bool, data: st.DataObject) -> None:
    base = data.draw(st.lists(far_scenes_st(grid), min_size=1, max_size=12), label="base")
    query = data.draw(far_scenes_st(grid), label="query")
    sim = data.draw(SIMILARITIES_ST, label="similarity")
    index = CaseIndex.build(base, [Command("dash", (50.0,))] * len(base), sim)
    bounds = index.lower_bounds(query)
    terms = index.type_distances(query)
    assert bounds.shape == terms.shape
    assert (bounds >= 0).all()
    assert (bounds <= terms).all(), np.argwhere(bounds > terms)
    # the bounds the kernel keeps for itself: named types other than the ball have none
    assert not bounds[[ObjectType.GOAL, ObjectType.FLAG, ObjectType.LINE]].any()
    _assert_groups_bound_their_cases(index, query, bounds)


_DENSE = [ObjectType.GOAL, ObjectType.LINE]  # their group bounds bound the terms themselves


def _assert_groups_bound_their_cases(index: CaseIndex, query: Scene, bounds: np.ndarray) -> None:
    groups = index.group_lower_bounds(query)
    assert groups.shape == (len(OBJECT_TYPES), -(-len(index) // GROUP))
    assert (groups >= 0).all()
    per_case = bounds.copy()
    per_case[_DENSE] = index.type_distances(query, _DENSE)[_DENSE]
    for g in range(groups.shape[1]):
        cases = per_case[:, g * GROUP : (g + 1) * GROUP]
        assert (groups[:, g] <= cases.min(axis=1)).all(), (g, groups[:, g], cases)


def test_lower_bounds_on_real_scenes(
    real: tuple[list[Scene], list[Command], list[Scene]], indexes: dict[Similarity, CaseIndex]
) -> None:
    _, _, queries = real
    for sim, index in indexes.items():
        for q in queries[:10]:
            bounds, terms = index.lower_bounds(q), index.type_distances(q)
            assert (bounds <= terms).all()
            _assert_groups_bound_their_cases(index, q, bounds)
            if sim.matching is Matching.OPTIMAL:  # no player bound: any pairing may be optimal
                assert not bounds[4:].any()
            elif sim.form is Form.BOUNDED:  # and where there is one, it does some work
                assert bounds[4:].mean() > 0.2 * terms[4:].mean()
            if sim.form is Form.BOUNDED:  # the goals' and lines' group bounds do some work too
                groups = index.group_lower_bounds(q)[_DENSE]
                assert groups.mean() > 0.2 * terms[_DENSE].mean()


@pytest.mark.parametrize("grid", [True, False], ids=["grid", "off-grid"])
@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_knn_across_blocks_equals_a_full_scan(grid: bool, data: st.DataObject) -> None:
    # the bounds only act once a block has set a threshold: a base of several blocks, made of
    # copies (exact ties, to the copy stored first) and of a few scenes only one block holds
    scenes = data.draw(st.lists(far_scenes_st(grid), min_size=2, max_size=8), label="scenes")
    copies = 2 * BLOCK // len(scenes) + 1
    extra = data.draw(st.lists(far_scenes_st(grid), max_size=4), label="extra")
    base = scenes * copies + extra
    query = data.draw(st.one_of(st.sampled_from(base), far_scenes_st(grid)), label="query")
    sim = data.draw(SIMILARITIES_ST, label="similarity")
    index = CaseIndex.build(base, [Command("dash", (50.0,))] * len(base), sim)
    w = Weights.of(data.draw(weights_st, label="weights"))
    k = data.draw(st.sampled_from([1, 2, 5, 20]), label="k")
    d = index.distances(query, w)
    order = np.lexsort((np.arange(len(d)), d, _late(query, base, sim)))[:k]
    got = index.knn(query, w, k)
    assert [n.index for n in got] == order.tolist()
    assert [n.distance for n in got] == d[order].tolist()
    distinct = scenes + extra
    ref = np.array([type_distances(query, s, sim) for s in distinct]).T
    ref_d = w.as_array() @ ref
    tiled = np.concatenate([np.tile(ref_d[: len(scenes)], copies), ref_d[len(scenes) :]])
    np.testing.assert_allclose(d, tiled, rtol=1e-7, atol=1e-7)


def test_the_index_tells_a_far_ball_slightly_off_centre_from_one_straight_ahead() -> None:
    # issue 15: under CAPPED both cases' ball terms sit at the cap 30 m away and the goal picks
    # the case with the ball straight ahead (a dash); UNRANKED, the default, the ball decides
    q = parse_see("(see 0 ((b) 30 3) ((g r) 40 10))")
    ahead = parse_see("(see 0 ((b) 30 0) ((g r) 40 10))")
    aside = parse_see("(see 0 ((b) 30.5 3) ((g r) 40 14))")
    actions = [Command("dash", (100.0,)), Command("turn", (3.0,))]
    w = Weights.of([0.6, 0.4, 0, 0, 0, 0, 0])
    capped = CaseIndex.build([ahead, aside], actions, Similarity(pair=PairCost.CAPPED))
    assert capped.knn(q, w, 1)[0].index == 0
    assert CaseIndex.build([ahead, aside], actions).knn(q, w, 1)[0].index == 1
