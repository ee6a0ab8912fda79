"""Reuse that adapts: an action parameter that follows something in the scene is carried over
relative to it, not copied as a number.

The paper reuses the retrieved action "without modification", so a neighbour that turned 20°
towards a ball 20° off makes the imitator turn 20° whatever this see shows. Here each action
kind's numeric arguments are fitted, from the cases alone, against the scene's attributes (the
direction and distance of the ball, of each goal, of the nearest teammate and opponent): a rule
`parameter ≈ slope · attribute + intercept` with the share of the kind's cases it explains
(a case is explained when the rule's value has the case's effect, `agreement.close`). A
parameter may follow one attribute in some cases and another elsewhere (a kick at whichever
goal a player attacks), so up to a few rules are found one after another, each on the cases
the earlier ones left. A parameter no rule explains better than a constant is reused verbatim.

Reusing a neighbour's command: for each argument, the first rule that explains that
neighbour's own value, applied as `value + slope · (attribute in the query − attribute in the
neighbour)`; when no rule explains it, or the query does not see the attribute, the value is
kept. Among the neighbours of the voted kind, the nearest one that can be carried over this way
is reused (a turn towards the ball rather than a search turn made when no ball was in view,
for a query that sees the ball), the nearest of all when none can.

>>> from understudy.protocol import Command, parse_see
>>> scenes = [parse_see(f"(see 0 ((b) 10 {d}))") for d in (-30, -10, 5, 20, 40)]
>>> actions = [Command("turn", (float(d),)) for d in (-30, -10, 5, 20, 40)]
>>> adaptation = learn_adaptation(scenes, actions, min_cases=3)
>>> [r.describe() for r in adaptation.rules]
['turn arg 0 = 1 × ball direction + 0 (5 of 5 cases)']
>>> query = parse_see("(see 0 ((b) 8 -12))")
>>> adapter = CaseAttributes.of(adaptation, scenes, actions).adapter(query)
>>> adapter(3)
Command(kind='turn', args=(-12.0,))
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from understudy.protocol.commands import Command
from understudy.reuse.agreement import DEFAULT_BOUNDS, Bounds, close_array, measure
from understudy.soccer.scene import ObjectType, Scene

__all__ = [
    "CANDIDATES",
    "Adaptation",
    "Adapter",
    "Attribute",
    "CaseAttributes",
    "Reuse",
    "Rule",
    "attribute_values",
    "learn_adaptation",
]

F64 = npt.NDArray[np.float64]


class Reuse(StrEnum):
    """How a retrieved action's parameters are reused."""

    ADAPTED = "adapted"  # carried over relative to the attribute each follows
    VERBATIM = "verbatim"  # copied as numbers (the paper's reuse)


_PLAYERS: Final = {"teammate": ObjectType.TEAMMATE, "opponent": ObjectType.OPPONENT}
_QUANTITIES: Final = ("direction", "distance")


@dataclass(frozen=True, slots=True)
class Attribute:
    """A number a scene may show: the direction or distance of a named object (`b`, `g l`, ...)
    or of the nearest `teammate` / `opponent`."""

    target: str
    quantity: str

    def __post_init__(self) -> None:
        if self.quantity not in _QUANTITIES:
            raise ValueError(f"an attribute is a direction or a distance, not {self.quantity!r}")

    @property
    def label(self) -> str:
        what = "ball" if self.target == "b" else self.target
        if self.target in _PLAYERS:
            what = f"nearest {self.target}"
        return f"{what} {self.quantity}"

    def key(self) -> str:
        """The stored form: `target:quantity`."""
        return f"{self.target}:{self.quantity}"

    @classmethod
    def from_key(cls, key: str) -> Attribute:
        target, sep, quantity = key.rpartition(":")
        if not sep or not target:
            raise ValueError(f"an attribute key is target:quantity, not {key!r}")
        return cls(target, quantity)

    def value(self, scene: Scene) -> float | None:
        """The attribute in this scene, or None when the scene does not show it."""
        return _query_values((self,), scene)[0]


CANDIDATES: Final = tuple(
    Attribute(t, q) for t in ("b", "g l", "g r", "teammate", "opponent") for q in _QUANTITIES
)
"""The attributes a parameter is fitted against."""


