"""k nearest neighbours, the reference way (one case at a time).

Under `Similarity.presence` the cases whose `presence` (ball, goals) disagrees with the query's
(`similarity.accepted`: on every bit, or under `Presence.AT_BALL` on the ball's alone when the
query's ball is not within kicking reach) rank after every case that agrees, whatever their
distances; within each, nearest first. Ties in
distance go to the case stored first. The vectorised index gives the same ranking.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from understudy.cases.context import CaseContext
from understudy.retrieve.features import context_distance
from understudy.retrieve.similarity import Similarity, presence, presence_accepted, scene_distance
from understudy.retrieve.weights import Weights
from understudy.soccer.scene import Scene

__all__ = ["Neighbour", "knn_reference"]


@dataclass(frozen=True, slots=True)
class Neighbour:
    """A retrieved case: its position in the case base and its distance to the query."""

    index: int
    distance: float


def knn_reference(
    query: Scene,
    scenes: Sequence[Scene],
    weights: Weights,
    k: int,
    sim: Similarity = Similarity(),
    query_context: CaseContext | None = None,
    contexts: Sequence[CaseContext | None] | None = None,
) -> list[Neighbour]:
    """The k cases nearest the query, nearest first (those that agree on presence first, under
    `sim.presence`); ties go to the case stored first. The context features (the query's and
    the cases' contexts) count where `weights` weighs them."""
    if k < 1:
        raise ValueError("k must be at least 1")
    accept = presence_accepted(query, sim.presence)
    scored = [
        (not (accept >> presence(s)) & 1, scene_distance(query, s, weights.values, sim), i)
        for i, s in enumerate(scenes)
    ]
    if weights.has_features:
        wf = weights.feature_array()
        ctx = contexts if contexts is not None else [None] * len(scenes)
        scored = [
            (late, d + context_distance(query, query_context, scenes[i], ctx[i], wf), i)
            for late, d, i in scored
        ]
    scored.sort()
    return [Neighbour(i, d) for _, d, i in scored[:k]]
