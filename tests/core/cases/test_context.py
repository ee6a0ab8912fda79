"""The case context: kept up from a log's stream, carried by each case, stored as JSON."""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Any

import pytest

from tests.conftest import pitch_match
from understudy.cases.context import REMEMBERED, CaseContext, ContextTracker
from understudy.cases.lsf import LogReader
from understudy.cases.pairing import CONTEXT_SKIM, LogSummary, cases_from_entries, read_cases
from understudy.protocol import ACTION_KINDS, Command, See, SenseBody, parse_line


@pytest.fixture(scope="module")
def log() -> Path:
    return pitch_match()[0]


def test_cases_carry_the_context_they_were_sent_in(log: Path) -> None:
    cases, _ = read_cases(log)
    assert cases and all(c.context is not None for c in cases)
    # the last action of a case is the action before its see: that of the case before, unless
    # both answer one see (every action makes a case)
    for before, after in itertools.pairwise(cases):
        assert after.context is not None and before.context is not None
        if after.line != before.line:
            assert after.context.last_action == before.action
        else:
            assert after.context == before.context
    assert any(c.context is not None and c.context.body is not None for c in cases)
    assert any(c.context is not None and c.context.play_mode for c in cases)
    plain, _ = read_cases(log, context=False)
    assert [c.scene for c in plain] == [c.scene for c in cases]
    assert all(c.context is None for c in plain)


def test_the_body_and_memory_follow_the_messages_one_by_one(log: Path) -> None:
    """A second, naive reading of the same log: the latest sense_body's numbers and, for each
    remembered object, the latest see that showed it."""
    tracker = ContextTracker()
    body: SenseBody | None = None
    last_seen: dict[str, tuple[float, float, int]] = {}
    sees = 0
    checked = 0
    # the tracker reads the skimmed body senses off their text; the naive reading parses them
    skimmed = tracker.follow(LogReader(log, skim=CONTEXT_SKIM))
    for e, s in zip(LogReader(log), skimmed, strict=True):
        assert e.line == s.line
        item = e.item
        if isinstance(item, SenseBody):
            body = item
        if isinstance(item, See):
            sees += 1
            for o in item.scene.objects:
                if o.name in REMEMBERED and not o.close and o.distance is not None:
                    last_seen[o.name] = (o.distance, o.direction, sees)
            shown = {o.name for o in item.scene.objects if not o.close and o.distance is not None}
            now = tracker.now()
            expected = {n: (d, a, sees - t) for n, (d, a, t) in last_seen.items() if n not in shown}
            assert {m.name: (m.distance, m.direction, m.age) for m in now.memory} == expected
            if body is not None:
                assert now.body is not None
                assert now.body.stamina == body.number("stamina")
                assert now.body.speed == body.number("speed")
                assert now.body.head_angle == body.number("head_angle")
                assert now.body.view_mode == " ".join(body.view_mode)
                checked += 1
    assert checked > 100


def test_json_round_trip_and_bounds(log: Path) -> None:
    cases, _ = read_cases(log)
    for c in cases[:200]:
        assert c.context is not None
        assert CaseContext.from_json(c.context.to_json()) == c.context
    assert CaseContext.from_json({}) == CaseContext()
    bad_ones: list[tuple[dict[str, Any], str]] = [
        ({"body": {"stamina": "lots"}}, "body.stamina"),
        ({"last_action": "(sense_body)"}, "last_action"),
        ({"last_action": "(dash"}, "last_action"),
        ({"memory": [{"name": "f c", "distance": 1, "direction": 0, "age": 1}]}, "memory[0]"),
        ({"memory": [{"name": "b", "distance": 1, "direction": 0, "age": -1}]}, "memory[0].age"),
        ({"play_mode": "x" * 100}, "play_mode"),
    ]
    for bad, where in bad_ones:
        with pytest.raises(ValueError, match=where.replace("[", r"\[").replace("]", r"\]")):
            CaseContext.from_json(bad)


def test_a_live_stream_gives_the_context_a_log_gives(log: Path) -> None:
    """The imitator and shadow feed the tracker message by message (`message`, `sent`); the
    same lines fed that way give each case the context the log reader gave it."""
    cases, _ = read_cases(log)
    tracker = ContextTracker()
    live: list[CaseContext] = []
    at_see: CaseContext | None = None
    for e in LogReader(log, skim=CONTEXT_SKIM):
        if isinstance(e.item, Command):
            if e.item.kind in ACTION_KINDS and at_see is not None:
                live.append(at_see)
            tracker.sent(e.item)
        else:
            # fully parsed, as the live proxies parse them
            tracker.message(parse_line(e.text) if not isinstance(e.item, See) else e.item)
            if isinstance(e.item, See):
                at_see = tracker.now()
    assert live == [c.context for c in cases]


def test_cases_from_entries_without_a_tracker_carry_none(log: Path) -> None:
    cases = list(cases_from_entries(LogReader(log), LogSummary(str(log))))
    assert cases and all(c.context is None for c in cases)
