"""Live fidelity: the imitator's command for each of its own sees against the original's.

The original is a *puppet*: the original agent program fed exactly what the imitator receives.
The pairing, per see the imitator (and so the puppet) received:

- the imitator's command for see n is the one it sent answering that see (it answers every see,
  with the retrieval answer or the safe command);
- the original's command for see n is the first body command (`BODY_KINDS`) the puppet sent
  after see n was forwarded to it and before see n+1 was; later ones of the same interval are
  not scored (the server executes one body command a cycle);
- a see the puppet sent no body command for is counted in `original_silent` and not scored
  (Krislet acts on its own 200 ms timer, so about a third of its sees get no command); one the
  imitator never answered (the match ended first) in `imitator_silent`.

Each scored pair counts for `kind` (the same command kind) and `kind_params`
(`understudy.reuse.agreement.agree`: the same effect within the tolerances), overall, by
the see's `situation` (ball unseen, far off-centre, far centred, within reach) and by the
answer's `source`: `retrieved` (the retrieval answer) or `fallback` (the safe command, sent
when the answer was missing or late: what the machine's load costs, apart from what the
imitation gets wrong).

In synch (fast) mode an agent answers the cycle's see before its `(done)`, so the pairing is
exact. In real time an agent that decides on `sense_body` rather than on `see` (the built-in
agents) sends its command at the start of the next cycle; where a see arrives at that same
moment, the command may reach the proxy after that see and is paired with it.

Memory is bounded: at most `MAX_OPEN` sees wait for an answer; nothing is kept per see once it
is scored.

>>> f = LiveFidelity()
>>> n = f.see("far_centred")
>>> f.original(Command("dash", (50.0,)))
>>> f.imitator(n, Command("dash", (52.0,)))
>>> f.to_json()["kind_params"], f.to_json()["by_situation"]["far_centred"]["count"]
(1.0, 1)
>>> f.to_json()["by_source"]["fallback"]["count"]
0
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, Final

from understudy.evaluate.situations import SITUATIONS
from understudy.protocol import BODY_KINDS, Command
from understudy.reuse.agreement import agree

__all__ = ["BODY_KINDS", "MAX_OPEN", "SOURCES", "LiveFidelity"]

MAX_OPEN: Final = 16
SOURCES: Final = ("retrieved", "fallback")


@dataclass
class _Tally:
    count: int = 0
    kind: int = 0
    kind_params: int = 0

    def add(self, other: _Tally) -> None:
        self.count += other.count
        self.kind += other.kind
        self.kind_params += other.kind_params

    def to_json(self) -> dict[str, Any]:
        def share(n: int) -> float | None:
            return round(n / self.count, 4) if self.count else None

        return {
            "count": self.count,
            "kind": share(self.kind),
            "kind_params": share(self.kind_params),
        }


@dataclass
class _Open:
    situation: str
    imitator: Command | None = None
    original: Command | None = None
    source: str = SOURCES[0]
    closed: bool = False  # the next see has come: the original's answer can no longer come


class LiveFidelity:
    """The pairing and the tallies of one player (see the module's docstring)."""

    def __init__(self) -> None:
        self.sees = 0
        self.original_silent = 0
        self.imitator_silent = 0
        self.original_commands: Counter[str] = Counter()
        self.tallies = {s: _Tally() for s in SITUATIONS}
        self.sources = {s: _Tally() for s in SOURCES}
        self._open: dict[int, _Open] = {}

    def see(self, situation: str) -> int:
        """A see was forwarded to both; its number, for `imitator`."""
        self._close_current()
        self.sees += 1
        self._open[self.sees] = _Open(situation if situation in self.tallies else SITUATIONS[0])
        while len(self._open) > MAX_OPEN:
            oldest = next(iter(self._open))
            self._drop(oldest)
        return self.sees

    def original(self, cmd: Command) -> None:
        """The puppet sent a command (any: only the first body command after a see pairs)."""
        self.original_commands[cmd.kind] += 1
        if cmd.kind not in BODY_KINDS:
            return
        o = self._open.get(self.sees)
        if o is None or o.closed or o.original is not None:
            return
        o.original = cmd
        self._score(self.sees)

    def imitator(self, see: int, cmd: Command, fallback: bool = False) -> None:
        """The imitator answered see number `see` with `cmd` (`fallback`: the safe command)."""
        o = self._open.get(see)
        if o is None or o.imitator is not None:
            return
        o.imitator = cmd
        o.source = SOURCES[1] if fallback else SOURCES[0]
        self._score(see)

    def finish(self) -> None:
        """The match is over: what still waits is counted as unanswered."""
        self._close_current()
        for n in list(self._open):
            self._drop(n)

    def _close_current(self) -> None:
        o = self._open.get(self.sees)
        if o is None:
            return
        o.closed = True
        if o.original is None:
            del self._open[self.sees]
            self.original_silent += 1

    def _drop(self, n: int) -> None:
        o = self._open.pop(n)
        if o.original is None:
            self.original_silent += 1
        else:
            self.imitator_silent += 1

    def _score(self, n: int) -> None:
        o = self._open[n]
        if o.imitator is None or o.original is None:
            return
        del self._open[n]
        same, effect = o.imitator.kind == o.original.kind, agree(o.imitator, o.original)
        for t in (self.tallies[o.situation], self.sources[o.source]):
            t.count += 1
            t.kind += same
            t.kind_params += effect

    @classmethod
    def combined(cls, parts: Iterable[LiveFidelity]) -> LiveFidelity:
        """The tallies of several players together (the team's figure)."""
        out = cls()
        for p in parts:
            out.sees += p.sees
            out.original_silent += p.original_silent
            out.imitator_silent += p.imitator_silent
            out.original_commands.update(p.original_commands)
            for s, t in p.tallies.items():
                out.tallies[s].add(t)
            for s, t in p.sources.items():
                out.sources[s].add(t)
        return out

    def to_json(self) -> dict[str, Any]:
        total = _Tally()
        for t in self.tallies.values():
            total.add(t)
        overall = total.to_json()
        return {
            "sees": self.sees,
            "paired": total.count,
            "original_silent": self.original_silent,
            "imitator_silent": self.imitator_silent,
            "kind": overall["kind"],
            "kind_params": overall["kind_params"],
            "by_situation": {s: t.to_json() for s, t in self.tallies.items()},
            "by_source": {s: t.to_json() for s, t in self.sources.items()},
            "original_commands": dict(sorted(self.original_commands.items())),
        }
