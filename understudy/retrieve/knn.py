"""k nearest neighbours and action selection, the reference way (one case at a time).

Ties in distance go to the case stored first. The vectorised index gives the same ranking.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

from understudy.protocol import Command
from understudy.retrieve.similarity import Similarity, scene_distance
from understudy.retrieve.weights import Weights
from understudy.soccer.scene import Scene

__all__ = ["Neighbour", "Selection", "knn_reference", "select_action"]


@dataclass(frozen=True, slots=True)
class Neighbour:
    """A retrieved case: its position in the case base and its distance to the query."""

    index: int
    distance: float


class Selection(StrEnum):
    """Where the chosen action's parameters come from."""

    NEAREST = "nearest"  # the nearest neighbour of the chosen kind (the paper's choice)
    MEAN = "mean"  # the mean over the neighbours of the chosen kind


def knn_reference(
    query: Scene, scenes: Sequence[Scene], weights: Weights, k: int, sim: Similarity = Similarity()
) -> list[Neighbour]:
    """The k cases nearest the query, nearest first; ties go to the case stored first."""
    if k < 1:
        raise ValueError("k must be at least 1")
    scored = [(scene_distance(query, s, weights.values, sim), i) for i, s in enumerate(scenes)]
    scored.sort()
    return [Neighbour(i, d) for d, i in scored[:k]]


def select_action(
    neighbours: Sequence[Neighbour],
    actions: Sequence[Command],
    selection: Selection = Selection.NEAREST,
) -> Command:
    """Majority vote over the neighbours' action kinds (tie: the closest case's kind).

    >>> n = [Neighbour(0, 0.1), Neighbour(1, 0.2), Neighbour(2, 0.3)]
    >>> acts = [Command("turn", (30.0,)), Command("dash", (50.0,)), Command("dash", (70.0,))]
    >>> select_action(n, acts)
    Command(kind='dash', args=(50.0,))
    >>> select_action(n, acts, Selection.MEAN)
    Command(kind='dash', args=(60.0,))
    """
    if not neighbours:
        raise ValueError("no neighbours to choose from")
    kinds = [actions[n.index].kind for n in neighbours]
    votes = Counter(kinds)
    top = max(votes.values())
    # neighbours come nearest first, so the first kind with the top vote is the closest's
    kind = next(k for k in kinds if votes[k] == top)
    chosen = [actions[n.index] for n in neighbours if actions[n.index].kind == kind]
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
