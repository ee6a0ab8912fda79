"""The reference similarity: its forms, matchings and penalty behave as documented."""

from __future__ import annotations

import math

import numpy as np
import pytest

from understudy.protocol import Command, parse_see
from understudy.retrieve.index import CaseIndex
from understudy.retrieve.similarity import (
    Form,
    Matching,
    PairCost,
    Presence,
    Similarity,
    greedy_pairs,
    optimal_pairs,
    presence,
    scene_distance,
    type_distances,
)
from understudy.retrieve.weights import Weights
from understudy.soccer.scene import ObjectType

# the forms with the plain pair cost, as the paper and the module's first table have them
SUMMED = Similarity(form=Form.SUMMED, penalty=10.0, falloff=1.0, pair=PairCost.PLAIN)
BOUNDED = Similarity(form=Form.BOUNDED, falloff=1.0, pair=PairCost.PLAIN)


def test_identical_scenes_are_at_distance_zero() -> None:
    s = parse_see('(see 0 ((b) 5 10) ((g r) 30 -5) ((f c) 20 3) ((p "A" 1) 4 40) ((p) 9 -9))', "A")
    for sim in (SUMMED, BOUNDED, Similarity(matching=Matching.OPTIMAL)):
        assert np.allclose(type_distances(s, s, sim), 0.0)


def test_named_objects_match_by_name() -> None:
    a = parse_see("(see 0 ((f c) 10 0) ((f c t) 10 90))")
    b = parse_see("(see 0 ((f c) 10 90) ((f c t) 10 0))")
    d = type_distances(a, b, SUMMED)
    # each flag moved from one direction to the other: two chords of a 90 degree turn
    assert d[ObjectType.FLAG] == pytest.approx(2 * 10 * math.sqrt(2))


def test_summed_penalty_falls_with_distance() -> None:
    empty = parse_see("(see 0)")
    near = parse_see("(see 0 ((b) 1 0))")
    far = parse_see("(see 0 ((b) 30 0))")
    d_near = type_distances(near, empty, SUMMED)[ObjectType.BALL]
    d_far = type_distances(far, empty, SUMMED)[ObjectType.BALL]
    assert d_near == pytest.approx(10 / 2)
    assert d_far == pytest.approx(10 / 31)
    assert type_distances(empty, near, SUMMED)[ObjectType.BALL] == pytest.approx(d_near)


def test_bounded_terms_lie_in_unit_interval() -> None:
    a = parse_see(
        '(see 0 ((b) 1 0) ((f c) 3 3) ((f l t) 50 20) ((p "A" 2) 3 4) ((p "B" 1) 8 2))', "A"
    )
    b = parse_see('(see 0 ((f c) 60 -40) ((g l) 9 9) ((p "B" 1) 30 20) ((p "B" 3) 1 1))', "A")
    d = type_distances(a, b, BOUNDED)
    assert np.all(d >= 0) and np.all(d <= 1)
    # the ball is missing close by in b: nearly the whole penalty
    assert d[ObjectType.BALL] == pytest.approx(1 - (1 - 1 / (1 + 1)))


def test_bounded_falloff_zero_counts_unmatched_as_zero_similarity() -> None:
    a = parse_see("(see 0 ((b) 40 0) ((f c) 10 0))")
    b = parse_see("(see 0 ((f c) 10 0))")
    d = type_distances(a, b, Similarity(form=Form.BOUNDED, falloff=0.0))
    assert d[ObjectType.BALL] == 1.0
    assert d[ObjectType.FLAG] == 0.0


def test_greedy_takes_nearest_to_the_viewer_first() -> None:
    a = list(parse_see("(see 0 ((p) 10 0) ((p) 5 0))").objects)
    b = list(parse_see("(see 0 ((p) 7 0) ((p) 30 0))").objects)
    # a's nearer player (index 1, at 5 m) is matched first and takes b's player at 7 m
    assert greedy_pairs(a, b) == [(1, 0), (0, 1)]


def test_greedy_breaks_ties_by_order() -> None:
    a = list(parse_see("(see 0 ((p) 5 0))").objects)
    b = list(parse_see("(see 0 ((p) 5 10) ((p) 5 -10))").objects)
    assert greedy_pairs(a, b) == [(0, 0)]


