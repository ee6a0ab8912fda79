"""How often the original acts: the cycles between its body commands, read from its logs.

A see-driven player answers every see (a see every 1.5 cycles at rcssserver's default view:
gaps of 1 and 2 cycles in turn); Krislet acts on its own 200 ms timer on the latest see, so it
keeps 2 cycles between commands and leaves about a quarter of its sees unanswered; Pyrus2D acts
every cycle. An imitator that answers every see of a Krislet sends a third more commands than
it, and at match level that shows: it reaches the ball first and stays there longer. So the
pace is learned from the logs and the imitator keeps to it (`understudy.play.live.Pacer`).

The clock is the sense_body count, one a cycle, which also ticks while the server's time
stalls (before kick-off, after a goal); `move`s, which the player sends when the referee lets
it, are not counted. `Pace.every` is the gaps' lower quartile: the gap the original keeps at
least three times in four. That reads through a program's own timer drifting against the
server's (a Java Krislet's 200 ms make a gap of 1 cycle in 3-16 % of its commands on the shared
logs) while a see-driven player's alternating 1 and 2 stays at 1.

An original is `steady` when it keeps its pace in three gaps of four, as a timer does (Krislet's
2 cycles, Pyrus2D's every cycle: 90-100 % of their gaps) and a see-driven player does not (its
1s and 2s at about half each). A steady original acts when its time comes whether or not a new
see came since its last command: Pyrus2D, seeing every second cycle in protocol 18, acts in the
cycles between on what it last saw (its world model), and the imitator answers its latest see
again there, in synch mode (`understudy.play.live.Pacer`).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from understudy.cases.limits import DEFAULT_LIMITS, LogLimits
from understudy.cases.lsf import LogEntry, LogReader
from understudy.protocol import BODY_KINDS, Command, message_kind

__all__ = [
    "GapCounter",
    "Pace",
    "command_gaps",
    "gaps_json",
    "log_pace",
    "pace_of",
    "stored_gaps",
]

_PACED = BODY_KINDS - {"move"}
_SKIM = frozenset({"see", "sense_body", "hear", "server_param", "player_param", "player_type"})


@dataclass(frozen=True, slots=True)
class Pace:
    """The cycles between the original's body commands: `gaps[g]` of them were `g` apart, and
    `every`, their lower quartile, is the pace an imitator keeps (1: every see)."""

    gaps: tuple[tuple[int, int], ...] = ()
    every: int = 1

    @property
    def commands(self) -> int:
        return sum(n for _, n in self.gaps)

    @property
    def steady(self) -> bool:
        """The original keeps its pace in at least three gaps of four, as a timer does.

        >>> Pace(((1, 10), (2, 90)), 2).steady, Pace(((1, 50), (2, 50)), 1).steady
        (True, False)
        """
        at = sum(n for g, n in self.gaps if g == self.every)
        return self.commands > 0 and 4 * at >= 3 * self.commands

    def to_json(self) -> dict[str, object]:
        return {
            "every": self.every,
            "steady": self.steady,
            "gaps": gaps_json(Counter(dict(self.gaps))),
        }


@dataclass
class GapCounter:
    """Counts the gaps of one player's log as its messages stream past (`watch`), for a reader
    that does something else with them (the import)."""

    gaps: Counter[int] = field(default_factory=Counter)
    cycle: int = 0
    last: int | None = None

    def add(self, item: object) -> None:
        """One message of the log: a command the player sent, or a server message's text."""
        if isinstance(item, Command):
            if item.kind in _PACED:
                if self.last is not None:
                    self.gaps[self.cycle - self.last] += 1
                self.last = self.cycle
        elif isinstance(item, str) and message_kind(item) == "sense_body":
            self.cycle += 1

    def watch(self, entries: Iterable[LogEntry]) -> Iterator[LogEntry]:
        """The entries, unchanged, each counted on its way."""
        for e in entries:
            self.add(e.item if isinstance(e.item, Command) else e.text)
            yield e


def command_gaps(items: Iterable[str | Command]) -> Counter[int]:
    """Gaps, in sense_bodies, between consecutive body commands of one player's log, from its
    messages in order (server texts and the player's commands).

    >>> sorted(command_gaps(["(sense_body 0)", Command("turn", (40.0,)), "(sense_body 1)",
    ...     "(sense_body 2)", Command("dash", (50.0,)), Command("move", (1.0, 2.0)),
    ...     "(sense_body 3)", Command("turn", (5.0,))]).items())
    [(1, 1), (2, 1)]
    """
    counter = GapCounter()
    for item in items:
        counter.add(item)
    return counter.gaps


def pace_of(gaps: Counter[int]) -> Pace:
    """The pace of these gaps: their lower quartile, at least 1 (no gaps: every see).

    >>> pace_of(Counter({2: 90, 1: 10})).every  # Krislet's timer, jittering
    2
    >>> pace_of(Counter({1: 50, 2: 50})).every  # a see-driven player
    1
    """
    total = sum(gaps.values())
    every, seen = 1, 0
    for g in sorted(gaps):
        seen += gaps[g]
        if 4 * seen >= total:
            every = max(g, 1)
            break
    return Pace(tuple(sorted(gaps.items())), every)


def gaps_json(gaps: Counter[int]) -> dict[str, int]:
    """Gaps as the store and the API keep them, by gap in order; `stored_gaps` reads them back.

    >>> gaps_json(Counter({2: 90, 1: 10}))
    {'1': 10, '2': 90}
    """
    return {str(g): n for g, n in sorted(gaps.items())}


def stored_gaps(stored: Iterable[Mapping[str, int] | None]) -> Counter[int]:
    """Gaps kept as JSON (`{"2": 90, "1": 10}`, one mapping per imported log; None for logs
    imported before gaps were kept), pooled.

    >>> sorted(stored_gaps([{"2": 90, "1": 10}, None, {"2": 5}]).items())
    [(1, 10), (2, 95)]
    """
    gaps: Counter[int] = Counter()
    for one in stored:
        for g, n in (one or {}).items():
            gaps[int(g)] += int(n)
    return gaps


def log_pace(paths: Iterable[str | Path], limits: LogLimits = DEFAULT_LIMITS) -> Pace:
    """The pace of the original in these logs, their gaps pooled (each log's clock its own)."""
    gaps: Counter[int] = Counter()
    for path in paths:
        counter = GapCounter()
        for _ in counter.watch(LogReader(path, skim=_SKIM, limits=limits)):
            pass
        gaps += counter.gaps
    return pace_of(gaps)
