"""Naming a weight set on the command line: `equal`, `expert`, seven numbers, or a JSON file."""

from __future__ import annotations

import json
from pathlib import Path

from understudy.learn.expert import expert_weights
from understudy.retrieve.weights import Weights

__all__ = ["resolve_weights"]


def resolve_weights(spec: str, agent: str = "krislet") -> Weights:
    """`equal`, `expert` (the agent's expert set), `w_ball,...,w_unknown`, or a JSON file holding a
    mapping by type label (or `{"weights": {...}}`) or a list of seven numbers."""
    if spec == "equal":
        return Weights.equal()
    if spec == "expert":
        return expert_weights(agent)
    path = Path(spec)
    if "," not in spec and path.exists():
        try:
            data = json.loads(path.read_text())
        except json.JSONDecodeError as e:
            raise ValueError(f"{path}: not JSON ({e})") from None
        if isinstance(data, dict) and "weights" in data:
            data = data["weights"]
        if isinstance(data, dict):
            return Weights.from_mapping(data)
        if isinstance(data, list):
            return Weights.of(data)
        raise ValueError(f"{path}: expected a mapping of weights by type or a list of seven")
    if "," not in spec:
        raise ValueError(
            f"weights {spec!r}: expected equal, expert, seven comma-separated numbers or a file"
        )
    return Weights.parse(spec)
