"""Conflicts: cases whose inputs are the same but whose actions differ, the mark of state.

The paper's first limitation: a case holds only what one see shows. A player whose action also
depends on something else (its body, the play mode, what it did last, what it saw before) leaves
cases x1, x2 with C(x1) = C(x2) and a(x1) != a(x2), which no similarity over sees can tell apart.

- **Inputs** are what the similarity compares: each object of the weighed types (a weight above
  0), as its type, its name if it has one, and its position. Positions are compared as the
  server sent them (`grid=0`: the server already quantises them), or snapped to a grid of
  `grid` metres.
- **Conflicting** cases are those in an input group holding more than one action kind.
- **What the context explains**: each conflicting case's kind is predicted from the others of
  its group, the most common kind among them (leave one out); then again from those of them
  that also share one context value (`CONTEXTS`), falling back to the whole group where none
  does. The cases still mispredicted are what that context leaves unexplained. Leaving each case
  out keeps a context of unique values (stamina to the decimal) from explaining anything by
  splitting every group into singletons.

>>> from understudy.protocol import Command, parse_see
>>> see = parse_see("(see 0 ((b) 5 0))")
>>> cases = [Observed(see, Command("dash", (50.0,)), {"last_action": "turn"}),
...          Observed(see, Command("dash", (50.0,)), {"last_action": "turn"}),
...          Observed(see, Command("turn", (40.0,)), {"last_action": "dash"}),
...          Observed(see, Command("turn", (40.0,)), {"last_action": "dash"})]
>>> r = find_conflicts(cases)
>>> r.conflicting, r.unexplained, r.left_with["last_action"]
(4, 4, 0)
"""

from __future__ import annotations

import math
from collections import Counter, defaultdict
from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

from understudy.cases.context import CaseContext, ContextTracker
from understudy.cases.lsf import LogReader
from understudy.cases.pairing import CONTEXT_SKIM, LogSummary, Pairing, cases_from_entries
from understudy.protocol import Command
from understudy.soccer.scene import OBJECT_TYPES, ObjectType, Scene

__all__ = [
    "CONTEXTS",
    "ConflictReport",
    "Observed",
    "context_values",
    "find_conflicts",
    "inputs",
    "observe",
]

CONTEXTS: Final = ("body", "play_mode", "change", "last_action", "memory")
"""What a see does not show and a player may still act on:

- `body`: the latest body sense (view mode, stamina, speed, head angle) as the server sent it;
- `play_mode`: the latest play mode (the init reply's, then the referee's);
- `change`: the see's change values (distance and direction change, players' facing);
- `last_action`: the action command the player sent before this one;
- `memory`: for the ball and each goal out of view, where it was last seen and how many sees
  ago."""

_FIRST_PLAYER: Final = int(ObjectType.TEAMMATE)
_UNNAMED: Final = frozenset({"F", "G"})
_EXAMPLES_KEPT: Final = 20


@dataclass(frozen=True, slots=True)
class Observed:
    """A case's scene and action, with what the player knew beside the see when it acted."""

    scene: Scene
    action: Command
    context: Mapping[str, Hashable] = field(default_factory=dict)
    see_text: str = ""
    line: int = 0


def inputs(scene: Scene, types: frozenset[ObjectType], grid: float = 0.0) -> tuple[Hashable, ...]:
    """The scene's inputs: each object of `types` with its name (named objects) and position,
    sorted; positions as sent, or snapped to `grid` metres.

    >>> from understudy.protocol import parse_see
    >>> inputs(parse_see("(see 0 ((b) 5 0) ((f c) 20 3))"), frozenset({ObjectType.BALL}))
    ((0, 'b', 5.0, 0.0),)
    """
    # plain tuple fields, not the objects' properties: this runs once per case of a case base
    # (and ObjectType's hash is Python code: types are looked up, and keyed, as plain ints)
    wanted = [t in types for t in OBJECT_TYPES]
    out: list[tuple[int, str, float, float]] = []
    for o in scene.objects:
        t, name, d, a = o[0] + 0, o[1], o[2], o[3]
        if d is None or not wanted[t]:
            continue
        if t >= _FIRST_PLAYER:
            name = ""  # players match within their type, by position alone
        elif o[11] and name in _UNNAMED:
            continue  # a close (F)/(G): which flag or goal, the see does not say
        if grid > 0:
            r = math.radians(a)
            out.append((t, name, round(d * math.cos(r) / grid), round(d * math.sin(r) / grid)))
        else:
            out.append((t, name, d, a))
    return tuple(sorted(out))


def observe(
    path: str | Path, pairing: Pairing = Pairing.EACH_COMMAND
) -> tuple[list[Observed], LogSummary]:
    """Every case of a log, paired by `pairing` (by default each command with the latest see
    before it), with its context."""
    reader = LogReader(path, skim=CONTEXT_SKIM)
    summary = LogSummary(str(path))
    observed = [
        Observed(c.scene, c.action, context_values(c.scene, c.context), c.see_text, c.line)
        for c in cases_from_entries(reader, summary, pairing=pairing, context=ContextTracker())
    ]
    summary.player = reader.player
    summary.malformed = len(reader.errors)
    summary.malformed_lines = reader.malformed_lines
    return observed, summary


