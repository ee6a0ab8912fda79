"""Action selection: the action a set of retrieved neighbours calls for.

The paper's reuse: a majority vote over the neighbours' action kinds, the parameters taken from
the nearest neighbour of the chosen kind (or their mean, a setting).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from enum import StrEnum

from understudy.protocol import Command
from understudy.retrieve.knn import Neighbour
from understudy.reuse.adaptation import Adapter

__all__ = ["Selection", "answer_extras", "select_action"]


class Selection(StrEnum):
    """Where the chosen action's parameters come from."""

    NEAREST = "nearest"  # the nearest neighbour of the chosen kind (the paper's choice)
    MEAN = "mean"  # the mean over the neighbours of the chosen kind


def select_action(
    neighbours: Sequence[Neighbour],
    actions: Sequence[Command],
    selection: Selection = Selection.NEAREST,
    adapt: Adapter | None = None,
) -> Command:
    """Majority vote over the neighbours' action kinds (tie: the closest case's kind).

    `adapt` gives a case's command as reused for this query (`adaptation.Adapter`: the nearest
    case of the voted kind that it can carry over, else the nearest), and leaves out of the
    vote the neighbours of a kind this see lacks an object for that every case of the kind saw
    (unless that leaves none); without it the neighbours' commands are taken verbatim, as the
    paper does.

    >>> n = [Neighbour(0, 0.1), Neighbour(1, 0.2), Neighbour(2, 0.3)]
    >>> acts = [Command("turn", (30.0,)), Command("dash", (50.0,)), Command("dash", (70.0,))]
    >>> select_action(n, acts)
    Command(kind='dash', args=(50.0,))
    >>> select_action(n, acts, Selection.MEAN)
    Command(kind='dash', args=(60.0,))
    """
    if not neighbours:
        raise ValueError("no neighbours to choose from")
    if adapt is not None:
        neighbours = [
            n for n in neighbours if adapt.applicable(actions[n.index].kind)
        ] or neighbours
    kinds = [actions[n.index].kind for n in neighbours]
    votes = Counter(kinds)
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


def answer_extras(
    neighbours: Sequence[Neighbour],
    actions: Sequence[Command],
    extras: Sequence[tuple[Command, ...]],
    chosen: Command,
) -> tuple[Command, ...]:
    """What goes beside the chosen body command (`Case.extras`): the extras of the nearest
    neighbour of its kind, the case whose answer is reused (the nearest of all where none is
    of that kind); none without neighbours."""
    if not neighbours:
        return ()
    best = next((n for n in neighbours if actions[n.index].kind == chosen.kind), neighbours[0])
    return extras[best.index]
