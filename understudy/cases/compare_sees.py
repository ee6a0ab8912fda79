"""Real sees against synthesised ones: how faithfully a rebuilt log reproduces a recorded one.

Two logs of the same player are compared see by see. A see is labelled by the step it came in:
its time and the stoppage of that time (counted by the `sense_body` messages, which the server
sends once per step, stalled or not), so sees of a goal pause are told apart. Each real see is
paired with the synthesised see of the same label (its twin; with several in a step, in order).

For a pair, the *object set* is the multiset of what is seen: landmarks, lines and the ball by
name, close (felt) objects by kind, players as players (whether a player's team and number are
told is drawn at random by the server between 20 and 60 m, so it is counted apart, as
`identity_equal`). Players pair in order (the server lists them in a fixed order). The *values*
are the real object's distance, direction, distance and direction change, body and head
direction and pointing direction; each is equal, within one quantisation step, or not (missing
in the twin counts as not).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from understudy.cases.lsf import LogReader
from understudy.protocol import See, SenseBody
from understudy.soccer.scene import SeenObject

__all__ = ["SeeComparison", "compare_sees", "labelled_sees"]

_VALUES = (
    "distance",
    "direction",
    "dist_change",
    "dir_change",
    "body_dir",
    "head_dir",
    "point_dir",
)


@dataclass
class SeeComparison:
    """Counts of one comparison; `to_json()` is the stable shape of `logs compare-sees`."""

    real: str
    synthesised: str
    real_sees: int = 0
    synthesised_sees: int = 0
    twins: int = 0
    same_objects: int = 0
    values: int = 0
    values_equal: int = 0
    values_within_step: int = 0
    players: int = 0
    identity_equal: int = 0
    by_value: dict[str, Counter[str]] = field(default_factory=dict)
    first_differences: list[dict[str, object]] = field(default_factory=list)

    def fraction(self, part: int, whole: int) -> float:
        return part / whole if whole else 0.0

    @property
    def same_objects_fraction(self) -> float:
        """Of the real sees, those whose twin holds the same objects (no twin: not the same)."""
        return self.fraction(self.same_objects, self.real_sees)

    @property
    def values_equal_fraction(self) -> float:
        return self.fraction(self.values_equal, self.values)

    @property
    def values_within_step_fraction(self) -> float:
        return self.fraction(self.values_within_step, self.values)

    def to_json(self) -> dict[str, object]:
        return {
            "real": self.real,
            "synthesised": self.synthesised,
            "real_sees": self.real_sees,
            "synthesised_sees": self.synthesised_sees,
            "twins": self.twins,
            "same_objects": self.same_objects,
            "same_objects_fraction": round(self.same_objects_fraction, 5),
            "values": self.values,
            "values_equal": self.values_equal,
            "values_equal_fraction": round(self.values_equal_fraction, 5),
            "values_within_step": self.values_within_step,
            "values_within_step_fraction": round(self.values_within_step_fraction, 5),
            "players": self.players,
            "identity_equal": self.identity_equal,
            "by_value": {k: dict(v) for k, v in self.by_value.items()},
            "first_differences": self.first_differences,
        }


def labelled_sees(path: str | Path) -> Iterator[tuple[tuple[int, int], See, str]]:
    """Each see of a log with its step label (time, stoppage within that time)."""
    reader = LogReader(path)
    sb_time, sb_count = -1, 0
    for e in reader:
        if isinstance(e.item, SenseBody):
            if e.item.time == sb_time:
                sb_count += 1
            else:
                sb_time, sb_count = e.item.time, 0
        elif isinstance(e.item, See):
            t = e.item.scene.time
            yield (t, sb_count if t == sb_time else 0), e.item, e.text


def _key(o: SeenObject) -> str:
    if o.type.is_player or o.name in ("p", "P"):
        return "P" if o.close else "p"
    return o.name


def _within(name: str, real: float, mine: float, real_obj: SeenObject, q: float) -> bool:
    if name == "distance":
        if abs(real - mine) <= 0.1 + 1e-9:
            return True
        return real > 0 and mine > 0 and abs(math.log(real) - math.log(mine)) <= 1.5 * q
    if name == "dist_change":
        return abs(real - mine) <= 0.02 * (real_obj.distance or 0.0) + 0.01 + 1e-9
    if name == "dir_change":
        return abs(real - mine) <= 0.1 + 1e-9
    diff = abs(real - mine) % 360.0
    return min(diff, 360.0 - diff) <= 1.0 + 1e-9


def compare_sees(
    real: str | Path,
    synthesised: str | Path,
    *,
    keep: int = 10,
    from_time: int = 0,
    until_time: int | None = None,
) -> SeeComparison:
    """Compare every real see of a log with its synthesised twin (see the module docstring).

    Only sees from `from_time` (1 leaves out the sees before kick-off) to `until_time` count.
    """

    def kept(t: int) -> bool:
        return t >= from_time and (until_time is None or t <= until_time)

    out = SeeComparison(str(real), str(synthesised))
    twins: dict[tuple[int, int], list[tuple[See, str]]] = {}
    for label, see, text in labelled_sees(synthesised):
        if not kept(label[0]):
            continue
        twins.setdefault(label, []).append((see, text))
        out.synthesised_sees += 1
    used: Counter[tuple[int, int]] = Counter()
    for label, see, text in labelled_sees(real):
        if not kept(label[0]):
            continue
        out.real_sees += 1
        candidates = twins.get(label, [])
        if used[label] >= len(candidates):
            continue
        mine, mine_text = candidates[used[label]]
        used[label] += 1
        out.twins += 1
        r_objs, m_objs = see.scene.objects, mine.scene.objects
        same = Counter(map(_key, r_objs)) == Counter(map(_key, m_objs))
        out.same_objects += same
        if not same and len(out.first_differences) < keep:
            out.first_differences.append(
                {"label": list(label), "real": text, "synthesised": mine_text}
            )
        _compare_values(out, r_objs, m_objs)
    return out


def _compare_values(
    out: SeeComparison, r_objs: tuple[SeenObject, ...], m_objs: tuple[SeenObject, ...]
) -> None:
    named = {o.name: o for o in m_objs if not o.type.is_player and o.name not in ("p", "P")}
    m_players = [o for o in m_objs if o.type.is_player or o.name in ("p", "P")]
    r_players = [o for o in r_objs if o.type.is_player or o.name in ("p", "P")]
    pairs: list[tuple[SeenObject, SeenObject | None]] = []
    for o in r_objs:
        if not (o.type.is_player or o.name in ("p", "P")):
            pairs.append((o, named.get(o.name)))
    if len(r_players) == len(m_players):
        pairs += list(zip(r_players, m_players, strict=True))
        for a, b in zip(r_players, m_players, strict=True):
            out.players += 1
            out.identity_equal += (a.team, a.unum) == (b.team, b.unum)
    else:
        pairs += [(o, None) for o in r_players]
    for r, m in pairs:
        q = 0.01 if r.type.name in ("FLAG", "GOAL", "LINE") else 0.1
        for name in _VALUES:
            rv = getattr(r, name)
            if rv is None:
                continue
            tally = out.by_value.setdefault(name, Counter())
            out.values += 1
            tally["values"] += 1
            mv = None if m is None else getattr(m, name)
            if mv is None:
                tally["missing"] += 1
                continue
            if mv == rv:
                out.values_equal += 1
                out.values_within_step += 1
                tally["equal"] += 1
            elif _within(name, rv, mv, r, q):
                out.values_within_step += 1
                tally["within_step"] += 1
            else:
                tally["different"] += 1
