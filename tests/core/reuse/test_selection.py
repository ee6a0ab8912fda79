"""Action selection: votes and parameters."""

from __future__ import annotations

import pytest

from understudy.protocol import Command
from understudy.retrieve.knn import Neighbour
from understudy.reuse.selection import Selection, select_action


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
