"""The reference k-NN: ties and k."""

from __future__ import annotations

import pytest

from understudy.protocol import parse_see
from understudy.retrieve.knn import knn_reference
from understudy.retrieve.similarity import PairCost, Presence, Similarity
from understudy.retrieve.weights import Weights


def test_ties_go_to_the_case_stored_first() -> None:
    s = parse_see("(see 0 ((b) 5 0))")
    other = parse_see("(see 0 ((b) 9 0))")
    nb = knn_reference(s, [other, s, s, s], Weights.equal(), 2)
    assert [n.index for n in nb] == [1, 2]
    assert nb[0].distance == 0.0


def test_k_larger_than_the_base_gives_the_whole_base() -> None:
    s = parse_see("(see 0 ((b) 5 0))")
    assert len(knn_reference(s, [s, s], Weights.equal(), 5)) == 2
    with pytest.raises(ValueError):
        knn_reference(s, [s], Weights.equal(), 0)


def test_cases_that_differ_in_presence_rank_after_the_others() -> None:
    # near the ball with the goal in view: a case that sees no goal is nearer by distance (a
    # far goal missing costs little), yet every case that sees both ranks before it
    q = parse_see("(see 0 ((b) 0.5 0) ((g r) 30 0))")
    no_goal = parse_see("(see 0 ((b) 0.5 0))")
    kick = parse_see("(see 0 ((b) 0.7 5) ((g r) 20 30))")
    plain = Similarity(pair=PairCost.PLAIN, presence=Presence.NONE)
    assert [n.index for n in knn_reference(q, [no_goal, kick], Weights.equal(), 2, plain)] == [0, 1]
    nb = knn_reference(q, [no_goal, kick], Weights.equal(), 2, Similarity())
    assert [n.index for n in nb] == [1, 0]
    # and only when none agrees do the others come in, nearest first
    assert [n.index for n in knn_reference(q, [no_goal], Weights.equal(), 1)] == [0]


def _first(query: str, cases: list[str], rule: Presence) -> int:
    base = [parse_see(c) for c in cases]
    return knn_reference(parse_see(query), base, Weights.equal(), 1, Similarity(presence=rule))[
        0
    ].index


def test_at_ball_the_goals_count_only_with_the_ball_within_kicking_reach() -> None:
    # each case sees the ball where the query does; the goal's case 60 degrees off
    near, far = "(see 0 ((b) 0.8 0) ((g r) 30 0))", "(see 0 ((b) 12 0) ((g r) 30 0))"
    near_cases = ["(see 0 ((b) 0.8 0))", "(see 0 ((b) 0.8 60) ((g r) 30 0))"]
    far_cases = ["(see 0 ((b) 12 0))", "(see 0 ((b) 12 60) ((g r) 30 0))"]
    # by distance alone the case without the goal but with the ball in place is nearer
    assert _first(near, near_cases, Presence.NONE) == 0
    assert _first(far, far_cases, Presence.NONE) == 0
    # within reach the goal's presence ranks first, under either rule
    assert _first(near, near_cases, Presence.AT_BALL) == 1
    assert _first(near, near_cases, Presence.ALL) == 1
    # far from the ball only the ball's presence does under at_ball: the nearer ball wins
    assert _first(far, far_cases, Presence.AT_BALL) == 0
    assert _first(far, far_cases, Presence.ALL) == 1
    # the server's reach, 1.085 m, is within it; the ball's presence always counts
    at_reach = "(see 0 ((b) 1.085 0) ((g r) 30 0))"
    assert (
        _first(
            at_reach,
            ["(see 0 ((b) 1.085 0))", "(see 0 ((b) 1.085 60) ((g r) 30 0))"],
            Presence.AT_BALL,
        )
        == 1
    )
    assert _first(far, ["(see 0 ((g r) 30 0))", "(see 0 ((b) 40 90))"], Presence.AT_BALL) == 1