@dataclass(frozen=True, slots=True)
class Rule:
    """`kind`'s numeric argument `arg` ≈ slope · attribute + intercept, on `cases` of the
    `support` cases of that kind."""

    kind: str
    arg: int
    attribute: Attribute
    slope: float
    intercept: float
    cases: int
    support: int

    @property
    def share(self) -> float:
        return self.cases / self.support if self.support else 0.0

    def describe(self) -> str:
        return (
            f"{self.kind} arg {self.arg} = {self.slope:.3g} × {self.attribute.label} + "
            f"{self.intercept + 0.0:.3g} ({self.cases} of {self.support} cases)"
        )

    def to_json(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "arg": self.arg,
            "attribute": self.attribute.key(),
            "label": self.attribute.label,
            "slope": self.slope,
            "intercept": self.intercept,
            "cases": self.cases,
            "support": self.support,
            "share": self.share,
        }

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> Rule:
        return cls(
            kind=str(d["kind"]),
            arg=int(d["arg"]),
            attribute=Attribute.from_key(str(d["attribute"])),
            slope=float(d["slope"]),
            intercept=float(d["intercept"]),
            cases=int(d["cases"]),
            support=int(d["support"]),
        )


@dataclass(frozen=True, slots=True)
class Adaptation:
    """The rules of one case base, in the order they are tried, and per action kind the objects
    every case of that kind saw (`requires`: a kind is not reused for a see without them)."""

    rules: tuple[Rule, ...] = ()
    requires: tuple[tuple[str, tuple[str, ...]], ...] = ()

    @property
    def attributes(self) -> tuple[Attribute, ...]:
        """The attributes the rules read, each once, in first use order."""
        return tuple(dict.fromkeys(r.attribute for r in self.rules))

    def required(self, kind: str) -> tuple[str, ...]:
        """The objects every case of `kind` saw (none for a kind not learned)."""
        return dict(self.requires).get(kind, ())

    def to_json(self) -> dict[str, Any]:
        return {
            "rules": [r.to_json() for r in self.rules],
            "requires": {kind: list(names) for kind, names in self.requires},
        }

    @classmethod
    def from_json(cls, d: Mapping[str, Any] | None) -> Adaptation:
        if not d:
            return cls()
        requires = d.get("requires") or {}
        return cls(
            tuple(Rule.from_json(r) for r in d.get("rules", ())),
            tuple((str(k), tuple(str(n) for n in v)) for k, v in sorted(requires.items())),
        )


def attribute_values(scenes: Sequence[Scene], attributes: Sequence[Attribute]) -> F64:
    """(len(scenes), len(attributes)): each scene's attributes, NaN where it does not show one."""
    rows = [_query_values(attributes, s) for s in scenes]
    return np.array(rows, dtype=np.float64).reshape(len(scenes), len(attributes))


def _fit(x: F64, y: F64) -> tuple[float, float]:
    if len(x) >= 2 and float(np.ptp(x)) > 0:
        slope, intercept = np.polyfit(x, y, 1)
        return float(slope), float(intercept)
    return 0.0, float(np.median(y)) if len(y) else 0.0


def _consensus(
    x: F64, y: F64, how: str, bounds: Bounds
) -> tuple[float, float, npt.NDArray[np.bool_]]:
    """The line that explains the most of (x, y): least squares, the identity shifted by the
    median offset and the median ratio as starts, each refitted on the cases it explains."""
    starts = [_fit(x, y), (1.0, float(np.median(y - x)))]
    nz = np.abs(x) > 1e-9
    if nz.any():
        starts.append((float(np.median(y[nz] / x[nz])), 0.0))
    best = (0.0, 0.0, np.zeros(len(x), dtype=bool))
    for slope, intercept in starts:
        inliers = close_array(how, slope * x + intercept, y, bounds)
        for _ in range(3):
            if inliers.sum() < 2:
                break
            slope, intercept = _fit(x[inliers], y[inliers])
            again = close_array(how, slope * x + intercept, y, bounds)
            if again.sum() <= inliers.sum():
                break
            inliers = again
        inliers = close_array(how, slope * x + intercept, y, bounds)
        if inliers.sum() > best[2].sum():
            best = (slope, intercept, inliers)
    return best


def _constant_share(y: F64, how: str, bounds: Bounds) -> int:
    """How many values the most common value explains (what verbatim reuse gets right)."""
    values, counts = np.unique(np.round(y, 6), return_counts=True)
    top = values[np.argsort(-counts)[:5]]
    return max(int(close_array(how, np.full(len(y), v), y, bounds).sum()) for v in top)