def context_values(scene: Scene, context: CaseContext | None) -> dict[str, Hashable]:
    """A case's context (`understudy.cases.context`, the same the similarity weighs) as one
    comparable value per `CONTEXTS` entry; the change values come from the see itself."""
    c = context or CaseContext()
    b = c.body
    return {
        "body": None if b is None else (b.view_mode, b.stamina, b.speed, b.head_angle),
        "play_mode": c.play_mode,
        "change": tuple(
            (o.name, o.team, o.unum, o.dist_change, o.dir_change, o.body_dir, o.head_dir)
            for o in scene.objects
            if o.dist_change is not None or o.body_dir is not None
        ),
        "last_action": None if c.last_action is None else c.last_action.text(),
        "memory": tuple((m.name, m.distance, m.direction, m.age) for m in c.memory),
    }


@dataclass(frozen=True, slots=True)
class Example:
    """One input group whose cases did different things: its first case (position among the
    cases given, see text, log line), and the kinds' counts."""

    position: int
    see: str
    line: int
    actions: tuple[tuple[str, int], ...]


@dataclass(frozen=True, slots=True)
class ConflictReport:
    """How many cases conflict, by action, examples, and what each context leaves unexplained."""

    cases: int
    groups: int  # input groups of more than one case
    conflicting: int
    by_action: Mapping[str, tuple[int, int]]  # kind -> (cases, conflicting)
    unexplained: int
    left_with: Mapping[str, int]
    examples: tuple[Example, ...]

    @property
    def share(self) -> float:
        return self.conflicting / self.cases if self.cases else 0.0

    def verdict(self) -> str:
        """The report in words."""
        if not self.conflicting:
            return (
                f"No two of the {self.cases:,} cases share their inputs and differ in action: "
                "nothing here says this player acts on more than what it sees."
            )
        words = [
            f"{self.conflicting:,} of {self.cases:,} cases ({self.share:.1%}) share their inputs "
            "with a case that did something else; a similarity over sees cannot tell these apart."
        ]
        if self.unexplained:
            best = min(self.left_with, key=lambda c: (self.left_with[c], CONTEXTS.index(c)))
            left = self.left_with[best]
            explained = max(0.0, 1 - left / self.unexplained)
            words.append(
                f"Predicting each from the others of its group misses {self.unexplained:,}; "
                f"adding {best} leaves {left:,} ({explained:.0%} explained)."
            )
            if explained >= 0.5:
                words.append(
                    f"This player has state: its actions depend on {best}, which a see does "
                    "not show."
                )
            else:
                words.append(
                    "No one context explains most of them: the player's choice among these "
                    "actions depends on something else (timing, a random choice, a longer memory)."
                )
        return " ".join(words)

    def to_json(self) -> dict[str, object]:
        return {
            "cases": self.cases,
            "groups": self.groups,
            "conflicting": self.conflicting,
            "share": self.share,
            "by_action": {
                k: {"cases": n, "conflicting": c, "share": c / n if n else 0.0}
                for k, (n, c) in sorted(self.by_action.items())
            },
            "unexplained": self.unexplained,
            "left_with": dict(self.left_with),
            "examples": [
                {"position": e.position, "see": e.see, "line": e.line, "actions": dict(e.actions)}
                for e in self.examples
            ],
            "verdict": self.verdict(),
        }


def _majority(kinds: Counter[str]) -> str | None:
    if not kinds:
        return None
    top = max(kinds.values())
    return min(k for k, n in kinds.items() if n == top)  # ties: the first kind by name


def find_conflicts(
    observed: Sequence[Observed],
    types: frozenset[ObjectType] = frozenset(OBJECT_TYPES),
    grid: float = 0.0,
    examples: int = 5,
) -> ConflictReport:
    """The conflicts among `observed` over the inputs of `types` (see the module)."""
    groups: dict[tuple[Hashable, ...], list[int]] = defaultdict(list)
    for i, o in enumerate(observed):
        groups[inputs(o.scene, types, grid)].append(i)
    by_action: dict[str, list[int]] = defaultdict(lambda: [0, 0])
    for o in observed:
        by_action[o.action.kind][0] += 1
    conflicting = unexplained = 0
    left_with = dict.fromkeys(CONTEXTS, 0)
    found: list[Example] = []
    for members in groups.values():
        kinds = Counter(observed[i].action.kind for i in members)
        if len(kinds) < 2:
            continue
        conflicting += len(members)
        if len(found) < min(examples, _EXAMPLES_KEPT):
            first = observed[members[0]]
            found.append(
                Example(members[0], first.see_text, first.line, tuple(kinds.most_common()))
            )
        # per context, the kinds of the group's cases by value: one pass, not one per case
        by_value: dict[str, dict[Hashable, Counter[str]]] = {
            c: defaultdict(Counter) for c in CONTEXTS
        }
        for i in members:
            o = observed[i]
            for c in CONTEXTS:
                by_value[c][o.context.get(c)][o.action.kind] += 1
        for i in members:
            me = observed[i]
            mine = Counter({me.action.kind: 1})
            by_action[me.action.kind][1] += 1
            others = kinds - mine
            fallback = _majority(others)
            unexplained += fallback != me.action.kind
            for c in CONTEXTS:
                guess = _majority(by_value[c][me.context.get(c)] - mine) or fallback
                left_with[c] += guess != me.action.kind
    return ConflictReport(
        len(observed),
        sum(len(m) > 1 for m in groups.values()),
        conflicting,
        {k: (v[0], v[1]) for k, v in by_action.items()},
        unexplained,
        left_with,
        tuple(found),
    )
