"""Reference agents to imitate, and the registry the CLI and the runner use."""

from __future__ import annotations

from collections.abc import Callable

from understudy.play.agents.base import Perception, Policy, locate, visible
from understudy.play.agents.basic import ChaseBall, LineRun, SquareRun
from understudy.play.agents.krislet import Krislet
from understudy.play.agents.team import TwoRoleTeam

__all__ = [
    "AGENTS",
    "ChaseBall",
    "Krislet",
    "LineRun",
    "Perception",
    "Policy",
    "SquareRun",
    "TwoRoleTeam",
    "locate",
    "make_agent",
    "visible",
]

AGENTS: dict[str, Callable[[], Policy]] = {
    "linerun": LineRun,
    "squarerun": SquareRun,
    "chaseball": ChaseBall,
    "krislet": Krislet,
    "team": TwoRoleTeam,
}


def make_agent(name: str, seed: int | None = None) -> Policy:
    """A fresh policy by name (case-insensitive); KeyError naming the known ones."""
    key = name.lower()
    if key not in AGENTS:
        raise KeyError(f"unknown agent {name!r}; known: {', '.join(sorted(AGENTS))}")
    if key == "krislet":
        return Krislet(seed=seed)
    return AGENTS[key]()
