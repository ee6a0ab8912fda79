"""Expert weight sets: what a person who read each reference agent's code would weigh.

They live as data (`expert_weights.json`, beside this module), each number with the reasoning
behind it.

>>> expert_weights("two-role").to_mapping()["ball"]
0.35
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cache
from importlib import resources

from understudy.retrieve.weights import Weights

__all__ = ["ExpertWeights", "expert_agents", "expert_entry", "expert_weights"]


@dataclass(frozen=True, slots=True)
class ExpertWeights:
    agent: str
    description: str
    weights: Weights
    reasoning: dict[str, str]


@cache
def _table() -> dict[str, ExpertWeights]:
    data = resources.files("understudy.learn").joinpath("expert_weights.json")
    raw = json.loads(data.read_text())
    return {
        name: ExpertWeights(
            name, entry["description"], Weights.from_mapping(entry["weights"]), entry["reasoning"]
        )
        for name, entry in raw.items()
    }


def expert_agents() -> list[str]:
    """The agents that have an expert weight set."""
    return sorted(_table())


def expert_entry(agent: str) -> ExpertWeights:
    """The expert weight set of one agent, with its reasoning."""
    try:
        return _table()[agent.lower()]
    except KeyError:
        raise ValueError(f"no expert weights for {agent!r}; known: {expert_agents()}") from None


def expert_weights(agent: str = "krislet") -> Weights:
    """The expert weights of one agent."""
    return expert_entry(agent).weights
