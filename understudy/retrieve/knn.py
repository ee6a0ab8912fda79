"""k nearest neighbours, the reference way (one case at a time).

Under `Similarity.presence` the cases whose `presence` (ball, goals) differs from the query's rank
after every case that agrees, whatever their distances; within each, nearest first. Ties in
distance go to the case stored first. The vectorised index gives the same ranking.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from understudy.retrieve.similarity import Similarity, presence, scene_distance
from understudy.retrieve.weights import Weights
from understudy.soccer.scene import Scene

__all__ = ["Neighbour", "knn_reference"]


@dataclass(frozen=True, slots=True)
class Neighbour:
    """A retrieved case: its position in the case base and its distance to the query."""

    index: int
    distance: float


def knn_reference(
    query: Scene, scenes: Sequence[Scene], weights: Weights, k: int, sim: Similarity = Similarity()
) -> list[Neighbour]:
    """The k cases nearest the query, nearest first (those that agree on presence first, under
    `sim.presence`); ties go to the case stored first."""
    if k < 1:
        raise ValueError("k must be at least 1")
    code = presence(query)
    scored = [
        (sim.presence and presence(s) != code, scene_distance(query, s, weights.values, sim), i)
        for i, s in enumerate(scenes)
    ]
    scored.sort()
    return [Neighbour(i, d) for _, d, i in scored[:k]]
