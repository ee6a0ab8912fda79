"""Action selection: the action a set of retrieved neighbours calls for.

The paper's reuse: a majority vote over the neighbours' action kinds, the parameters taken from
the nearest neighbour of the chosen kind (or their mean, a setting).

The vote (`Vote`) is by rank by default: the nearest of k neighbours weighs k, the next k - 1,
down to 1, and neighbours at the same distance share their ranks' mean. Where the neighbours are
all as near (a dense base: many cases in the query's very cell), that is the majority vote; where
they are not, the nearer cells decide. The majority counts how often each cell occurs in the
base, which says nothing about the query where it lies beyond the base: on the imitators' own
sees of a pitch match (base: the built-in Krislet's two matches, k = 5), a ball 60-90 m off at
1°, past the base's farthest ball (54.6 m), found two turns at the base's 54.6 m and 1° first
and three dashes at 54.6 m and 0° after them, and the majority dashed on 66 of the 724 far
off-centre sees where Krislet turned (live kind .978); by rank, none (1.000). On held-out real
logs it ties (the README has the figures).
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import StrEnum
from typing import Final

from understudy.protocol import Command
from understudy.retrieve.knn import Neighbour
from understudy.reuse.adaptation import Adapter

__all__ = [
    "MAX_NECK_ANGLE",
    "MIN_NECK_ANGLE",
    "NeckReuse",
    "Selection",
    "Vote",
    "adapt_extras",
    "answer_case",
    "head_aim",
    "select_action",
    "vote_weights",
]


class Vote(StrEnum):
    """How the neighbours' kinds are counted."""

    RANKED = "ranked"  # by rank, nearest first, equal distances sharing (the module doc)
    MAJORITY = "majority"  # one vote each (the paper's)


def vote_weights(distances: Sequence[float], vote: Vote = Vote.RANKED) -> list[float]:
    """Each neighbour's vote, nearest first: k down to 1 by rank, a run of equal distances
    sharing its ranks' mean (`Vote.RANKED`), or 1 each (`Vote.MAJORITY`).

    >>> vote_weights([0.1, 0.2, 0.2, 0.5])
    [4.0, 2.5, 2.5, 1.0]
    >>> vote_weights([0.3, 0.3, 0.3])
    [2.0, 2.0, 2.0]
    """
    k = len(distances)
    if vote is Vote.MAJORITY:
        return [1.0] * k
    out = []
    i = 0
    while i < k:
        j = i
        while j + 1 < k and distances[j + 1] == distances[i]:
            j += 1
        out.extend([k - (i + j) / 2] * (j - i + 1))
        i = j + 1
    return out


class Selection(StrEnum):
    """Where the chosen action's parameters come from."""

    NEAREST = "nearest"  # the nearest neighbour of the chosen kind (the paper's choice)
    MEAN = "mean"  # the mean over the neighbours of the chosen kind


