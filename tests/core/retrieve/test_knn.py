"""The reference k-NN: ties and k."""

from __future__ import annotations

import pytest

from understudy.protocol import parse_see
from understudy.retrieve.knn import knn_reference
from understudy.retrieve.similarity import PairCost, Similarity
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
    plain = Similarity(pair=PairCost.PLAIN, presence=False)
    assert [n.index for n in knn_reference(q, [no_goal, kick], Weights.equal(), 2, plain)] == [0, 1]
    nb = knn_reference(q, [no_goal, kick], Weights.equal(), 2, Similarity())
    assert [n.index for n in nb] == [1, 0]
    # and only when none agrees do the others come in, nearest first
    assert [n.index for n in knn_reference(q, [no_goal], Weights.equal(), 1)] == [0]