def learn_adaptation(
    scenes: Sequence[Scene],
    actions: Sequence[Command],
    *,
    candidates: Sequence[Attribute] = CANDIDATES,
    min_cases: int = 5,
    min_share: float = 0.05,
    max_rules: int = 3,
    bounds: Bounds = DEFAULT_BOUNDS,
) -> Adaptation:
    """The rules a case base's actions follow (see the module docstring).

    A rule is kept when it explains at least `min_cases` and `min_share` of its kind's cases,
    and more of them than the kind's most common value does; a slope of 0 is a constant, which
    verbatim reuse already gets right, so it is not a rule.
    """
    if len(scenes) != len(actions):
        raise ValueError("one action per scene")
    values = attribute_values(scenes, candidates)
    by_kind: dict[tuple[str, int], list[int]] = {}
    for i, a in enumerate(actions):
        for j in range(len(a.numbers)):
            by_kind.setdefault((a.kind, j), []).append(i)
    rules: list[Rule] = []
    for (kind, arg), rows in sorted(by_kind.items()):
        idx = np.array(rows)
        y = np.array([actions[i].numbers[arg] for i in rows])
        x_all = values[idx]
        how = measure(kind, arg)
        left = np.ones(len(rows), dtype=bool)
        for _ in range(max_rules):
            floor = max(min_cases, min_share * len(rows))
            if left.sum() < floor:
                break
            baseline = _constant_share(y[left], how, bounds)
            found: tuple[int, float, float, npt.NDArray[np.bool_]] | None = None
            for c in range(len(candidates)):
                m = left & ~np.isnan(x_all[:, c])
                if m.sum() < floor:
                    continue
                slope, intercept, inl = _consensus(x_all[m, c], y[m], how, bounds)
                if abs(slope) < 1e-6 or inl.sum() < floor or inl.sum() <= baseline:
                    continue
                if found is None or inl.sum() > found[3].sum():
                    explained = np.zeros(len(rows), dtype=bool)
                    explained[np.flatnonzero(m)[inl]] = True
                    found = (c, slope, intercept, explained)
            if found is None:
                break
            c, slope, intercept, explained = found
            rules.append(
                Rule(
                    kind,
                    arg,
                    candidates[c],
                    _tidy(slope),
                    _tidy(intercept),
                    int(explained.sum()),
                    len(rows),
                )
            )
            left &= ~explained
    return Adaptation(tuple(rules), _requires(values, candidates, actions, min_cases))


def _requires(
    values: F64, candidates: Sequence[Attribute], actions: Sequence[Command], min_cases: int
) -> tuple[tuple[str, tuple[str, ...]], ...]:
    """Per action kind of at least `min_cases` cases, the named objects (of the candidates'
    targets) that every one of its cases saw: with no exception among them, the player never
    did that without seeing them (Krislet kicks only with the goal it attacks in view)."""
    named = {a.target: j for j, a in enumerate(candidates) if a.target not in _PLAYERS}
    kinds = np.array([a.kind for a in actions], dtype=object)
    out = []
    for kind in sorted(set(kinds.tolist())):
        rows = kinds == kind
        if rows.sum() < min_cases:
            continue
        seen = tuple(t for t, j in named.items() if not np.isnan(values[rows, j]).any())
        if seen:
            out.append((kind, seen))
    return tuple(out)


def _tidy(v: float) -> float:
    """A fitted number rounded where the rounding changes nothing that matters (1.0000003 -> 1)."""
    r = round(v, 3)
    return r if abs(r - v) < 1e-4 else v


MAX_ARGS: Final = 2  # numeric arguments an adapted command may have (kick: power, direction)