def select_action(
    neighbours: Sequence[Neighbour],
    actions: Sequence[Command],
    selection: Selection = Selection.NEAREST,
    adapt: Adapter | None = None,
    vote: Vote = Vote.RANKED,
) -> Command:
    """The kind the neighbours vote for (`vote`; a tie: the closest case's kind).

    `adapt` gives a case's command as reused for this query (`adaptation.Adapter`: the nearest
    case of the voted kind that it can carry over, else the nearest), and leaves out of the
    vote the neighbours of a kind this see lacks an object for that every case of the kind saw
    (unless that leaves none); without it the neighbours' commands are taken verbatim, as the
    paper does.

    >>> n = [Neighbour(0, 0.1), Neighbour(1, 0.2), Neighbour(2, 0.3)]
    >>> acts = [Command("turn", (30.0,)), Command("dash", (50.0,)), Command("dash", (70.0,))]
    >>> select_action(n, acts, vote=Vote.MAJORITY)
    Command(kind='dash', args=(50.0,))
    >>> select_action(n, acts, Selection.MEAN, vote=Vote.MAJORITY)
    Command(kind='dash', args=(60.0,))
    >>> select_action(n, acts)  # by rank: 3 for the turn, 2 + 1 for the dashes, a tie
    Command(kind='turn', args=(30.0,))
    >>> tied = [Neighbour(0, 0.2), Neighbour(1, 0.2), Neighbour(2, 0.2)]
    >>> select_action(tied, acts).kind  # all as near: the majority
    'dash'
    """
    if not neighbours:
        raise ValueError("no neighbours to choose from")
    if adapt is not None:
        neighbours = [
            n for n in neighbours if adapt.applicable(actions[n.index].kind)
        ] or neighbours
    kinds = [actions[n.index].kind for n in neighbours]
    votes: dict[str, float] = {}
    for k, w in zip(kinds, vote_weights([n.distance for n in neighbours], vote), strict=True):
        votes[k] = votes.get(k, 0.0) + w
    top = max(votes.values())
    # neighbours come nearest first, so the first kind with the top vote is the closest's
    kind = next(k for k in kinds if votes[k] == top)
    members = [n.index for n in neighbours if actions[n.index].kind == kind]
    if adapt is not None:  # adapt only the cases whose parameters are used
        if selection is Selection.MEAN:
            members = [i for i in members if adapt.carries(i)] or members
        else:
            members = [next((i for i in members if adapt.carries(i)), members[0])]
    chosen = [adapt(i) if adapt is not None else actions[i] for i in members]
    nearest = chosen[0]
    if selection is Selection.NEAREST or len(chosen) == 1:
        return nearest
    shape = [isinstance(a, float) and not isinstance(a, bool) for a in nearest.args]
    same = [
        c
        for c in chosen
        if len(c.args) == len(nearest.args)
        and all(isinstance(a, float) == s for a, s in zip(c.args, shape, strict=True))
    ]
    args = tuple(
        sum(float(c.args[i]) for c in same) / len(same) if s else nearest.args[i]
        for i, s in enumerate(shape)
    )
    return Command(kind, args)


def answer_case(
    neighbours: Sequence[Neighbour], actions: Sequence[Command], chosen: Command
) -> int | None:
    """The case whose answer goes with the chosen body command (its extras, `Case.extras`):
    the nearest neighbour of its kind (the nearest of all where none is of that kind); None
    without neighbours."""
    if not neighbours:
        return None
    best = next((n for n in neighbours if actions[n.index].kind == chosen.kind), neighbours[0])
    return best.index


MIN_NECK_ANGLE: Final = -90.0
MAX_NECK_ANGLE: Final = 90.0
"""rcssserver's `minneckang` and `maxneckang`: the head angle's range, relative to the body."""


class NeckReuse(StrEnum):
    """How a reused answer's `turn_neck` is carried over to the query."""

    # the relative turn as the case sent it: Pyrus2D holds its neck (turn_neck 0) in 60 % of its
    # answers, and a hold reused is a hold; held out at eleven a side the verbatim turn ends at
    # the original's head angle (within 1°) in .52-.55 of answers, the aimed one in .28-.30
    VERBATIM = "verbatim"
    AIMED = "aimed"  # the head angle the case's turn aimed at, less the query's head angle


def head_aim(turn: float, head: float) -> float:
    """The head angle a `turn_neck` of `turn` from `head` ends at: the neck's range bounds it.

    >>> head_aim(30.0, 80.0), head_aim(-20.0, 10.0)
    (90.0, -10.0)
    """
    return min(MAX_NECK_ANGLE, max(MIN_NECK_ANGLE, head + turn))


def adapt_extras(
    extras: Sequence[Command],
    case_head: float | None,
    query_head: float | None,
    neck: NeckReuse = NeckReuse.VERBATIM,
) -> tuple[Command, ...]:
    """The extras as reused for the query: verbatim, or (`NeckReuse.AIMED`) with a
    `turn_neck` carried over as the head angle it aimed at, the case's head angle plus its
    turn within the neck's range, less the query's head angle (unchanged where either head
    angle is not known)."""
    if neck is NeckReuse.VERBATIM or case_head is None or query_head is None:
        return tuple(extras)
    out = []
    for c in extras:
        if c.kind == "turn_neck" and c.numbers:
            aim = head_aim(c.numbers[0], case_head)
            c = Command("turn_neck", (round(aim - query_head, 2),))
        out.append(c)
    return tuple(out)
