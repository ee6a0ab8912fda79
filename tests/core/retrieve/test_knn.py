"""k-NN and action selection: ties, votes and parameters."""

from __future__ import annotations

import pytest

from understudy.protocol import Command, parse_see
from understudy.retrieve.knn import Neighbour, Selection, knn_reference, select_action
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


def test_vote_tie_goes_to_the_closest_kind() -> None:
    acts = [
        Command("turn", (10.0,)),
        Command("dash", (50.0,)),
        Command("dash", (30.0,)),
        Command("turn", (20.0,)),
    ]
    nb = [Neighbour(i, 0.1 * i) for i in range(4)]
    assert select_action(nb, acts).kind == "turn"
    assert select_action(nb, acts, Selection.MEAN) == Command("turn", (15.0,))


def test_mean_ignores_neighbours_of_another_shape() -> None:
    acts = [Command("dash", (50.0,)), Command("dash", (30.0, 90.0)), Command("dash", (70.0,))]
    nb = [Neighbour(i, 0.1 * i) for i in range(3)]
    assert select_action(nb, acts, Selection.MEAN) == Command("dash", (60.0,))


def test_no_neighbours_is_an_error() -> None:
    with pytest.raises(ValueError):
        select_action([], [])
