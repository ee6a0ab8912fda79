"""Kicks toward the player's own goal: the test for one kick and the count over a log."""

from __future__ import annotations

from pathlib import Path

import pytest

from understudy.cases.lsf import LsfWriter
from understudy.evaluate.own_goal import OWN_GOAL_TOLERANCE, own_goal_kicks, toward_own_goal
from understudy.protocol import Command, parse_see

BOTH_GOALS = "(see 0 ((g l) 30 -40) ((g r) 70 10) ((b) 0.6 0))"


@pytest.mark.parametrize(
    ("side", "direction", "toward"),
    [
        ("l", -40.0, True),  # straight at g l
        ("l", -40.0 + OWN_GOAL_TOLERANCE, True),  # the edge counts
        ("l", -40.0 - OWN_GOAL_TOLERANCE - 0.5, False),
        ("l", 10.0, False),  # at the opponent's goal
        ("r", 10.0, True),  # g r is the right side's own goal
        ("r", -40.0, False),
    ],
)
def test_a_kick_within_the_tolerance_of_the_own_goal(
    side: str, direction: float, toward: bool
) -> None:
    scene = parse_see(BOTH_GOALS, side=side)
    assert toward_own_goal(scene, Command("kick", (100.0, direction))) is toward


def test_angles_wrap_and_what_cannot_be_told_is_not_counted() -> None:
    behind = parse_see("(see 0 ((g l) 40 175) ((b) 0.5 0))", side="l")
    assert toward_own_goal(behind, Command("kick", (50.0, -178.0)))  # 7 degrees apart
    assert not toward_own_goal(parse_see("(see 0 ((b) 0.5 0))"), Command("kick", (50.0, 0)))
    close = parse_see("(see 0 ((G) 1.0 0) ((b) 0.5 0))", side="l")  # a goal behind, unnamed
    assert not toward_own_goal(close, Command("kick", (50.0, 0.0)))
    scene = parse_see(BOTH_GOALS, side="l")
    assert not toward_own_goal(scene, Command("dash", (100.0, -40.0)))
    # a kick without a direction goes straight ahead
    ahead = parse_see("(see 0 ((g r) 30 2) ((b) 0.5 0))", side="r")
    assert toward_own_goal(ahead, Command("kick", (100.0,)))


def test_a_logs_kicks_pair_with_the_see_before_them_and_the_side_of_its_init(
    tmp_path: Path,
) -> None:
    def log(name: str, init_reply: str) -> Path:
        path = tmp_path / name
        with LsfWriter(path) as w:
            for line in (
                "(init T (version 9))",
                init_reply,
                "(kick 100 -40)",  # before any see: no scene, not counted
                BOTH_GOALS,
                "(kick 100 -40)",  # at g l
                "(kick 100 10)",  # a second command for the same see: at g r
                "(see 1 ((b) 0.5 0))",
                "(kick 100 -40)",  # no goal in sight
                "(dash 50)",
                "(hear 2 referee play_on)",
                BOTH_GOALS,
                "(kick 100 -40)",  # at g l, in play
                "(kick 100 10)",  # at g r, in play
                "(hear 3 referee goal_r_1)",
                BOTH_GOALS,
                "(kick 100 -40)",  # at g l, in the pause after a goal
                "(kick 100 10)",  # at g r, in the pause
            ):
                w.write(line)
        return path

    left = own_goal_kicks(log("T_1.lsf", "(init l 1 before_kick_off)"))
    assert (left.side, left.kicks, left.toward_own_goal) == ("l", 7, 3)
    assert left.toward_own_goal_in_play == 1
    # for the right side the server's `g r` is its own goal: the kicks at 10 go toward it
    right = own_goal_kicks(log("T_2.lsf", "(init r 2 before_kick_off)"))
    assert (right.side, right.kicks, right.toward_own_goal) == ("r", 7, 3)
    assert right.toward_own_goal_in_play == 1
