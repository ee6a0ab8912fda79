"""Conflicts: same inputs, different actions, and the context a see does not show that explains
them."""

from __future__ import annotations

import json
from pathlib import Path

from tests.commands import understudy
from understudy.cases.lsf import LsfWriter
from understudy.evaluate.conflicts import CONTEXTS, find_conflicts, observe
from understudy.soccer.scene import OBJECT_TYPES, ObjectType

SEE = "(see {t} ((b) 10 0) ((g r) 40 5) ((f c) 20 -30))"


def _log(path: Path, lines: list[str]) -> Path:
    with LsfWriter(path) as w:
        w.write_all(["(init T (version 9))", "(init l 1 before_kick_off)", *lines])
    return path


def test_a_player_that_alternates_on_one_see_has_state_its_last_action_explains(
    tmp_path: Path,
) -> None:
    lines = []
    for t in range(40):
        lines += [SEE.format(t=t), "(dash 100)" if t % 2 else "(turn 30)"]
    observed, summary = observe(_log(tmp_path / "alt.lsf", lines))
    assert summary.cases == len(observed) == 40
    r = find_conflicts(observed)
    assert (r.cases, r.conflicting, r.groups) == (40, 40, 1)
    assert r.by_action == {"dash": (20, 20), "turn": (20, 20)}
    assert r.unexplained == 40  # the others of its group are one more of the other kind
    # all but the first, which had no action before it and so falls back to its whole group
    assert r.left_with["last_action"] == 1
    assert r.left_with["play_mode"] == 40
    assert "has state" in r.verdict() and "last_action" in r.verdict()
    assert r.examples[0].actions == (("turn", 20), ("dash", 20))


def test_the_play_mode_explains_a_player_that_moves_before_kick_off(tmp_path: Path) -> None:
    lines = []
    for t in range(6):
        lines += [SEE.format(t=0), f"(move -{t + 10} 0)"]
    lines.append("(hear 0 referee play_on)")
    lines += [SEE.format(t=0), "(dash 100)"] * 6
    r = find_conflicts(observe(_log(tmp_path / "ko.lsf", lines))[0])
    assert r.conflicting == 12
    assert r.left_with["play_mode"] == 0
    assert "play_mode" in r.verdict()


def test_the_body_sense_and_memory_are_contexts(tmp_path: Path) -> None:
    lines = [
        SEE.format(t=1),
        "(sense_body 1 (view_mode high normal) (stamina 4000 1) (speed 0 0) (head_angle 0))",
        "(turn 30)",
        "(see 2 ((f c) 20 -30))",
        "(dash 50)",
    ]
    observed, _ = observe(_log(tmp_path / "ctx.lsf", lines))
    assert set(observed[0].context) == set(CONTEXTS)
    # a case's context is the one as of its see: the body sense after it comes with the next
    assert observed[0].context["body"] is None and observed[0].context["last_action"] is None
    assert observed[1].context["body"] == ("high normal", 4000.0, 0.0, 0.0)
    assert observed[1].context["last_action"] == "(turn 30.0)"
    # the ball and the goal of the first see are remembered, one see ago
    assert observed[1].context["memory"] == (("b", 10.0, 0.0, 1), ("g r", 40.0, 5.0, 1))


def test_a_player_whose_actions_follow_its_sees_has_no_conflict(tmp_path: Path) -> None:
    lines = []
    for t in range(10):
        lines += [f"(see {t} ((b) {t + 1} 0))", "(dash 100)"]
    r = find_conflicts(observe(_log(tmp_path / "plain.lsf", lines))[0])
    assert r.conflicting == 0 and r.unexplained == 0
    assert "nothing here says" in r.verdict()


def test_fewer_input_types_never_lose_a_conflict(pitch_logs: list[Path]) -> None:
    observed = observe(pitch_logs[0])[0]
    every = find_conflicts(observed)
    ball_and_goals = find_conflicts(observed, frozenset({ObjectType.BALL, ObjectType.GOAL}))
    ball = find_conflicts(observed, frozenset({ObjectType.BALL}))
    assert every.conflicting <= ball_and_goals.conflicting <= ball.conflicting
    for r in (every, ball_and_goals, ball):
        assert sum(n for n, _ in r.by_action.values()) == r.cases == len(observed)
        assert sum(c for _, c in r.by_action.values()) == r.conflicting
        assert all(len(e.actions) >= 2 for e in r.examples)
        assert all(0 <= n <= r.conflicting for n in r.left_with.values())
    assert frozenset(OBJECT_TYPES) and ball.conflicting > 0


def test_logs_conflicts_prints_json(pitch_logs: list[Path]) -> None:
    r = understudy("logs", "conflicts", str(pitch_logs[0]), "--weights", "expert", "--json")
    assert r.returncode == 0, r.stderr
    body = json.loads(r.stdout)
    assert set(body) >= {"cases", "conflicting", "share", "by_action", "left_with", "verdict"}
    assert set(body["left_with"]) == set(CONTEXTS)
    bad = understudy("logs", "conflicts", str(pitch_logs[0]), "--weights", "1,2")
    assert bad.returncode == 1 and "error" in bad.stderr