def test_optimal_never_costs_more_than_greedy() -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):

        def scene() -> str:
            n = int(rng.integers(0, 6))
            return (
                "(see 0 "
                + " ".join(
                    f"((p) {rng.uniform(1, 40):.1f} {int(rng.integers(-45, 45))})" for _ in range(n)
                )
                + ")"
            )

        a, b = parse_see(scene()), parse_see(scene())
        for form in Form:
            g = type_distances(a, b, Similarity(form=form, matching=Matching.GREEDY))
            o = type_distances(a, b, Similarity(form=form, matching=Matching.OPTIMAL))
            if form is Form.SUMMED:
                assert o[ObjectType.UNKNOWN] <= g[ObjectType.UNKNOWN] + 1e-9


def test_optimal_leaves_far_pairs_unmatched_when_cheaper() -> None:
    a = list(parse_see("(see 0 ((p) 40 -40))").objects)
    b = list(parse_see("(see 0 ((p) 40 40))").objects)
    sim = SUMMED
    assert optimal_pairs(a, b, sim) == []  # two tiny penalties beat a 51 m pair
    assert greedy_pairs(a, b) == [(0, 0)]


def test_teammates_and_opponents_are_separate_types() -> None:
    a = parse_see('(see 0 ((p "A" 1) 5 0))', "A")
    b = parse_see('(see 0 ((p "B" 1) 5 0))', "A")
    d = type_distances(a, b, SUMMED)
    assert d[ObjectType.TEAMMATE] > 0 and d[ObjectType.OPPONENT] > 0


def test_scene_distance_is_the_weighted_sum() -> None:
    a = parse_see("(see 0 ((b) 5 0) ((f c) 10 5))")
    b = parse_see("(see 0 ((b) 6 2) ((f c) 12 0))")
    w = np.array([0.5, 0, 0.5, 0, 0, 0, 0])
    assert scene_distance(a, b, w, BOUNDED) == pytest.approx(
        float(w @ type_distances(a, b, BOUNDED))
    )


def test_unnamed_close_objects_and_direction_only_objects_take_no_part() -> None:
    a = parse_see("(see 0 ((F) 1 170) ((G) 1 -170) ((b) 40))")
    b = parse_see("(see 0)")
    assert np.allclose(type_distances(a, b, SUMMED), 0.0)


def test_settings_refuse_nonsense() -> None:
    with pytest.raises(ValueError):
        Similarity(penalty=-1)
    with pytest.raises(ValueError):
        Similarity(falloff=math.nan)
    with pytest.raises(ValueError, match="pair must be one of"):
        Similarity(pair="huge")  # type: ignore[arg-type]
    # settings read back from JSON are plain strings: they become the enums
    sim = Similarity(form="summed", pair="plain")  # type: ignore[arg-type]
    assert sim.form is Form.SUMMED and sim.pair is PairCost.PLAIN


def test_a_capped_pair_never_costs_more_than_leaving_its_objects_unmatched() -> None:
    # a ball 40 m off in a case where the query sees it at 50 m: the plain cost is nearly 1,
    # the capped one the mean of the two unmatched costs, as if it were missing from both
    q = parse_see("(see 0 ((b) 50 0))")
    c = parse_see("(see 0 ((b) 10 0))")
    plain = Similarity(pair=PairCost.PLAIN)
    capped = Similarity(pair=PairCost.CAPPED)
    u = capped.unmatched_cost
    assert type_distances(q, c, plain)[ObjectType.BALL] == pytest.approx(40 / 41)
    assert type_distances(q, c, capped)[ObjectType.BALL] == pytest.approx((u(50) + u(10)) / 2)
    # a near pair costs what it did
    near = parse_see("(see 0 ((b) 10.5 0))")
    assert type_distances(near, c, capped)[ObjectType.BALL] == pytest.approx(0.5 / 1.5)
    summed = Similarity(form=Form.SUMMED, pair=PairCost.CAPPED)
    assert summed.pair_cost(40.0, 50.0, 10.0) == pytest.approx(
        (summed.unmatched_cost(50) + summed.unmatched_cost(10)) / 2
    )


