"""Action selection: votes and parameters."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import given
from hypothesis import strategies as st

from understudy.protocol import Command
from understudy.retrieve.knn import Neighbour
from understudy.reuse.selection import (
    NeckReuse,
    Selection,
    Vote,
    adapt_extras,
    answer_case,
    select_action,
    vote_weights,
)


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


def test_the_extras_are_the_nearest_case_of_the_chosen_kind() -> None:
    actions = [Command("dash", (50.0,)), Command("turn", (30.0,)), Command("turn", (10.0,))]
    nb = [Neighbour(0, 0.1), Neighbour(2, 0.2), Neighbour(1, 0.3)]
    assert answer_case(nb, actions, Command("turn", (12.0,))) == 2
    assert answer_case(nb, actions, Command("kick", (50.0, 0.0))) == 0  # none of its kind
    assert answer_case([], actions, Command("turn", (12.0,))) is None


def test_an_aimed_turn_neck_aims_where_the_case_looked() -> None:
    neck, view = Command("turn_neck", (40.0,)), Command("change_view", ("wide",))
    aimed = NeckReuse.AIMED
    # the case's head at 30 turned 40 to look at 70; a head at -20 turns 90 to look there too
    assert adapt_extras([neck, view], 30.0, -20.0, aimed) == (Command("turn_neck", (90.0,)), view)
    # past the neck's stop (90) it aims at the stop
    assert adapt_extras([neck], 80.0, 0.0, aimed) == (Command("turn_neck", (90.0,)),)
    # a head angle not known: the case's moment as it is
    assert adapt_extras([neck, view], None, 10.0, aimed) == (neck, view)
    assert adapt_extras([neck], 30.0, None, aimed) == (neck,)


def test_a_turn_neck_is_reused_verbatim_by_default() -> None:
    hold, view = Command("turn_neck", (0.0,)), Command("change_view", ("wide",))
    # a hold stays a hold whatever the two heads: aimed, it would turn the head to the case's
    assert adapt_extras([hold, view], 30.0, -20.0) == (hold, view)
    assert adapt_extras([hold], 30.0, -20.0, NeckReuse.AIMED) == (Command("turn_neck", (50.0,)),)


def test_the_nearer_cell_outvotes_a_more_populous_farther_one() -> None:
    # the imitator's see beyond the base: two turns in the nearest cell, three dashes after
    acts = [Command("turn", (1.0,))] * 2 + [Command("dash", (60.0,))] * 3
    nb = [Neighbour(0, 0.85), Neighbour(1, 0.85), Neighbour(2, 0.89), Neighbour(3, 0.89),
          Neighbour(4, 0.89)]  # fmt: skip
    assert select_action(nb, acts).kind == "turn"  # 4.5 + 4.5 against 2 + 2 + 2
    assert select_action(nb, acts, vote=Vote.MAJORITY).kind == "dash"


@given(
    st.lists(st.sampled_from(["dash", "turn", "kick"]), min_size=1, max_size=12),
    st.floats(0, 1),
)
def test_neighbours_all_as_near_vote_by_majority(kinds: list[str], d: float) -> None:
    acts = [Command(k, (float(i),)) for i, k in enumerate(kinds)]
    nb = [Neighbour(i, d) for i in range(len(kinds))]
    assert select_action(nb, acts) == select_action(nb, acts, vote=Vote.MAJORITY)


@given(st.lists(st.floats(0, 1), min_size=1, max_size=12))
def test_rank_votes_sum_as_the_ranks_do(distances: list[float]) -> None:
    ds = sorted(distances)
    k = len(ds)
    w = vote_weights(ds)
    assert sum(w) == pytest.approx(k * (k + 1) / 2)
    assert all(a >= b for a, b in itertools.pairwise(w))  # nearer never weighs less
    assert vote_weights(ds, Vote.MAJORITY) == [1.0] * k