@dataclass(frozen=True, eq=False)
class CaseAttributes:
    """An adaptation with what it needs of the case base it adapts: each case's attribute
    values (row per case, a column per `adaptation.attributes`) and, per case and numeric
    argument, the rule that explains the case's own value (-1: none), worked out once."""

    adaptation: Adaptation
    actions: Sequence[Command]
    values: F64
    explained: npt.NDArray[np.int16]  # (N, MAX_ARGS): index into adaptation.rules, or -1
    columns: tuple[int, ...]  # per rule, its attribute's column of `values`
    attributes: tuple[Attribute, ...]  # adaptation.attributes, the columns' order

    @classmethod
    def of(
        cls,
        adaptation: Adaptation,
        scenes: Sequence[Scene],
        actions: Sequence[Command],
        bounds: Bounds = DEFAULT_BOUNDS,
    ) -> CaseAttributes:
        if len(scenes) != len(actions):
            raise ValueError("one action per scene")
        attributes = adaptation.attributes
        values = attribute_values(scenes, attributes)
        column = {a: j for j, a in enumerate(attributes)}
        columns = tuple(column[r.attribute] for r in adaptation.rules)
        explained = np.full((len(actions), MAX_ARGS), -1, dtype=np.int16)
        kinds = np.array([a.kind for a in actions], dtype=object)
        for r_i, rule in enumerate(adaptation.rules):
            if rule.arg >= MAX_ARGS:
                continue
            # a case an earlier rule explains keeps that rule
            free = np.flatnonzero((kinds == rule.kind) & (explained[:, rule.arg] < 0)).tolist()
            picked = [i for i in free if len(actions[i].numbers) > rule.arg]
            if not picked:
                continue
            rows = np.array(picked, dtype=np.int64)
            x = values[rows, columns[r_i]]
            y = np.array([actions[i].numbers[rule.arg] for i in picked])
            ok = ~np.isnan(x)
            ok[ok] = close_array(
                measure(rule.kind, rule.arg), rule.slope * x[ok] + rule.intercept, y[ok], bounds
            )
            explained[rows[ok], rule.arg] = r_i
        return cls(adaptation, actions, values, explained, columns, attributes)

    @classmethod
    def learn(cls, scenes: Sequence[Scene], actions: Sequence[Command]) -> CaseAttributes:
        """`learn_adaptation` on a case base, with what reusing it needs."""
        return cls.of(learn_adaptation(scenes, actions), scenes, actions)

    def adapter(self, query: Scene) -> Adapter | None:
        """The adapter for one query, or None when there is nothing to adapt or require."""
        if not self.adaptation.rules and not self.adaptation.requires:
            return None
        return Adapter(self, query)


def _query_values(attributes: Sequence[Attribute], query: Scene) -> list[float | None]:
    """`Attribute.value` of each attribute, in one pass over the query's objects that looks at
    no more than their names (a query holds some thirty objects, most of them flags)."""
    names = {a.target for a in attributes if a.target not in _PLAYERS}
    players = {_PLAYERS[a.target] for a in attributes if a.target in _PLAYERS}
    if players:
        names.add("p")
    named: dict[str, tuple[float, float]] = {}
    nearest: dict[ObjectType, tuple[float, float]] = {}
    for o in query.objects:
        name = o.name
        if name not in names or o.distance is None:
            continue
        if name == "p" or name == "P":
            if o.type in players:
                best = nearest.get(o.type)
                if best is None or o.distance < best[0]:
                    nearest[o.type] = (o.distance, o.direction)
        elif name not in named:
            named[name] = (o.distance, o.direction)
    out: list[float | None] = []
    for a in attributes:
        player = _PLAYERS.get(a.target)
        seen = nearest.get(player) if player is not None else named.get(a.target)
        out.append(None if seen is None else seen[1] if a.quantity == "direction" else seen[0])
    return out


class Adapter:
    """The adapted command of any case for one query (what `select_action` reuses)."""

    __slots__ = ("_cases", "_query", "_shown")

    def __init__(self, cases: CaseAttributes, query: Scene) -> None:
        self._cases = cases
        self._query = _query_values(cases.attributes, query)
        wanted = {n for _, names in cases.adaptation.requires for n in names}
        self._shown = {o.name for o in query.objects if o.name in wanted and o.distance is not None}

    def applicable(self, kind: str) -> bool:
        """Whether the query shows every object each case of `kind` saw."""
        return all(n in self._shown for n in self._cases.adaptation.required(kind))

    def carries(self, case: int) -> bool:
        """Whether some parameter of the case follows an attribute that the query shows too
        (so the case's command can be carried over to this query, not just copied)."""
        c = self._cases
        for r_i in c.explained[case].tolist():
            if r_i >= 0 and self._query[c.columns[r_i]] is not None:
                return True
        return False

    def __call__(self, case: int) -> Command:
        c = self._cases
        action = c.actions[case]
        args = list(action.args)
        changed = False
        numeric = -1
        rules = c.explained[case].tolist()
        for at, a in enumerate(args):
            if not isinstance(a, float):
                continue
            numeric += 1
            if numeric >= MAX_ARGS or rules[numeric] < 0:
                continue
            col = c.columns[rules[numeric]]
            q = self._query[col]
            if q is not None:  # the first rule that explains the neighbour's value decides
                rule = c.adaptation.rules[rules[numeric]]
                args[at] = a + rule.slope * (q - float(c.values[case, col]))
                changed = True
        return Command(action.kind, tuple(args)) if changed else action