def test_unranked_leaves_the_ball_uncapped_where_presence_ranks_by_it() -> None:
    # no case without the ball competes with one that sees it, so a cap on the ball would only
    # flatten its term (issue 15); the goals keep theirs. The default, SENSOR, caps as it does
    q = parse_see("(see 0 ((b) 50 0) ((g r) 50 0))")
    c = parse_see("(see 0 ((b) 10 0) ((g r) 10 0))")
    sim = Similarity(pair=PairCost.UNRANKED)
    assert Similarity().pair is PairCost.SENSOR
    assert not sim.capped(ObjectType.BALL) and sim.capped(ObjectType.GOAL)
    assert all(Similarity().capped(t) == sim.capped(t) for t in ObjectType)
    u = sim.unmatched_cost
    terms = type_distances(q, c, sim)
    assert terms[ObjectType.BALL] == pytest.approx(40 / 41)
    assert terms[ObjectType.GOAL] == pytest.approx((u(50) + u(10)) / 2)
    # without presence ranking the ball is capped like the rest, as under CAPPED
    unranked = Similarity(presence=Presence.NONE)
    assert unranked.capped(ObjectType.BALL)
    capped = Similarity(pair=PairCost.CAPPED)
    assert type_distances(q, c, unranked)[ObjectType.BALL] == pytest.approx((u(50) + u(10)) / 2)
    assert np.array_equal(type_distances(q, c, unranked), type_distances(q, c, capped))


def test_unranked_tells_a_far_ball_slightly_off_centre_from_one_straight_ahead() -> None:
    # the ball 30 m away, 3 degrees off: a case with it straight ahead (1.6 m off) and one with
    # it at 3 degrees and 0.5 m nearer; both beyond the cap at that range, so under CAPPED the
    # goal decides and the one straight ahead wins; the ball's own term picks the other
    q = parse_see("(see 0 ((b) 30 3) ((g r) 40 10))")
    ahead = parse_see("(see 0 ((b) 30 0) ((g r) 40 10))")
    aside = parse_see("(see 0 ((b) 30.5 3) ((g r) 40 14))")
    w = [0.6, 0.4, 0, 0, 0, 0, 0]
    capped = Similarity(pair=PairCost.CAPPED)
    assert scene_distance(q, ahead, w, capped) < scene_distance(q, aside, w, capped)
    assert scene_distance(q, aside, w) < scene_distance(q, ahead, w)


def test_presence_codes_the_ball_and_the_goals() -> None:
    assert presence(parse_see("(see 0 ((f c) 5 0) ((l b) 9 9))")) == 0
    assert presence(parse_see("(see 0 ((b) 5 0))")) == 1
    assert presence(parse_see("(see 0 ((g l) 5 0) ((b) 2 0))")) == 3
    assert presence(parse_see("(see 0 ((g r) 5 0))")) == 4
    # a ball seen without a distance is not seen, as everywhere in the similarity
    assert presence(parse_see("(see 0 ((b) 0) ((g r) 5 0))")) == 4


def test_sensor_weighs_a_far_ball_s_direction_as_the_server_resolves_it() -> None:
    # the ball 20 m away at 3 degrees (Krislet turns): a turn case with it at 3 degrees but 18 m,
    # one range step of the server's nearer (about 2 m there), and a dash case with it straight
    # ahead at 20 m (1 m across, three direction steps). In x, y the dash case is nearer; at the
    # server's resolution three direction steps weigh more than one range step
    q = parse_see("(see 0 ((b) 20 3))")
    turn = parse_see("(see 0 ((b) 18 3))")
    dash = parse_see("(see 0 ((b) 20 0))")
    w = [1, 0, 0, 0, 0, 0, 0]
    sensor = Similarity(pair=PairCost.SENSOR)
    xy = Similarity(pair=PairCost.UNRANKED)
    assert scene_distance(q, dash, w, xy) < scene_distance(q, turn, w, xy)
    assert scene_distance(q, turn, w, sensor) < scene_distance(q, dash, w, sensor)
    index = CaseIndex.build(
        [dash, turn], [Command("dash", (100.0,)), Command("turn", (3.0,))], sensor
    )
    assert [n.index for n in index.knn(q, Weights.of(w), 2)] == [1, 0]


def test_sensor_is_the_x_y_distance_within_reach_and_only_changes_the_ball() -> None:
    # within reach both of the server's steps are its 0.1 m: the ball's gap is the x, y one;
    # the goals, flags and players are compared as under UNRANKED wherever they are
    q = parse_see('(see 0 ((b) 0.8 30) ((g r) 30 3) ((f c) 20 10) ((p "A" 2) 20 3))', "A")
    c = parse_see('(see 0 ((b) 0.6 -20) ((g r) 20 0) ((f c) 25 14) ((p "A" 3) 18 0))', "A")
    assert np.allclose(
        type_distances(q, c, Similarity(pair=PairCost.SENSOR)),
        type_distances(q, c, Similarity(pair=PairCost.UNRANKED)),
    )
    assert Similarity(pair=PairCost.SENSOR).capped(ObjectType.GOAL)
    assert not Similarity(pair=PairCost.SENSOR).capped(ObjectType.BALL)
