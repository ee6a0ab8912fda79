"""A see phase read off a match's own records: the schedule under which a player's commands
are best explained by what it saw.

`logs from-game` needs each player's see phase, which neither the `.rcg` nor the `.rcl` holds:
it depends on the 10 ms slot in which the player's `init` reached the server
(`understudy.cases.from_game.SeeClock`). A player answers what it saw last, so under the right
schedule the parameters of its commands follow the scene of the see before them more often than
under a schedule a cycle off. The rules that say how (`understudy.reuse.adaptation`) are learned
of the cases rebuilt under each schedule, and the schedule whose rules explain the most cases
wins. Nothing in it is agent-specific: the rules are whatever the player's own cases show.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

from understudy.cases.from_game import SeeClock, connections, from_game, schedules
from understudy.cases.pairing import read_cases
from understudy.reuse.adaptation import learn_adaptation

__all__ = ["PhaseChoice", "PhaseTrial", "infer_arrivals"]


@dataclass(frozen=True, slots=True)
class PhaseTrial:
    """One see schedule tried for a player: the arrival slots (ms) that give it, and how many of
    the player's rebuilt cases the parameter rules learned of them explain."""

    slots: tuple[int, ...]
    explained: int
    cases: int

    def to_json(self) -> dict[str, object]:
        return {"slots": list(self.slots), "explained": self.explained, "cases": self.cases}


@dataclass(frozen=True, slots=True)
class PhaseChoice:
    """A player's see phase read off the match's own records: the arrival slot chosen and the
    evidence, one trial per distinct see schedule."""

    arrival_ms: int
    trials: tuple[PhaseTrial, ...]

    def to_json(self) -> dict[str, object]:
        return {"arrival_ms": self.arrival_ms, "trials": [t.to_json() for t in self.trials]}


def infer_arrivals(
    rcg: str | Path,
    rcl: str | Path,
    *,
    team: str | None = None,
    player: str | None = None,
    version: int | None = None,
) -> dict[str, PhaseChoice]:
    """Each player's see phase, inferred from the records alone: under each schedule its sees
    could have had, its log is rebuilt and the parameter rules of its actions are learned of
    it (`understudy.reuse.adaptation`); the schedule under which those rules explain the most
    of its cases wins, for a player answers what it saw last, and a see a cycle off explains
    less. Ties go to the most probable slot (`SeeClock.likely_arrival`). Players of protocol
    18 and later see synchronously and get no choice."""
    (sim, send), joined = connections(rcg, rcl, team=team, player=player, version=version)
    out: dict[str, PhaseChoice] = {}
    for name, (g, v) in joined.items():
        if v >= 18:
            continue
        likely = SeeClock.likely_arrival(g, sim, send)
        trials = []
        for slots in schedules(g, sim, send):
            with tempfile.TemporaryDirectory() as tmp:
                [log] = from_game(
                    rcg, rcl, tmp, player=name, version=version, arrivals={name: slots[0]}
                )
                cases = [c for c in read_cases(log.path)[0] if c.scene.time > 0]
            rules = learn_adaptation([c.scene for c in cases], [c.action for c in cases]).rules
            trials.append(PhaseTrial(slots, sum(r.cases for r in rules), len(cases)))
        best = max(trials, key=lambda t: (t.explained, likely in t.slots))
        out[name] = PhaseChoice(likely if likely in best.slots else best.slots[0], tuple(trials))
    return out
